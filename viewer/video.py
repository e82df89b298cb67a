"""Image and video output: PNG snapshots and sequences, MP4 (imageio-ffmpeg, H.264), GIF (Pillow)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from PIL import Image

from viewer.errors import ViewerFailure, ViewerInputError

VIDEO_SUFFIXES = (".mp4", ".gif")


def parse_size(text: str) -> tuple[int, int]:
    """'WxH' (e.g. '1280x720') to (w, h) pixels; ViewerInputError naming the argument otherwise."""
    m = re.fullmatch(r"\s*(\d{1,5})\s*[xX]\s*(\d{1,5})\s*", str(text))
    if not m:
        raise ViewerInputError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1280x720")
    w, h = int(m.group(1)), int(m.group(2))
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ViewerInputError(f"--size {text!r}: width and height must be between 16 and 8192 pixels")
    return w, h


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an (h, w, 3) uint8 image as PNG; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.asarray(image, np.uint8)).save(path, format="PNG")
    return path


class VideoWriter:
    """Appends frames to a video file (.mp4 or .gif) or to a folder of numbered PNGs (any other path).

    fps: frames per second of the video. Use as a context manager or call close().
    """

    def __init__(self, path: str | Path, fps: float = 30.0) -> None:
        self.path = Path(path)
        self.fps = float(fps)
        if not self.fps > 0:
            raise ViewerInputError(f"{self.path}: frame rate must be positive, got {fps}")
        self.kind = self.path.suffix.lower() if self.path.suffix.lower() in VIDEO_SUFFIXES else "png"
        self.count = 0
        self._size = None
        self._gif_frames: list[Image.Image] = []
        self._mp4 = None
        if self.kind == "png":
            self.path.mkdir(parents=True, exist_ok=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)

    def append(self, image: np.ndarray) -> None:
        """Add one (h, w, 3) uint8 frame; all frames must have the size of the first."""
        image = np.asarray(image, np.uint8)
        if self._size is None:
            self._size = image.shape
        elif image.shape != self._size:
            raise ViewerFailure(f"{self.path}: frame {self.count} is {image.shape}, the video is {self._size}")
        if self.kind == "png":
            save_png(image, self.path / f"frame_{self.count:06d}.png")
        elif self.kind == ".gif":
            self._gif_frames.append(Image.fromarray(image).convert("P", palette=Image.Palette.ADAPTIVE, colors=255))
        else:
            if self._mp4 is None:
                import imageio.v2 as imageio

                self._mp4 = imageio.get_writer(self.path, format="FFMPEG", mode="I", fps=self.fps, codec="libx264",
                                               pixelformat="yuv420p", quality=7, macro_block_size=1)
            self._mp4.append_data(_even(image))
        self.count += 1

    def close(self) -> Path:
        """Finish the file; returns its path."""
        if self.kind == ".gif" and self._gif_frames:
            first, rest = self._gif_frames[0], self._gif_frames[1:]
            first.save(self.path, format="GIF", save_all=True, append_images=rest, loop=0,
                       duration=max(20, int(round(1000.0 / self.fps))), optimize=False)
            self._gif_frames = []
        if self._mp4 is not None:
            self._mp4.close()
            self._mp4 = None
        return self.path

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _even(image: np.ndarray) -> np.ndarray:
    """H.264 in yuv420p needs even sizes: repeat the last row/column where one is odd."""
    h, w = image.shape[:2]
    if h % 2:
        image = np.concatenate([image, image[-1:]], axis=0)
    if w % 2:
        image = np.concatenate([image, image[:, -1:]], axis=1)
    return np.ascontiguousarray(image)


def write(frames, path: str | Path, fps: float = 30.0) -> int:
    """Write an iterable of (h, w, 3) uint8 frames to `path` (.mp4, .gif or a PNG folder); frame count."""
    with VideoWriter(path, fps) as writer:
        for image in frames:
            writer.append(image)
        return writer.count
