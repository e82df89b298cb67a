"""Entry points for the daemon: show FrameStates in a window, or render them headless to files.

A frames source is an iterator of FrameState, or a callable returning the next FrameState
(None or StopIteration ends it). The window reports the tilt keys and drags to a `TiltControls`
listener (rig.manual.ManualTilt turns them into TiltSamples; the viewer reads no port):

    tilt = rig.manual.ManualTilt()
    def frames():
        world.step(tilt.poll())
        return FrameState(world.scene, world.meshes(), world.droplet_position, world.gravity_board, hud)
    viewer.app.run_window(frames, tilt=tilt)
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Protocol

from viewer.camera import Camera
from viewer.context import create_headless, create_window, display_available
from viewer.errors import ViewerFailure
from viewer.frame import FrameState
from viewer.renderer import Renderer
from viewer.video import VIDEO_SUFFIXES, VideoWriter, save_png

FrameSource = Iterator[FrameState] | Callable[[], FrameState | None]


class TiltControls(Protocol):
    """What the window tells a tilt listener: held direction keys, drags, 'level', the camera."""

    def key_down(self, direction: str) -> None: ...
    def key_up(self, direction: str) -> None: ...
    def drag(self, dx: float, dy: float) -> None: ...
    def level(self) -> None: ...
    def set_screen_axes(self, right, away) -> None: ...


def _puller(source: FrameSource) -> Callable[[], FrameState | None]:
    if callable(source) and not hasattr(source, "__next__"):
        return source
    it = iter(source)

    def pull() -> FrameState | None:
        try:
            return next(it)
        except StopIteration:
            return None

    return pull


class FrameClock:
    """Frame time (ms) and a smoothed fps of a render loop, from the wall clock (display only)."""

    def __init__(self) -> None:
        self._last: float | None = None
        self.fps = 0.0
        self.frame_ms = float("nan")

    def tick(self) -> float:
        """Mark the end of a frame; returns its duration in ms (nan for the first)."""
        now = time.perf_counter()
        if self._last is not None:
            self.frame_ms = (now - self._last) * 1000.0
            inst = 1000.0 / max(self.frame_ms, 1e-3)
            self.fps = inst if self.fps == 0.0 else 0.9 * self.fps + 0.1 * inst
        self._last = now
        return self.frame_ms

    def fill(self, hud: dict) -> dict:
        """The HUD dict with fps and frame_ms added where the source gave none."""
        out = dict(hud)
        out.setdefault("fps", self.fps if self.fps else None)
        out.setdefault("frame_ms", self.frame_ms if math.isfinite(self.frame_ms) else None)
        return out


def _with_hud(frame: FrameState, hud: dict) -> FrameState:
    return FrameState(frame.scene, frame.meshes, frame.focus, frame.gravity_board, hud)


def render_headless(source: FrameSource, out: str | Path, size: tuple[int, int] = (640, 480), fps: float = 30.0,
                    max_frames: int | None = None, draw_hud: bool = True,
                    camera: Camera | None = None, on_drawn: Callable[[int, int], None] | None = None) -> Path:
    """Render every frame of `source` offscreen (EGL) at `size` (w, h) pixels.

    out: a .mp4 or .gif path (a video at `fps`), a .png path (the last frame only), or a folder
    (numbered PNGs). Returns the path written. The HUD's frame time is the render time here.
    on_drawn(t0_ns, t1_ns): called after each frame is drawn and read back, with the start and end
    of its drawing on time.perf_counter_ns (the clock of rig.latency).
    """
    out = Path(out)
    pull = _puller(source)
    ctx = create_headless()
    renderer = Renderer(ctx, size, camera=camera)
    clock = FrameClock()
    last = None
    count = 0
    writer = None if out.suffix.lower() == ".png" else VideoWriter(out, fps)
    try:
        while max_frames is None or count < max_frames:
            frame = pull()
            if frame is None:
                break
            t0_ns = time.perf_counter_ns()
            renderer.render(_with_hud(frame, clock.fill(frame.hud)), draw_hud=draw_hud)
            image = renderer.read_rgb()
            if on_drawn is not None:
                on_drawn(t0_ns, time.perf_counter_ns())
            ms = clock.tick()
            renderer.hud.record_frame(ms)
            if writer is not None:
                writer.append(image)
            last = image
            count += 1
        if count == 0:
            raise ViewerFailure(f"{out}: the frames source gave no frame to render")
        if writer is None:
            save_png(last, out)
        else:
            writer.close()
    finally:
        renderer.release()
        ctx.release()
    return out


class WindowControls:
    """What the keys and the mouse do in the window (independent of the window library)."""

    TILT_KEYS = {"left": "left", "right": "right", "up": "up", "down": "down",
                 "a": "left", "d": "right", "w": "up", "s": "down"}

    # keys that ask the board for something: reported to on_command (rig sends the command)
    COMMAND_KEYS = {"l": "LEVEL", "g": "CALIBRATE_GYRO"}

    def __init__(self, renderer: Renderer, tilt: TiltControls | None,
                 on_command: Callable[[str], object] | None = None) -> None:
        self.renderer = renderer
        self.tilt = tilt
        self.on_command = on_command
        self.quit = False
        self.snapshot_requested = False
        self._sync_tilt_axes()

    def _sync_tilt_axes(self) -> None:
        if self.tilt is not None:
            self.tilt.set_screen_axes(*self.renderer.camera.screen_axes())

    def key(self, name: str, pressed: bool) -> None:
        """A key event; name is lower case: 'left', 'a', 'space', 'h', 'escape', 'plus', ..."""
        if name in self.TILT_KEYS and self.tilt is not None:
            (self.tilt.key_down if pressed else self.tilt.key_up)(self.TILT_KEYS[name])
            return
        if not pressed:
            return
        hud = self.renderer.hud
        if name in self.COMMAND_KEYS and self.on_command is not None:
            self.on_command(self.COMMAND_KEYS[name])
        elif name == "h":
            hud.show_help = not hud.show_help
        elif name == "u":
            hud.visible = not hud.visible
        elif name == "p":
            self.snapshot_requested = True
        elif name == "space" and self.tilt is not None:
            self.tilt.level()
        elif name in ("plus", "equal"):
            self.zoom(1.0)
        elif name == "minus":
            self.zoom(-1.0)
        elif name in ("escape", "q"):
            self.quit = True

    def drag(self, dx: float, dy: float, left: bool, right: bool) -> None:
        """Mouse drag of (dx, dy) pixels (y down): left button tilts, right button orbits."""
        if right:
            cam = self.renderer.camera
            cam.azimuth -= dx * 0.01
            cam.elevation = min(math.radians(85.0), max(math.radians(5.0), cam.elevation + dy * 0.01))
            self._sync_tilt_axes()
        elif left and self.tilt is not None:
            self.tilt.drag(dx, dy)

    def zoom(self, steps: float) -> None:
        """Zoom in (steps > 0) or out, 10 % per step."""
        cam = self.renderer.camera
        cam.distance = (cam.distance or self.renderer.last_distance) * 0.9**steps


def _key_names(keys) -> dict:
    names = {}
    for attr, name in (("LEFT", "left"), ("RIGHT", "right"), ("UP", "up"), ("DOWN", "down"), ("SPACE", "space"),
                       ("ESCAPE", "escape"), ("MINUS", "minus"), ("EQUAL", "equal"), ("NUMPAD_ADD", "plus"),
                       ("NUMPAD_SUBTRACT", "minus")):
        if hasattr(keys, attr):
            names[getattr(keys, attr)] = name
    for letter in "adswhupqlg":
        names[getattr(keys, letter.upper())] = letter
    return names


def run_window(source: FrameSource, size: tuple[int, int] = (1280, 720), title: str = "Droplet Rig",
               tilt: TiltControls | None = None, backend: str | None = None, max_frames: int | None = None,
               snapshot_dir: str | Path = ".", vsync: bool = False, camera: Camera | None = None,
               on_frame: Callable | None = None, max_fps: float | None = 120.0,
               on_drawn: Callable[[int, int], None] | None = None,
               on_command: Callable[[str], object] | None = None) -> int:
    """Show the frames of `source` in a resizable window until it ends, Esc, or max_frames.

    tilt: the TiltControls the arrow keys / WASD / left-drag drive (None: no manual tilt).
    P writes a PNG snapshot into snapshot_dir; H shows the key bindings. on_frame(window,
    renderer, controls) is called once each frame is in the window's back buffer, before the swap.
    on_command(name): the L key asks for "LEVEL" (board flat on the desk), G for "CALIBRATE_GYRO".
    on_drawn(t0_ns, t1_ns): called once each frame is presented (after the swap), with the start of
    its drawing and the presentation on time.perf_counter_ns (the clock of rig.latency).
    max_fps caps the loop (sleeping the rest of the frame) so it leaves the CPU to the sim; None: no
    cap. Returns the number of frames shown;
    ViewerFailure if no window can be opened (use render_headless then).
    """
    if not display_available():
        raise ViewerFailure("no display for a window (DISPLAY unset or DROPLET_HEADLESS=1): use render_headless")
    window = create_window(size, title, backend, vsync)
    ctx = window.ctx
    renderer = Renderer(ctx, window.buffer_size, camera=camera)
    controls = WindowControls(renderer, tilt, on_command)
    key_names = _key_names(window.keys)

    def on_key(key, action, modifiers) -> None:
        name = key_names.get(key)
        if name is not None and action in (window.keys.ACTION_PRESS, window.keys.ACTION_RELEASE):
            controls.key(name, action == window.keys.ACTION_PRESS)

    def on_drag(x, y, dx, dy) -> None:
        buttons = window.mouse_states
        controls.drag(dx, dy, left=bool(buttons.left), right=bool(buttons.right))

    window.key_event_func = on_key
    window.mouse_drag_event_func = on_drag
    window.mouse_scroll_event_func = lambda dx, dy: controls.zoom(dy)
    window.resize_func = lambda w, h: renderer.resize(window.buffer_size)
    window.exit_key = None  # Esc is handled by the controls
    pull = _puller(source)
    clock = FrameClock()
    shown = 0
    snapshots = 0
    try:
        while not window.is_closing and not controls.quit and (max_frames is None or shown < max_frames):
            frame_start = time.perf_counter()
            frame = pull()
            if frame is None:
                break
            renderer.resize(window.buffer_size)
            t0_ns = time.perf_counter_ns()
            renderer.render(_with_hud(frame, clock.fill(frame.hud)))
            if controls.snapshot_requested:
                controls.snapshot_requested = False
                snapshots += 1
                stamp = time.strftime("%Y%m%d-%H%M%S")
                save_png(renderer.read_rgb(), Path(snapshot_dir) / f"droplet-{stamp}-{snapshots}.png")
            ctx.copy_framebuffer(window.fbo, renderer.fbo)
            if on_frame is not None:
                on_frame(window, renderer, controls)
            window.swap_buffers()
            if on_drawn is not None:
                on_drawn(t0_ns, time.perf_counter_ns())
            if max_fps:
                spare = 1.0 / max_fps - (time.perf_counter() - frame_start)
                if spare > 0:
                    time.sleep(spare)
            renderer.hud.record_frame(clock.tick())
            shown += 1
    finally:
        renderer.release()
        window.close()
        window.destroy()
    return shown


def run(source: FrameSource, out: str | Path | None = None, size: tuple[int, int] | None = None, **kwargs) -> object:
    """A window when a display exists and no `out` is given, else headless rendering to `out`."""
    if out is None and display_available():
        return run_window(source, size=size or (1280, 720), **kwargs)
    if out is None:
        raise ViewerFailure("no display (or DROPLET_HEADLESS=1) and no output file given: pass a .mp4, .gif or .png path")
    allowed = {k: v for k, v in kwargs.items() if k in ("fps", "max_frames", "draw_hud", "camera")}
    return render_headless(source, out, size=size or (640, 480), **allowed)


__all__ = ["run", "run_window", "render_headless", "TiltControls", "FrameClock", "WindowControls",
           "VIDEO_SUFFIXES"]
