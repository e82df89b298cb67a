"""The one extra thread of the two-thread brick flood (sim.surface.regions): `both` runs two jobs
at once, the second on a worker thread woken through locks (a ThreadPoolExecutor's queue took
about 75 us to start a job here, a lock about 25 us). The kernels release the GIL, so both run
in parallel on two cores.

A job the worker has not begun by the time the caller's own is done is taken back and run by
the caller: on a machine whose other core is busy with other processes the worker may wait
milliseconds for a core, and the caller would otherwise sit idle that long (two threads then
cost up to twice one thread's time); so two threads take at most about one thread's time plus
the split, whatever the other load.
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
            fn, args, claim = self._job
            if not claim.acquire(blocking=False):
                # taken back by the caller before this thread began it: nobody waits for it
                self._job = None
                self._busy.release()
                continue
            try:
                self._result, self._error = fn(*args), None
            except BaseException as error:  # handed to the caller by wait()
                self._result, self._error = None, error
            self._done.release()

    def start(self, fn, args) -> bool:
        """Run fn(*args) on the worker; False (nothing started) while it is busy."""
        if not self._busy.acquire(blocking=False):
            return False
        self._job = (fn, args, threading.Lock())
        self._go.release()
        return True

    def take_back(self) -> bool:
        """Whether the started job had not begun and is now the caller's to run (True: the
        worker frees itself when it wakes; start() refuses until then), else wait() for it."""
        return self._job[2].acquire(blocking=False)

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


TAKE_BACK = True  # False: always wait for the worker (for comparisons)


def both(job0, job1):
    """job1 (fn, args) on the worker thread while job0 runs on this one (both one after the
    other here if another caller has the worker, or if the worker has not begun job1 when job0
    is done). Returns both results."""
    worker = _worker()
    if not worker.start(job1[0], job1[1]):
        return job0[0](*job0[1]), job1[0](*job1[1])
    taken = False
    try:
        first = job0[0](*job0[1])
    finally:
        taken = TAKE_BACK and worker.take_back()
        if not taken:
            second = worker.wait()
    if taken:
        second = job1[0](*job1[1])
    return first, second


