"""A monospaced bitmap font atlas made from Pillow's built-in bitmap font, laid out as textured quads."""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

FIRST_CHAR, LAST_CHAR = 32, 126
COLUMNS = 16
# One HUD vertex: x, y (pixels, origin top-left), u, v, r, g, b, a.
FLOATS_PER_VERTEX = 8


class BitmapFont:
    """Glyph atlas (uint8 alpha, rows top to bottom) of printable ASCII plus one white texel."""

    def __init__(self) -> None:
        font = ImageFont.load_default_imagefont()
        left, top, right, bottom = font.getbbox("M")
        self.cell_w = int(font.getlength("M"))
        self.cell_h = int(max(bottom, font.getbbox("gjpqy|")[3])) + 1
        count = LAST_CHAR - FIRST_CHAR + 1
        rows = (count + COLUMNS - 1) // COLUMNS + 1  # the extra row holds the white texel
        image = Image.new("L", (COLUMNS * self.cell_w, rows * self.cell_h), 0)
        draw = ImageDraw.Draw(image)
        for i in range(count):
            cx, cy = (i % COLUMNS) * self.cell_w, (i // COLUMNS) * self.cell_h
            draw.text((cx, cy), chr(FIRST_CHAR + i), fill=255, font=font)
        wx, wy = 0, (rows - 1) * self.cell_h
        image.paste(255, (wx, wy, wx + 2, wy + 2))
        self.atlas = np.asarray(image, dtype=np.uint8)
        self.height, self.width = self.atlas.shape
        self._white_uv = ((wx + 1.0) / self.width, (wy + 1.0) / self.height)

    def glyph_uv(self, ch: str) -> tuple[float, float, float, float]:
        """Atlas rectangle (u0, v0, u1, v1) of a character; unknown characters map to '?'."""
        code = ord(ch)
        if not FIRST_CHAR <= code <= LAST_CHAR:
            code = ord("?")
        i = code - FIRST_CHAR
        x, y = (i % COLUMNS) * self.cell_w, (i // COLUMNS) * self.cell_h
        return x / self.width, y / self.height, (x + self.cell_w) / self.width, (y + self.cell_h) / self.height

    def text(self, s: str, x: float, y: float, scale: float, color) -> np.ndarray:
        """Vertices (6 per glyph, FLOATS_PER_VERTEX each) of a one-line string at pixel (x, y) top-left."""
        out = []
        w, h = self.cell_w * scale, self.cell_h * scale
        for k, ch in enumerate(s):
            if ch == " ":
                continue
            u0, v0, u1, v1 = self.glyph_uv(ch)
            out.append(_quad(x + k * w, y, w, h, (u0, v0, u1, v1), color))
        return np.concatenate(out) if out else np.zeros((0, FLOATS_PER_VERTEX), np.float32)

    def rect(self, x: float, y: float, w: float, h: float, color) -> np.ndarray:
        """Vertices of a solid rectangle (pixels) in `color` (r, g, b, a)."""
        u, v = self._white_uv
        return _quad(x, y, w, h, (u, v, u, v), color)

    def text_width(self, s: str, scale: float) -> float:
        """Width in pixels of a string at `scale`."""
        return len(s) * self.cell_w * scale


def _quad(x, y, w, h, uv, color) -> np.ndarray:
    u0, v0, u1, v1 = uv
    r, g, b, a = color
    corners = ((x, y, u0, v0), (x + w, y, u1, v0), (x + w, y + h, u1, v1), (x, y + h, u0, v1))
    return np.array([[*corners[i], r, g, b, a] for i in (0, 1, 2, 0, 2, 3)], dtype=np.float32)


@lru_cache(maxsize=1)
def default_font() -> BitmapFont:
    """The shared font atlas (built once per process)."""
    return BitmapFont()
