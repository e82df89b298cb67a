"""The one extra thread of the two-thread brick flood (sim.surface.regions): `both` runs two jobs
at once, the second on a worker thread woken through locks (a ThreadPoolExecutor's queue took
about 75 us to start a job here, a lock about 25 us). The kernels release the GIL, so both run
in parallel on two cores.
"""
from __future__ import annotations

import os
import threading


class _Worker:
    """The one extra thread (it floods the second region). One caller at a time: start()
    refuses while another caller's job runs."""

    def __init__(self):
        self._go = threading.Lock()
        self._go.acquire()
        self._done = threading.Lock()
        self._done.acquire()
        self._busy = threading.Lock()
        self._job = self._result = self._error = None
        threading.Thread(target=self._loop, name="surface", daemon=True).start()

    def _loop(self):
        while True:
            self._go.acquire()
            fn, args = self._job
            try:
                self._result, self._error = fn(*args), None
            except BaseException as error:  # handed to the caller by wait()
                self._result, self._error = None, error
            self._done.release()

    def start(self, fn, args) -> bool:
        """Run fn(*args) on the worker; False (nothing started) while it is busy."""
        if not self._busy.acquire(blocking=False):
            return False
        self._job = (fn, args)
        self._go.release()
        return True

    def wait(self):
        """The started job's result (its exception raised here)."""
        self._done.acquire()
        result, error = self._result, self._error
        self._job = self._result = self._error = None
        self._busy.release()
        if error is not None:
            raise error
        return result


_WORKER = []
_WORKER_MADE = threading.Lock()


def _worker() -> _Worker:
    """The worker thread (created on first use; a forked child makes its own)."""
    if not _WORKER:
        with _WORKER_MADE:
            if not _WORKER:
                _WORKER.append(_Worker())
    return _WORKER[0]


def _forget_worker() -> None:
    """In a forked child: the parent's worker thread is not there (nor a lock it held)."""
    global _WORKER_MADE
    _WORKER.clear()
    _WORKER_MADE = threading.Lock()


os.register_at_fork(after_in_child=_forget_worker)


def both(job0, job1):
    """job1 (fn, args) on the worker thread while job0 runs on this one (both one after the
    other here if another caller has the worker). Returns both results."""
    worker = _worker()
    if not worker.start(job1[0], job1[1]):
        return job0[0](*job0[1]), job1[0](*job1[1])
    try:
        first = job0[0](*job0[1])
    finally:
        second = worker.wait()
    return first, second
