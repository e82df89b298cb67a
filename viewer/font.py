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
        return tuple(float(v) for v in self._glyph_uvs(np.array([ord(ch)]))[0])

    def _glyph_uvs(self, codes: np.ndarray) -> np.ndarray:
        codes = np.where((codes >= FIRST_CHAR) & (codes <= LAST_CHAR), codes, ord("?")) - FIRST_CHAR
        x = (codes % COLUMNS) * self.cell_w
        y = (codes // COLUMNS) * self.cell_h
        return np.stack([x / self.width, y / self.height, (x + self.cell_w) / self.width,
                         (y + self.cell_h) / self.height], axis=1)

    def text(self, s: str, x: float, y: float, scale: float, color) -> np.ndarray:
        """Vertices (6 per glyph, FLOATS_PER_VERTEX each) of a one-line string at pixel (x, y) top-left."""
        codes = np.frombuffer(s.encode("latin-1", "replace"), np.uint8).astype(np.int64)
        keep = np.nonzero(codes != ord(" "))[0]
        if not len(keep):
            return np.zeros((0, FLOATS_PER_VERTEX), np.float32)
        w, h = self.cell_w * scale, self.cell_h * scale
        n = len(keep)
        return quads(x + keep * w, np.full(n, y), np.full(n, w), np.full(n, h), self._glyph_uvs(codes[keep]),
                     np.broadcast_to(np.asarray(color, np.float32), (n, 4)))

    def rect(self, x: float, y: float, w: float, h: float, color) -> np.ndarray:
        """Vertices of a solid rectangle (pixels) in `color` (r, g, b, a)."""
        return self.rects(np.array([x]), np.array([y]), np.array([w]), np.array([h]), np.asarray(color)[None, :])

    def rects(self, x, y, w, h, colors) -> np.ndarray:
        """Vertices of n solid rectangles: arrays x, y, w, h (n,) pixels and colors (n, 4)."""
        u, v = self._white_uv
        n = len(x)
        return quads(x, y, w, h, np.broadcast_to(np.array([u, v, u, v]), (n, 4)), colors)

    def text_width(self, s: str, scale: float) -> float:
        """Width in pixels of a string at `scale`."""
        return len(s) * self.cell_w * scale


class QuadBatch:
    """Collects rectangles and text, then builds all their vertices in one vectorised pass."""

    def __init__(self, font: BitmapFont) -> None:
        self.font = font
        self._parts: list[tuple[np.ndarray, ...]] = []  # (x, y, w, h, uv, colors) arrays

    def rect(self, x: float, y: float, w: float, h: float, color) -> None:
        """A solid rectangle (pixels), colour (r, g, b, a)."""
        self.rects(np.array([x]), np.array([y]), np.array([w]), np.array([h]), np.asarray(color, float)[None, :])

    def rects(self, x, y, w, h, colors) -> None:
        """n solid rectangles: arrays x, y, w, h (n,) and colors (n, 4)."""
        u, v = self.font._white_uv
        n = len(x)
        self._parts.append((np.asarray(x, float), np.asarray(y, float), np.asarray(w, float), np.asarray(h, float),
                            np.broadcast_to(np.array([u, v, u, v]), (n, 4)),
                            np.broadcast_to(np.asarray(colors, float), (n, 4))))

    def text(self, s: str, x: float, y: float, scale: float, color) -> None:
        """One line of text with its top-left corner at pixel (x, y)."""
        f = self.font
        codes = np.frombuffer(s.encode("latin-1", "replace"), np.uint8).astype(np.int64)
        keep = np.nonzero(codes != ord(" "))[0]
        n = len(keep)
        if n:
            w, h = f.cell_w * scale, f.cell_h * scale
            self._parts.append((x + keep * w, np.full(n, float(y)), np.full(n, w), np.full(n, h),
                                f._glyph_uvs(codes[keep]), np.broadcast_to(np.asarray(color, float), (n, 4))))

    def vertices(self) -> np.ndarray:
        """(6 n, 8) float32 vertices of everything added, in the order added (later on top)."""
        if not self._parts:
            return np.zeros((0, FLOATS_PER_VERTEX), np.float32)
        cols = [np.concatenate([p[k] for p in self._parts]) for k in range(6)]
        return quads(*cols)


# The two triangles of a quad: corners (0, 1, 2) and (0, 2, 3), as offsets along x and y.
_DX = np.array([0.0, 1.0, 1.0, 0.0, 1.0, 0.0])
_DY = np.array([0.0, 0.0, 1.0, 0.0, 1.0, 1.0])


def quads(x, y, w, h, uv, colors) -> np.ndarray:
    """(6 n, 8) float32 vertices of n axis-aligned quads: x, y, w, h (n,), uv (n, 4), colors (n, 4)."""
    x, y, w, h = (np.asarray(a, np.float64)[:, None] for a in (x, y, w, h))
    uv = np.asarray(uv, np.float64)
    out = np.empty((len(x), 6, FLOATS_PER_VERTEX), np.float32)
    out[:, :, 0] = x + w * _DX
    out[:, :, 1] = y + h * _DY
    out[:, :, 2] = uv[:, [0]] + (uv[:, [2]] - uv[:, [0]]) * _DX
    out[:, :, 3] = uv[:, [1]] + (uv[:, [3]] - uv[:, [1]]) * _DY
    out[:, :, 4:] = np.asarray(colors, np.float32)[:, None, :]
    return out.reshape(-1, FLOATS_PER_VERTEX)


@lru_cache(maxsize=1)
def default_font() -> BitmapFont:
    """The shared font atlas (built once per process)."""
    return BitmapFont()
