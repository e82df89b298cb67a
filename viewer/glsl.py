"""Loads the viewer's GLSL programs: one file per program, stages selected by #define."""
from __future__ import annotations

from functools import cache
from importlib import resources

import moderngl

SHADER_DIR = resources.files("viewer") / "shaders"


@cache
def _source(name: str) -> str:
    return (SHADER_DIR / f"{name}.glsl").read_text()


def _stage(source: str, define: str) -> str:
    version, _, body = source.partition("\n")
    return f"{version}\n#define {define}\n{body}"


def program(ctx: moderngl.Context, name: str) -> moderngl.Program:
    """Compile and link viewer/shaders/<name>.glsl for this context."""
    src = _source(name)
    return ctx.program(vertex_shader=_stage(src, "VERTEX_SHADER"), fragment_shader=_stage(src, "FRAGMENT_SHADER"))
