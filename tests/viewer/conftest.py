"""Fixtures of the viewer tests: one headless EGL context per test process, and the GL error state
checked clean before and after each test that uses it (as moderngl's own tests do)."""
from __future__ import annotations

import pytest

from viewer.context import create_headless

SIZE = (320, 240)


@pytest.fixture(scope="session")
def gl_context():
    ctx = create_headless()
    yield ctx
    ctx.release()


@pytest.fixture
def ctx(gl_context):
    assert gl_context.error == "GL_NO_ERROR", "GL error left by an earlier test"
    yield gl_context
    assert gl_context.error == "GL_NO_ERROR", "this test left a GL error"


@pytest.fixture
def renderer(ctx):
    from viewer.renderer import Renderer

    r = Renderer(ctx, SIZE)
    yield r
    r.release()

