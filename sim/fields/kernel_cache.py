"""Drop stale numba caches of the simulation's kernels.

numba checks only the defining file of a cached function, not the files of the functions it
calls: the surface kernels call sim.fields (density, culling), the droplet's and the contact's
call the density and Yu's map, the physics kernel the contact search. So when any source of a
package with kernels changed since the caches were written (size or mtime), the cached kernels
of all of them are removed and compiled afresh on first use. Runs at the import of sim.fields,
before any kernel is loaded.
"""
from __future__ import annotations

import os
from pathlib import Path

_SIM = Path(__file__).resolve().parent.parent
# every folder of sim whose modules define numba kernels (sim/ itself: the physics kernel)
_PACKAGES = (_SIM / "fields", _SIM / "surface", _SIM / "shape", _SIM / "droplet", _SIM / "contact",
             _SIM / "movement", _SIM)
_RECORD = _SIM / "fields" / "__pycache__" / "kernel-sources.stamp"


def sources_stamp() -> str:
    """Size and mtime of every source file the cached kernels are built from."""
    files = [f for pkg in _PACKAGES for f in sorted(pkg.glob("*.py"))]
    parts = []
    for f in files:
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
