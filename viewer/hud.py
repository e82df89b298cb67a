"""The HUD: fps, frame time against the thesis's 18 ms line, pitch/roll gauge, link and surface
statistics, key bindings; laid out as quads in pixels (pure NumPy) and drawn in GL by HudPainter."""
from __future__ import annotations

import math
from collections import deque

import moderngl
import numpy as np

from viewer import glsl
from viewer.font import FLOATS_PER_VERTEX, BitmapFont, QuadBatch, default_font
from viewer.transforms import pitch_roll

SMOOTH_MS = 18.0  # thesis ch. 8: the droplet moved smoothly at <= 18 ms per frame
GRAPH_MAX_MS = 2.0 * SMOOTH_MS
GAUGE_RANGE = math.radians(45.0)  # tilt at the gauge's rim
PANEL_W, PANEL_H = 0.42, 0.30  # the statistics panel's largest share of the frame's width, height
GAUGE_H = 0.36  # the gauge's panel's largest share of the frame's height

WHITE = (1.0, 1.0, 1.0, 1.0)
DIM = (0.80, 0.85, 0.90, 1.0)
PANEL = (0.05, 0.07, 0.10, 0.62)
GOOD = (0.35, 0.85, 0.40, 0.95)
BAD = (0.95, 0.35, 0.25, 0.95)
LINE = (1.0, 0.85, 0.2, 1.0)

KEY_BINDINGS = (
    ("arrows / WASD", "tilt the level (no board)"),
    ("left drag", "tilt the level (no board)"),
    ("space", "level the tilt (no board)"),
    ("L", "calibrate: the board lies flat (LEVEL)"),
    ("G", "calibrate the gyro: hold still (2 s)"),
    ("right drag", "orbit the camera"),
    ("wheel  + -", "zoom"),
    ("P", "PNG snapshot"),
    ("U", "hide / show the HUD"),
    ("H", "show / hide this help"),
    ("Esc", "quit"),
)


class Hud:
    """HUD state (frame-time history, help toggle) and its layout into vertices."""

    def __init__(self, history: int = 120, font: BitmapFont | None = None) -> None:
        self.frame_ms: deque[float] = deque(maxlen=history)
        self.show_help = False
        self.visible = True
        self.font = font or default_font()

    def record_frame(self, frame_ms: float) -> None:
        """Add one displayed frame's duration (ms) to the graph."""
        if math.isfinite(frame_ms):
            self.frame_ms.append(float(frame_ms))

    def lines(self, hud: dict, gravity_board: np.ndarray, triangles: int) -> list[str]:
        """The text lines of the statistics panel."""
        fps, frame_ms = hud.get("fps"), hud.get("frame_ms")
        out = [f"fps {_num(fps, 1)}  frame {_num(frame_ms, 1)} ms (smooth <= {SMOOTH_MS:.0f})"]
        if hud.get("sample_to_frame_ms") is not None:  # the median time from the serial line to the screen
            out.append(f"sample to frame {_num(hud['sample_to_frame_ms'], 1)} ms")
        # the board's state in plain words next: on a small frame the panel keeps its first lines
        out += [str(line) for line in hud.get("board") or ()]
        if hud.get("sim_ms") is not None:
            out.append(f"sim + surface {_num(hud['sim_ms'], 1)} ms")
        surface = hud.get("surface") or {}
        tris = surface.get("triangles", triangles)
        cube = f"  cube {_num(surface['cube_size'], 3)}" if surface.get("cube_size") is not None else ""
        out.append(f"{surface.get('method', 'surface')}{cube}  {int(tris):,} triangles")
        link = hud.get("link")
        if link:
            out.append(f"link {_num(link.get('frames_per_s'), 0)} f/s  lost {int(link.get('dropped', 0))}  "
                       f"crc {int(link.get('crc_errors', 0))}  {_num(link.get('latency_ms'), 1)} ms")
        else:
            out.append("link: no board")
        if hud.get("source"):
            out.append(f"tilt from {hud['source']}")
        if hud.get("t_s") is not None:
            out.append(f"t {_num(hud['t_s'], 2)} s")
        if hud.get("status"):
            out.append(str(hud["status"]))

        return out

    def layout(self, hud: dict, gravity_board: np.ndarray, triangles: int, size: tuple[int, int]) -> np.ndarray:
        """All HUD vertices (n, FLOATS_PER_VERTEX) float32 for a frame of `size` (w, h) pixels."""
        if not self.visible:
            return np.zeros((0, FLOATS_PER_VERTEX), np.float32)
        w, h = size
        scale = hud_scale(size)
        f = self.font
        b = QuadBatch(f)
        lh = f.cell_h * scale + 2
        # the statistics panel fits PANEL_W x PANEL_H of the frame: lines cut to its width, the
        # graph and the last lines left out where the frame is small (issue 16: at 320x240 the
        # panel covered 59% x 61% of the frame)
        max_w, max_h = PANEL_W * w - 12, PANEL_H * h - 16
        chars = max(8, int(max_w // (f.cell_w * scale)))
        lines = [_cut(s, chars) for s in self.lines(hud, gravity_board, triangles)]
        graph_w, graph_h = min(180 * scale, max_w), 28 * scale
        with_graph = 2 * lh + graph_h + 4 <= max_h
        room = max_h - (graph_h + 4 if with_graph else 0)
        lines = lines[:max(1, int(room // lh))]
        panel_w = max(max(f.text_width(s, scale) for s in lines), graph_w if with_graph else 0) + 12
        panel_h = len(lines) * lh + (graph_h + 4 if with_graph else 0) + 12
        b.rect(4, 4, panel_w, panel_h, PANEL)
        y = 9.0
        b.text(lines[0], 10, y, scale, WHITE)
        y += lh
        if with_graph:
            self._graph(b, 10, y, graph_w, graph_h)
            y += graph_h + 4
        for s in lines[1:]:
            b.text(s, 10, y, scale, DIM)
            y += lh
        pitch, roll = hud.get("pitch"), hud.get("roll")
        if pitch is None or roll is None:
            pitch, roll = pitch_roll(np.asarray(gravity_board, float))
        gauge = max(40.0, min(92.0 * scale, GAUGE_H * h - 2 * lh - 6))
        self._gauge(b, w - max(gauge, f.text_width("pitch +00.0", scale) + 12) - 6, 4, gauge, pitch, roll, scale)
        hint = "H: key bindings"
        b.rect(4, h - lh - 8, f.text_width(hint, scale) + 10, lh + 4, PANEL)
        b.text(hint, 9, h - lh - 5, scale, DIM)
        if self.show_help:
            self._help(b, w, h, scale)
        return b.vertices()

    def _graph(self, b: QuadBatch, x: float, y: float, w: float, h: float) -> None:
        b.rect(x, y, w, h, (0.0, 0.0, 0.0, 0.45))
        n = self.frame_ms.maxlen or 1
        bar_w = w / n
        ms = np.fromiter(self.frame_ms, float, len(self.frame_ms))
        bh = np.minimum(ms, GRAPH_MAX_MS) / GRAPH_MAX_MS * h
        colors = np.where((ms <= SMOOTH_MS)[:, None], np.array(GOOD), np.array(BAD))
        b.rects(x + np.arange(len(ms)) * bar_w, y + h - bh, np.full(len(ms), max(bar_w - 0.5, 0.5)), bh, colors)
        b.rect(x, y + h - SMOOTH_MS / GRAPH_MAX_MS * h, w, 1.0, LINE)

    def _gauge(self, b: QuadBatch, x: float, y: float, size: float, pitch: float, roll: float, scale: float) -> None:
        """Square gauge: pitch to the right, roll downwards, the rim at +-45 degrees."""
        lh = self.font.cell_h * scale + 2
        b.rect(x, y, max(size, self.font.text_width("pitch +00.0", scale) + 12), size + 2 * lh + 6, PANEL)
        cx, cy, r = x + size / 2, y + size / 2, size / 2 - 6
        b.rect(cx - r, cy, 2 * r, 1, DIM)
        b.rect(cx, cy - r, 1, 2 * r, DIM)
        a = np.linspace(0.0, 2 * math.pi, 48, endpoint=False)
        b.rects(cx + r * np.cos(a) - 1, cy + r * np.sin(a) - 1, np.full(48, 2.0), np.full(48, 2.0),
                np.broadcast_to(np.array(DIM), (48, 4)))
        px = cx + max(-1.0, min(1.0, pitch / GAUGE_RANGE)) * r
        py = cy + max(-1.0, min(1.0, roll / GAUGE_RANGE)) * r
        b.rect(px - 4 * scale, py - 4 * scale, 8 * scale, 8 * scale, LINE)
        b.text(f"pitch {math.degrees(pitch):+6.1f}", x + 6, y + size + 2, scale, WHITE)
        b.text(f"roll  {math.degrees(roll):+6.1f}", x + 6, y + size + 2 + lh, scale, WHITE)

    def _help(self, b: QuadBatch, w: int, h: int, scale: float) -> None:
        f = self.font
        lh = f.cell_h * scale + 3
        rows = [f"{k:<14} {v}" for k, v in KEY_BINDINGS]
        pw = max(f.text_width(s, scale) for s in rows) + 20
        ph = (len(rows) + 1) * lh + 16
        x, y = (w - pw) / 2, (h - ph) / 2
        b.rect(x, y, pw, ph, (0.03, 0.04, 0.06, 0.85))
        b.text("Key bindings", x + 10, y + 8, scale, LINE)
        for i, s in enumerate(rows):
            b.text(s, x + 10, y + 8 + (i + 1) * lh, scale, WHITE)


def hud_scale(size: tuple[int, int]) -> float:
    """Whole-number text scale for a frame of `size` (w, h) pixels: 1 up to about 960x720 (the
    font's 12-pixel cells stay readable and are never shrunk), then growing with the frame: 2
    at 1920x1080, 4 at 3840x2160."""
    w, h = size
    return float(max(1, int(min(w / 960.0, h / 540.0) + 1e-9)))


def _cut(text: str, chars: int) -> str:
    return text if len(text) <= chars else text[:max(chars - 1, 1)] + "~"


def _num(value, digits: int) -> str:
    if value is None:
        return "-"
    try:
        return f"{float(value):.{digits}f}"
    except (TypeError, ValueError):
        return str(value)


class HudPainter:
    """Draws HUD vertices into the currently bound framebuffer with alpha blending."""

    def __init__(self, ctx: moderngl.Context, font: BitmapFont | None = None) -> None:
        self.ctx = ctx
        self.font = font or default_font()
        self.program = glsl.program(ctx, "hud")
        self.texture = ctx.texture((self.font.width, self.font.height), 1, self.font.atlas.tobytes())
        self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.capacity = 0
        self.buffer = None
        self.vao = None

    def draw(self, vertices: np.ndarray, size: tuple[int, int]) -> None:
        """Draw the quads of `vertices` (n, 8) onto a `size` (w, h) pixel framebuffer."""
        if len(vertices) == 0:
            return
        data = np.ascontiguousarray(vertices, dtype=np.float32)
        if data.nbytes > self.capacity:
            if self.buffer is not None:
                self.vao.release()
                self.buffer.release()
            self.capacity = max(data.nbytes, 2 * self.capacity, 1 << 16)
            self.buffer = self.ctx.buffer(reserve=self.capacity, dynamic=True)
            self.vao = self.ctx.vertex_array(self.program, [(self.buffer, "2f 2f 4f", "in_pos", "in_uv", "in_color")])
        self.buffer.write(data.tobytes())
        self.program["u_screen"].value = (float(size[0]), float(size[1]))
        self.program["u_font"].value = 0
        self.texture.use(0)
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self.vao.render(moderngl.TRIANGLES, vertices=len(data))
        self.ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        """Free the GL objects."""
        for obj in (self.vao, self.buffer, self.texture, self.program):
            if obj is not None:
                obj.release()
