"""The headless context and the window/headless choice."""
from __future__ import annotations

import pytest

from viewer import context
from viewer.errors import ViewerFailure


def test_headless_context_is_core_330_or_newer(ctx):
    assert ctx.version_code >= 330
    assert ctx.info["GL_RENDERER"]
    fbo = ctx.simple_framebuffer((8, 8))
    fbo.use()
    fbo.clear(0.25, 0.5, 1.0, 1.0)
    px = fbo.read(components=3)
    assert tuple(px[:3]) == (64, 128, 255)
    ctx.detect_framebuffer(0).use()  # never leave a released framebuffer bound
    fbo.release()


@pytest.mark.parametrize("value,forced", [("1", True), ("true", True), ("", False), ("0", False)])
def test_droplet_headless_env_forces_headless(monkeypatch, value, forced):
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setenv("DROPLET_HEADLESS", value)
    assert context.headless_forced() is forced
    assert context.display_available() is (not forced)


def test_no_display_means_no_window(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("DROPLET_HEADLESS", raising=False)
    assert not context.display_available()
    with pytest.raises(ViewerFailure, match="no display"):
        context.create_window((64, 64))
