"""Drop stale numba caches of the simulation's kernels.

numba checks only the defining file of a cached function, not the files of the functions it
calls: the surface kernels call sim.fields (density, culling), the droplet's and the contact's
call the density and Yu's map, the physics kernel the contact search. So when any source of a
package with kernels changed since the caches were written (size or mtime), the cached kernels
of all of them are removed and compiled afresh on first use. Runs at the import of sim.fields,
before any kernel is loaded. This is for caches beside the sources (numba's own place): the
per-user store of sim.kernel_store, where kernels normally go, keys them by the sources' content.
"""
from __future__ import annotations

import os
from pathlib import Path

from sim.kernel_store import KERNEL_PACKAGES as _PACKAGES
from sim.kernel_store import kernel_sources

_RECORD = Path(__file__).resolve().parent / "__pycache__" / "kernel-sources.stamp"


def sources_stamp() -> str:
    """Size and mtime of every source file the cached kernels are built from."""
    parts = []
    for f in kernel_sources():
        try:
            st = os.stat(f)
        except OSError:
            parts.append(f"{f.name}:absent")
            continue
        parts.append(f"{f.name}:{st.st_size}:{st.st_mtime_ns}")
    return ";".join(parts)


def drop_stale_kernel_caches() -> bool:
    """Remove the cached kernels when their sources changed; True if it removed them."""
    stamp = sources_stamp()
    try:
        if _RECORD.read_text() == stamp:
            return False
    except OSError:
        pass
    for pkg in _PACKAGES:
        cache = pkg / "__pycache__"
        if cache.is_dir():
            for f in cache.iterdir():
                if f.suffix in (".nbi", ".nbc"):
                    try:
                        f.unlink()
                    except OSError:
                        pass
    try:
        _RECORD.parent.mkdir(exist_ok=True)
        _RECORD.write_text(stamp)
    except OSError:
        pass
    return True
