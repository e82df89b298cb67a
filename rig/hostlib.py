"""The one loader of the firmware core's host build, `firmware/build/host/libtiltcore.so`.

rig.filterlib (tilt filter, calibration) and rig.corelib (frame encoder, command parser) both
run C from this one library. `library()` rebuilds it first when it is missing or older than a
`firmware/core` source (`make -C firmware host`, serialised by a lock file, as parallel test
workers share the tree), loads it once, and `declare()` sets the ctypes prototypes of the
functions a module uses, with a clear Failure when the build lacks one.
"""
from __future__ import annotations

import ctypes
import fcntl
import subprocess
import threading
from pathlib import Path

from rig.errors import Failure

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE = ROOT / "firmware"
LIBRARY = FIRMWARE / "build" / "host" / "libtiltcore.so"
LOCK = FIRMWARE / "build" / ".host-build.lock"

_lib: ctypes.CDLL | None = None
_guard = threading.Lock()


def build_library() -> Path:
    """Run `make -C firmware host` under the build lock; Failure if it does not build."""
    LOCK.parent.mkdir(parents=True, exist_ok=True)
    with open(LOCK, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "host"], capture_output=True, text=True)
    if proc.returncode != 0 or not LIBRARY.exists():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        raise Failure(f"building {LIBRARY} failed: {tail[0]}")
    return LIBRARY


def library_is_stale(path: Path = LIBRARY) -> bool:
    """True when the host library is missing or older than a firmware/core source."""
    if not path.exists():
        return True
    built = path.stat().st_mtime
    return any(p.stat().st_mtime > built for p in (FIRMWARE / "core").glob("*.[ch]"))


def open_library(path: Path) -> ctypes.CDLL:
    """ctypes handle of a library file; Failure if it cannot be loaded."""
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:
        raise Failure(f"cannot load {path}: {exc}") from exc


def library() -> ctypes.CDLL:
    """The host core library, rebuilt first when missing or stale, loaded once per process."""
    global _lib
    with _guard:
        if _lib is None:
            if library_is_stale():
                build_library()
            _lib = open_library(LIBRARY)
        return _lib


def declare(lib: ctypes.CDLL, protos: dict, path: Path = LIBRARY) -> ctypes.CDLL:
    """Set argtypes/restype of each `name: (argtypes, restype)`; Failure naming a missing one."""
    for name, (args, res) in protos.items():
        try:
            fn = getattr(lib, name)
        except AttributeError as exc:
            raise Failure(f"{path} lacks {name}: rebuild with make -C firmware host") from exc
        fn.argtypes, fn.restype = args, res
    return lib
