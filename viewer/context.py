"""OpenGL contexts: headless EGL (Mesa llvmpipe without a GPU) or a moderngl-window window."""
from __future__ import annotations

import os

import moderngl

from viewer.errors import ViewerFailure

GL_REQUIRE = 330
WINDOW_BACKENDS = ("pyglet", "glfw")


def create_headless() -> moderngl.Context:
    """A standalone EGL context (no display needed); ViewerFailure with the reason if there is none."""
    try:
        return moderngl.create_context(standalone=True, backend="egl", require=GL_REQUIRE)
    except Exception as exc:  # glcontext raises plain Exception with the EGL reason
        raise ViewerFailure(f"cannot create a headless OpenGL context (EGL): {exc}; "
                      "install libegl1 libgl1 (scripts/install-system-packages.sh)") from exc


def headless_forced() -> bool:
    """True when DROPLET_HEADLESS=1 (or true/yes) asks for headless rendering."""
    return os.environ.get("DROPLET_HEADLESS", "").strip().lower() in ("1", "true", "yes")


def display_available() -> bool:
    """True when a window could be opened: a display is set and headless is not forced."""
    if headless_forced():
        return False
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def create_window(size: tuple[int, int] = (1280, 720), title: str = "Droplet Rig", backend: str | None = None,
                  vsync: bool = False):
    """Open a resizable moderngl-window window (pyglet, else glfw); ViewerFailure if none opens."""
    import moderngl_window as mglw

    if headless_forced():
        raise ViewerFailure("DROPLET_HEADLESS is set: not opening a window")
    if not display_available():
        raise ViewerFailure("no display (DISPLAY is not set): render headless instead")
    errors = []
    for name in ([backend] if backend else WINDOW_BACKENDS):
        try:
            cls = mglw.get_local_window_cls(name)
            window = cls(title=title, size=tuple(size), resizable=True, vsync=vsync, gl_version=(3, 3))
            return window
        except Exception as exc:  # pyglet/glfw raise their own types when no display or no library
            errors.append(f"{name}: {exc}")
    raise ViewerFailure("cannot open a window: " + "; ".join(errors))
