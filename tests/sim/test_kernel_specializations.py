"""The brick flood's chain of kernels is compiled once per argument types, not once per literal.

While numba types a kernel it compiles each kernel that it calls for the argument types it meets,
a counter's transient Literal[int](0) included (sim.surface.bricks, module docstring): the brick
batch was compiled four times per process, the surface engine's warm-up 2.4 times as long. These
tests read numba's on-disk index of the chain's kernels (written by `make test`'s rig.warm, or by
sim.surface.warm here) and fail on a cached specialization with a literal argument.
"""
from __future__ import annotations

import pytest
from numba.core import types

from sim.surface import bricks, regions, warm

CHAIN = [
    regions.brick_extract_kernel, regions.new_region, regions.flood_region, regions.flood_new_region,
    regions.hand_over_or_join, bricks.seed_keys, bricks._seed_identity, bricks._brick_batch,
    bricks._refine_new_vertices, bricks._refine_centre_batch,
]


def _literals(ty) -> list[str]:
    """The literal types inside an argument type (tuples searched through)."""
    if isinstance(ty, types.Literal):
        return [str(ty)]
    if isinstance(ty, types.BaseTuple):
        return [lit for t in ty for lit in _literals(t)]
    return []


def _cached_signatures(kernel) -> list[tuple]:
    """The argument types of each specialization of `kernel` in numba's cache index."""
    return [key[0] for key in kernel._cache._cache_file._load_index()]


@pytest.fixture(scope="module")
def warmed():
    """Every kernel extract runs, compiled or loaded: then each is in numba's cache index."""
    warm()


@pytest.mark.parametrize("kernel", CHAIN, ids=lambda k: k.py_func.__name__)
def test_no_specialization_for_a_literal(warmed, kernel):
    signatures = _cached_signatures(kernel)
    assert signatures, f"{kernel.py_func.__name__} is not in numba's cache after an extraction"
    params = kernel.py_func.__code__.co_varnames[:kernel.py_func.__code__.co_argcount]
    for sig in signatures:
        found = {p: lits for p, t in zip(params, sig) if (lits := _literals(t))}
        assert not found, f"{kernel.py_func.__name__} compiled for literal arguments {found}"


def test_the_brick_batch_is_compiled_once(warmed):
    assert len(_cached_signatures(bricks._brick_batch)) == 1
