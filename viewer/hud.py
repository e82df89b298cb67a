"""The HUD: fps, frame time against the thesis's 18 ms line, pitch/roll gauge, link and surface
statistics, key bindings; laid out as quads in pixels (pure NumPy) and drawn in GL by HudPainter."""
from __future__ import annotations

import math
from collections import deque

import moderngl
import numpy as np

from viewer import glsl
from viewer.font import FLOATS_PER_VERTEX, BitmapFont, default_font
from viewer.transforms import pitch_roll

SMOOTH_MS = 18.0  # thesis ch. 8: the droplet moved smoothly at <= 18 ms per frame
GRAPH_MAX_MS = 2.0 * SMOOTH_MS
GAUGE_RANGE = math.radians(45.0)  # tilt at the gauge's rim

WHITE = (1.0, 1.0, 1.0, 1.0)
DIM = (0.80, 0.85, 0.90, 1.0)
PANEL = (0.05, 0.07, 0.10, 0.62)
GOOD = (0.35, 0.85, 0.40, 0.95)
BAD = (0.95, 0.35, 0.25, 0.95)
LINE = (1.0, 0.85, 0.2, 1.0)

KEY_BINDINGS = (
    ("arrows / WASD", "tilt the level (no board)"),
    ("left drag", "tilt the level (no board)"),
    ("space", "level the board"),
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
        scale = 2.0 if h >= 1000 else 1.0
        f = self.font
        lh = f.cell_h * scale + 2
        parts = []
        lines = self.lines(hud, gravity_board, triangles)
        graph_w, graph_h = 180 * scale, 28 * scale
        panel_w = max(max(f.text_width(s, scale) for s in lines), graph_w) + 12
        panel_h = len(lines) * lh + graph_h + 16
        parts.append(f.rect(4, 4, panel_w, panel_h, PANEL))
        y = 9.0
        for s in lines[:1]:
            parts.append(f.text(s, 10, y, scale, WHITE))
            y += lh
        parts.append(self._graph(10, y, graph_w, graph_h))
        y += graph_h + 4
        for s in lines[1:]:
            parts.append(f.text(s, 10, y, scale, DIM))
            y += lh
        pitch, roll = hud.get("pitch"), hud.get("roll")
        if pitch is None or roll is None:
            pitch, roll = pitch_roll(np.asarray(gravity_board, float))
        parts.append(self._gauge(w - 92 * scale - 6, 4, 92 * scale, pitch, roll, scale))
        hint = "H: key bindings"
        parts.append(f.rect(4, h - lh - 8, f.text_width(hint, scale) + 10, lh + 4, PANEL))
        parts.append(f.text(hint, 9, h - lh - 5, scale, DIM))
        if self.show_help:
            parts.append(self._help(w, h, scale))
        return np.concatenate(parts).astype(np.float32, copy=False)

    def _graph(self, x: float, y: float, w: float, h: float) -> np.ndarray:
        f = self.font
        parts = [f.rect(x, y, w, h, (0.0, 0.0, 0.0, 0.45))]
        n = self.frame_ms.maxlen or 1
        bar_w = w / n
        for i, ms in enumerate(self.frame_ms):
            bh = min(ms, GRAPH_MAX_MS) / GRAPH_MAX_MS * h
            parts.append(f.rect(x + i * bar_w, y + h - bh, max(bar_w - 0.5, 0.5), bh, GOOD if ms <= SMOOTH_MS else BAD))
        line_y = y + h - SMOOTH_MS / GRAPH_MAX_MS * h
        parts.append(f.rect(x, line_y, w, 1.0, LINE))
        return np.concatenate(parts)

    def _gauge(self, x: float, y: float, size: float, pitch: float, roll: float, scale: float) -> np.ndarray:
        """Square gauge: the dot is where the board's low side points (right = pitch +, down = roll +)."""
        f = self.font
        lh = f.cell_h * scale + 2
        parts = [f.rect(x, y, size, size + 2 * lh + 6, PANEL)]
        cx, cy, r = x + size / 2, y + size / 2, size / 2 - 6
        parts.append(f.rect(cx - r, cy, 2 * r, 1, DIM))
        parts.append(f.rect(cx, cy - r, 1, 2 * r, DIM))
        for k in range(48):  # rim at +-45 degrees
            a = 2 * math.pi * k / 48
            parts.append(f.rect(cx + r * math.cos(a) - 1, cy + r * math.sin(a) - 1, 2, 2, DIM))
        px = cx + max(-1.0, min(1.0, pitch / GAUGE_RANGE)) * r
        py = cy + max(-1.0, min(1.0, roll / GAUGE_RANGE)) * r
        parts.append(f.rect(px - 4 * scale, py - 4 * scale, 8 * scale, 8 * scale, LINE))
        parts.append(f.text(f"pitch {math.degrees(pitch):+6.1f}", x + 6, y + size + 2, scale, WHITE))
        parts.append(f.text(f"roll  {math.degrees(roll):+6.1f}", x + 6, y + size + 2 + lh, scale, WHITE))
        return np.concatenate(parts)

    def _help(self, w: int, h: int, scale: float) -> np.ndarray:
        f = self.font
        lh = f.cell_h * scale + 3
        rows = [f"{k:<14} {v}" for k, v in KEY_BINDINGS]
        pw = max(f.text_width(s, scale) for s in rows) + 20
        ph = (len(rows) + 1) * lh + 16
        x, y = (w - pw) / 2, (h - ph) / 2
        parts = [f.rect(x, y, pw, ph, (0.03, 0.04, 0.06, 0.85)), f.text("Key bindings", x + 10, y + 8, scale, LINE)]
        for i, s in enumerate(rows):
            parts.append(f.text(s, x + 10, y + 8 + (i + 1) * lh, scale, WHITE))
        return np.concatenate(parts)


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
