"""Draws a FrameState (the tilted level and the water) into the renderer's own framebuffer.

Passes: sky gradient, the opaque level, the droplets' contact shadows (deferred decals that read
the level's depth), a copy of that image into a texture, the water (refraction from that
texture, Fresnel, highlights), the HUD. No MSAA: on llvmpipe it costs about 3x the frame time.
The renderer binds its framebuffer itself and rebinds what was bound before, so it can share a
context with a window or anything else.
"""
from __future__ import annotations

import moderngl
import numpy as np

from sim.scene import Scene
from viewer import glsl
from viewer.camera import Camera
from viewer.frame import FrameState
from viewer.geometry import bounding_spheres, level_vertices, scene_bounds, water_vertices
from viewer.hud import Hud, HudPainter
from viewer.transforms import gl_matrix, tilt_matrix

MAX_DROPS = 32
SKY_LOW = (0.62, 0.66, 0.70)
SKY_HIGH = (0.30, 0.45, 0.70)
LIGHT_DIR = np.array([0.35, -0.45, 0.82])
FILL_DIR = np.array([-0.6, 0.3, 0.5])


def _unit(v) -> tuple[float, float, float]:
    v = np.asarray(v, float)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def _unit_box_triangles() -> np.ndarray:
    """The 12 triangles (36, 3) float32 of the box [-1, 1]^3, counter-clockwise from outside."""
    from viewer.geometry import _FACE_CORNERS

    rows = [corners[i] for corners in _FACE_CORNERS.values() for i in (0, 1, 2, 0, 2, 3)]
    return np.asarray(rows, dtype=np.float32)


class Renderer:
    """Renders frames of `size` (w, h) pixels into its own framebuffer `fbo`."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int] = (640, 480), camera: Camera | None = None,
                 hud: Hud | None = None) -> None:
        self.ctx = ctx
        self.camera = camera or Camera()
        self.hud = hud or Hud()
        self._bg = glsl.program(ctx, "background")
        self._level_prog = glsl.program(ctx, "level")
        self._water_prog = glsl.program(ctx, "water")
        self._shadow_prog = glsl.program(ctx, "shadow")
        self._box_buf = ctx.buffer(_unit_box_triangles().tobytes())
        self._drop_buf = ctx.buffer(reserve=MAX_DROPS * 16, dynamic=True)
        self._shadow_vao = ctx.vertex_array(self._shadow_prog, [(self._box_buf, "3f", "in_corner"),
                                                                (self._drop_buf, "4f/i", "in_drop")])
        self._bg_vao = ctx.vertex_array(self._bg, [])
        self._hud_painter = HudPainter(ctx, self.hud.font)
        self._scene: Scene | None = None
        self._level_vao = None
        self._level_buf = None
        self._level_count = 0
        self._pivot = np.zeros(3)
        self._extent = 1.0
        self._water_key: tuple | None = None
        self._water_spheres = np.zeros((0, 4))  # scene-frame bounding spheres of the water meshes
        self._water_vbo = None
        self._water_ibo = None
        self._water_vao = None
        self._water_capacity = (0, 0)
        self._water_count = 0
        self.last_triangles = 0
        self.last_distance = 1.0
        self.size = (0, 0)
        self.resize(size)

    # ----------------------------------------------------------------- targets
    def resize(self, size: tuple[int, int]) -> None:
        """Reallocate the framebuffers for a new size (w, h) in pixels."""
        w, h = max(int(size[0]), 1), max(int(size[1]), 1)
        if (w, h) == self.size:
            return
        for name in ("fbo", "_color_only", "_scene_fbo", "_color", "_depth", "_scene_tex"):
            obj = getattr(self, name, None)
            if obj is not None:
                obj.release()
            setattr(self, name, None)
        self.size = (w, h)
        self._color = self.ctx.texture((w, h), 4)
        self._depth = self.ctx.depth_texture((w, h))
        self._depth.compare_func = ""  # read raw depth in the shadow pass
        self._depth.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.fbo = self.ctx.framebuffer([self._color], self._depth)
        self._color_only = self.ctx.framebuffer([self._color])  # the shadow pass samples the depth
        self._scene_tex = self.ctx.texture((w, h), 4)
        self._scene_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._scene_tex.repeat_x = self._scene_tex.repeat_y = False
        self._scene_fbo = self.ctx.framebuffer([self._scene_tex])

    # ----------------------------------------------------------------- uploads
    def _set_scene(self, scene: Scene) -> None:
        if scene is self._scene:
            return
        if self._level_vao is not None:
            self._level_vao.release()
            self._level_buf.release()
            self._level_vao = self._level_buf = None
        verts = level_vertices(scene)
        self._level_count = len(verts)
        if self._level_count:
            self._level_buf = self.ctx.buffer(verts.tobytes())
            self._level_vao = self.ctx.vertex_array(
                self._level_prog, [(self._level_buf, "3f 3f 3f 1f", "in_position", "in_normal", "in_color", "in_top")])
        lo, hi = scene_bounds(scene)
        self._pivot = (lo + hi) / 2.0
        self._extent = float(np.linalg.norm(hi - lo))
        self._scene = scene

    def _set_water(self, meshes) -> None:
        # Same Mesh objects as last frame: nothing to upload. The key holds the meshes themselves,
        # so their ids cannot be reused by new meshes while it is kept.
        key = tuple(m for _, m in meshes)
        if self._water_key is not None and len(key) == len(self._water_key) and all(
                a is b for a, b in zip(key, self._water_key)):
            return
        verts, tris = water_vertices(meshes)
        self._water_count = tris.size
        self._water_key = key
        spheres = bounding_spheres(list(key))
        spheres[:, 3] = np.maximum(spheres[:, 3], 1e-6)
        self._water_spheres = spheres[np.all(np.isfinite(spheres), axis=1)]  # a broken mesh casts no shadow
        if not self._water_count:
            return
        need = (verts.nbytes, tris.nbytes)
        if need[0] > self._water_capacity[0] or need[1] > self._water_capacity[1]:
            for obj in (self._water_vao, self._water_vbo, self._water_ibo):
                if obj is not None:
                    obj.release()
            cap = (max(need[0] * 3 // 2, 1 << 16), max(need[1] * 3 // 2, 1 << 16))
            self._water_vbo = self.ctx.buffer(reserve=cap[0], dynamic=True)
            self._water_ibo = self.ctx.buffer(reserve=cap[1], dynamic=True)
            self._water_vao = self.ctx.vertex_array(
                self._water_prog, [(self._water_vbo, "3f 3f", "in_position", "in_normal")], self._water_ibo,
                index_element_size=4)
            self._water_capacity = cap
        self._water_vbo.write(verts.tobytes())
        self._water_ibo.write(tris.tobytes())

    # ----------------------------------------------------------------- frame
    def view(self, frame: FrameState, camera: Camera | None = None):
        """(model, view, projection, eye) matrices this frame is drawn with (float64)."""
        self._set_scene(frame.scene)
        cam = camera or self.camera
        model = tilt_matrix(frame.gravity_board, self._pivot)
        focus = np.asarray(frame.focus, float)
        if focus.shape != (3,) or not np.all(np.isfinite(focus)):
            focus = self._pivot  # a broken focus: look at the level's centre instead
        target = (model @ np.append(focus, 1.0))[:3]
        distance = cam.distance if cam.distance else max(14.0 * frame.scene.droplet_radius, 0.2 * self._extent)
        self.last_distance = distance
        w, h = self.size
        view, proj, eye = cam.matrices(target, distance, w / h, self._extent)
        return model, view, proj, eye

    def project(self, frame: FrameState, point: np.ndarray, camera: Camera | None = None) -> tuple[float, float]:
        """Pixel (x from the left, y from the top) where a scene-frame point (m) lands in this frame."""
        model, view, proj, _ = self.view(frame, camera)
        clip = proj @ view @ model @ np.append(np.asarray(point, float), 1.0)
        ndc = clip[:3] / clip[3]
        w, h = self.size
        return (ndc[0] * 0.5 + 0.5) * w, (0.5 - ndc[1] * 0.5) * h

    def render(self, frame: FrameState, camera: Camera | None = None, draw_hud: bool = True) -> None:
        """Draw one frame into self.fbo (the previously bound framebuffer is bound again after)."""
        ctx = self.ctx
        previous = ctx.fbo
        model, view, proj, eye = self.view(frame, camera)
        view_proj = proj @ view
        self._set_water(frame.meshes)
        self.last_triangles = frame.droplet_triangles()
        target = self.fbo
        target.use()
        ctx.viewport = (0, 0, *self.size)
        ctx.depth_mask = True
        target.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)

        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        light, fill = _unit(LIGHT_DIR), _unit(FILL_DIR)
        if self._level_count:
            p = self._level_prog
            p["u_model"].write(gl_matrix(model))
            p["u_view_proj"].write(gl_matrix(view_proj))
            p["u_eye"].value = tuple(eye)
            p["u_light_dir"].value = light
            p["u_grid"].value = float(2.0 * frame.scene.droplet_radius)
            self._level_vao.render(moderngl.TRIANGLES, vertices=self._level_count)
        # The sky after the level, at the far plane: only where no solid is (saves a full-screen pass).
        ctx.disable(moderngl.CULL_FACE)
        ctx.depth_func = "<="
        ctx.depth_mask = False
        self._bg["u_bottom"].value = SKY_LOW
        self._bg["u_top"].value = SKY_HIGH
        self._bg_vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.depth_func = "<"
        ctx.depth_mask = True
        if self._level_count:
            self._draw_shadows(frame, model, view_proj)
            target.use()

        if self._water_count:
            # The refraction samples the opaque image: copy it into a texture, only around the water.
            ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            for rect in self._water_rects(model, view_proj, proj):
                self._scene_fbo.scissor = rect
                self._scene_fbo.use()
                ctx.copy_framebuffer(self._scene_fbo, target)
            self._scene_fbo.scissor = None
            target.use()
            wp = self._water_prog
            wp["u_model"].write(gl_matrix(model))
            wp["u_view_proj"].write(gl_matrix(view_proj))
            wp["u_eye"].value = tuple(eye)
            wp["u_light_dir"].value = light
            wp["u_fill_dir"].value = fill
            wp["u_thickness"].value = float(frame.scene.droplet_radius)
            wp["u_sky_low"].value = SKY_LOW
            wp["u_sky_high"].value = SKY_HIGH
            wp["u_scene"].value = 0
            self._scene_tex.use(0)
            self._water_vao.render(moderngl.TRIANGLES, vertices=self._water_count)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)

        if draw_hud:
            hud = dict(frame.hud)
            self._hud_painter.draw(self.hud.layout(hud, frame.gravity_board, self.last_triangles, self.size), self.size)
        if previous is not None and not isinstance(previous.mglo, moderngl.InvalidObject):
            previous.use()  # the framebuffer bound before (a window's), unless already released

    def _water_rects(self, model: np.ndarray, view_proj: np.ndarray, proj: np.ndarray) -> list[tuple]:
        """Pixel rectangles (x, y, w, h) around each water mesh, wide enough for the refracted
        rays (3 radii); the whole frame when they would cover most of it or one is behind the eye."""
        w, h = self.size
        whole = [(0, 0, w, h)]
        spheres = self._water_spheres
        if not len(spheres):
            return []
        centers = spheres[:, :3] @ model[:3, :3].T + model[:3, 3]
        clip = np.hstack([centers, np.ones((len(centers), 1))]) @ view_proj.T
        near_w = 3.0 * spheres[:, 3]
        if not np.all(np.isfinite(clip)) or np.any(clip[:, 3] <= near_w):
            return whole
        ndc = clip[:, :2] / clip[:, 3:4]
        px = (ndc[:, 0] * 0.5 + 0.5) * w
        py = (ndc[:, 1] * 0.5 + 0.5) * h
        half = 3.0 * spheres[:, 3] * proj[1, 1] * 0.5 * h / clip[:, 3] + 2.0
        x0 = np.clip(np.floor(px - half), 0, w).astype(int)
        x1 = np.clip(np.ceil(px + half), 0, w).astype(int)
        y0 = np.clip(np.floor(py - half), 0, h).astype(int)
        y1 = np.clip(np.ceil(py + half), 0, h).astype(int)
        keep = (x1 > x0) & (y1 > y0)
        area = ((x1 - x0) * (y1 - y0))[keep].sum()
        if area > 0.6 * w * h or keep.sum() > 64:
            return whole
        return [(int(a), int(c), int(b - a), int(d - c)) for a, b, c, d in zip(x0[keep], x1[keep], y0[keep], y1[keep])]

    def _draw_shadows(self, frame: FrameState, model: np.ndarray, view_proj: np.ndarray) -> None:
        """Multiply the contact shadows of the visible droplets into the opaque image."""
        drops = self._drop_spheres(frame, model, view_proj)
        if not len(drops):
            return
        ctx = self.ctx
        self._drop_buf.write(drops.tobytes())
        self._color_only.use()
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.CULL_FACE | moderngl.BLEND)
        ctx.front_face = "cw"  # draw the boxes' back faces: correct with the camera inside one
        ctx.blend_func = moderngl.DST_COLOR, moderngl.SRC_COLOR  # dst * 2 src
        sp = self._shadow_prog
        sp["u_view_proj"].write(gl_matrix(view_proj))
        sp["u_inv_view_proj"].write(gl_matrix(np.linalg.inv(view_proj)))
        sp["u_viewport"].value = (float(self.size[0]), float(self.size[1]))
        sp["u_depth"].value = 0
        self._depth.use(0)
        self._shadow_vao.render(moderngl.TRIANGLES, vertices=36, instances=len(drops))
        ctx.front_face = "ccw"
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        ctx.disable(moderngl.BLEND)

    def _drop_spheres(self, frame: FrameState, model: np.ndarray, view_proj: np.ndarray) -> np.ndarray:
        """(k, 4) display-world centres and radii of the water meshes whose shadow can be on screen
        (the shadow's reach of 4.1 r around the centre against the left/right/bottom/top/near planes)."""
        spheres = self._water_spheres
        if not len(spheres):
            return np.zeros((0, 4), np.float32)
        m = view_proj
        planes = np.array([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2]])
        planes /= np.linalg.norm(planes[:, :3], axis=1, keepdims=True)
        centers = spheres[:, :3] @ model[:3, :3].T + model[:3, 3]
        reach = 4.2 * spheres[:, 3]
        visible = np.all(centers @ planes[:, :3].T + planes[:, 3] >= -reach[:, None], axis=1)
        out = np.hstack([centers, spheres[:, 3:]])[visible][:MAX_DROPS]
        return out.astype(np.float32)

    def read_rgb(self) -> np.ndarray:
        """The last rendered frame as (h, w, 3) uint8, row 0 at the top."""
        w, h = self.size
        data = self.fbo.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1].copy()

    def release(self) -> None:
        """Free every GL object the renderer made (binding the default framebuffer if ours was bound:
        moderngl rebinds the current framebuffer when it makes the next one, an error if deleted)."""
        if self.ctx.fbo in (self.fbo, self._color_only, self._scene_fbo):
            (self.ctx.screen or self.ctx.detect_framebuffer(0)).use()
        objs = [self._level_vao, self._level_buf, self._water_vao, self._water_vbo, self._water_ibo, self._bg_vao,
                self._shadow_vao, self._box_buf, self._drop_buf, self.fbo, self._color_only, self._scene_fbo,
                self._color, self._depth,
                self._scene_tex, self._bg, self._level_prog, self._water_prog, self._shadow_prog]
        for obj in objs:
            if obj is not None:
                obj.release()
        self._hud_painter.release()
