"""Where numba keeps the simulation's compiled kernels: a per-user store keyed by their sources.

numba's own cache sits in `__pycache__` beside each source, so every clone, worktree or venv of
the project compiles the kernels afresh (minutes: docs/benchmarks.md, warm-up). Here a kernel
defined under `sim/` is cached in `<store>/<key>/<sub-package>/`, where the key is a SHA-256 of
the content of every kernel source (the packages of KERNEL_PACKAGES): a fresh clone of the same
sources finds them compiled, and any change of any kernel source gives a new key (numba checks
only a kernel's own file, while the surface kernels carry code of sim.fields in them). The store
is `$DROPLET_KERNEL_STORE`, else `$XDG_CACHE_HOME/droplet-rig/kernels` (`~/.cache/...`); the
KEEP most recently used keys are kept, older ones removed. `DROPLET_KERNEL_STORE=in-tree`, a set
`NUMBA_CACHE_DIR`, or a store that cannot be written leave numba's own locations.

`sim/__init__.py` names SharedKernelLocator, then NumbaOwnLocator (numba's own list), as numba's
cache locators (numba builds a kernel's cache when the kernel is defined, so this must come
before any kernel module loads). numba checks its own version, the Python version, the CPU and
each file's content in the index.
"""
from __future__ import annotations

import functools
import hashlib
import os
import shutil
from pathlib import Path

from numba.core import caching, config

_SIM = Path(__file__).resolve().parent
# every folder of sim whose modules define numba kernels (sim/ itself: the physics kernel)
KERNEL_PACKAGES = tuple(_SIM / p for p in ("fields", "surface", "shape", "droplet", "contact", "movement")) + (_SIM,)
KEEP = 4
ENV = "DROPLET_KERNEL_STORE"


def kernel_sources() -> list[Path]:
    """The source files the cached kernels are built from, in a fixed order."""
    return [f for pkg in KERNEL_PACKAGES for f in sorted(pkg.glob("*.py"))]


@functools.lru_cache(maxsize=1)
def store_key() -> str:
    """SHA-256 (hex, 20 digits) of the path under sim/ and content of every kernel source."""
    digest = hashlib.sha256()
    for f in kernel_sources():
        digest.update(f.relative_to(_SIM).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return digest.hexdigest()[:20]


def store_base() -> Path | None:
    """The store's folder (all keys), or None when kernels are to stay in numba's own places."""
    env = os.environ.get(ENV, "")
    if env == "in-tree":
        return None
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "droplet-rig" / "kernels"


def prune(base: Path, key: str, keep: int = KEEP) -> list[Path]:
    """Remove all but the `keep` most recently used key folders of the store (`key`, in use now,
    always stays); returns those removed."""
    try:
        others = sorted((d for d in base.iterdir() if d.is_dir() and d.name != key),
                        key=lambda d: d.stat().st_mtime, reverse=True)
    except OSError:
        return []
    removed = others[keep - 1:]
    for d in removed:
        shutil.rmtree(d, ignore_errors=True)
    return removed


@functools.lru_cache(maxsize=1)
def store_root() -> Path | None:
    """This process's key folder of the store (created, marked as used now, the store pruned),
    or None when it is not to be used or cannot be written."""
    base = store_base()
    if base is None:
        return None
    root = base / store_key()
    try:
        root.mkdir(parents=True, exist_ok=True)
        os.utime(root)
    except OSError:
        return None
    prune(base, root.name)
    return root


class SharedKernelLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba cache locator: kernels under sim/ into the store's key folder (see the module)."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        sub = Path(py_file).resolve().parent.relative_to(_SIM)
        self._cache_path = str(store_root() / sub)

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        if config.CACHE_DIR:
            return None  # the user's own NUMBA_CACHE_DIR
        try:
            Path(py_file).resolve().relative_to(_SIM)
        except (ValueError, OSError):
            return None  # not a kernel of sim (the benchmarks' own, for instance)
        if store_root() is None:
            return None
        return super().from_function(py_func, py_file)


def _numba_locators() -> list:
    """The running numba's own cache locators, in its order (CacheImpl since numba 0.68)."""
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    return impl._locator_classes


class NumbaOwnLocator:
    """numba cache locator: the first of the running numba's own locators that takes the function
    (so naming this after SharedKernelLocator keeps numba's own order, whatever its version)."""

    @classmethod
    def from_function(cls, py_func, py_file):
        for locator in _numba_locators():
            found = locator.from_function(py_func, py_file)
            if found is not None:
                return found
        return None
