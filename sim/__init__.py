"""The droplet simulation: density fields, surface extraction, shape, movement, contact, world.

Advances on device time only (fixed substeps); no wall clock, no unseeded randomness.
"""
import os as _os
import sys as _sys

# numba's cache locators: the kernels of sim in a per-user store keyed by their sources
# (sim.kernel_store), everything else where numba's own locators put it. Set before any kernel
# module loads (numba picks a kernel's locator when the kernel is defined); numba reads the
# variable at its import, or from its config when it was imported before sim.
_LOCATORS = "sim.kernel_store.SharedKernelLocator,sim.kernel_store.NumbaOwnLocator"
if not _os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
    _os.environ["NUMBA_CACHE_LOCATOR_CLASSES"] = _LOCATORS
    if "numba.core.config" in _sys.modules:
        _sys.modules["numba.core.config"].CACHE_LOCATOR_CLASSES = _LOCATORS
