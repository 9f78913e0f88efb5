"""A cancel token: one caller (the thread a signal lands in) asks several exchanges to stop.

An upload runs on worker threads and the link's reader thread; a Ctrl-C or SIGTERM lands in
the main thread. The main thread calls :meth:`Cancel.cancel` (best from a signal handler, as ``mtusp upload``
does: no KeyboardInterrupt then lands inside the clean-up); every exchange watching the token
(:meth:`Cancel.watch`) is ended at once, and the uploader then leaves the vehicle with no
partial mission (:mod:`mission_io.protocol`).
"""

from __future__ import annotations

import contextlib
import threading
from typing import Callable, Iterator

__all__ = ["Cancel", "CANCELLED"]

CANCELLED = "interrupted"
"""The ``error`` an exchange ended by a cancel carries."""


class Cancel:
    """Set once; callbacks registered with :meth:`watch` run when it is (or at once if it was)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._callbacks: dict[int, Callable[[], None]] = {}
        self._next = 0
        self._set = threading.Event()
        self.signum: int | None = None
        """The signal that cancelled, when a signal handler did (:meth:`cancel`)."""

    @property
    def cancelled(self) -> bool:
        return self._set.is_set()

    def cancel(self, signum: int | None = None) -> None:
        """Set the token and call every watcher (again, if called again: the callbacks are idempotent,
        and a call cut short by a signal is then completed)."""
        with self._lock:
            if not self._set.is_set():
                self.signum = signum
                self._set.set()
            callbacks = list(self._callbacks.values())
        for fn in callbacks:
            fn()

    @contextlib.contextmanager
    def watch(self, fn: Callable[[], None]) -> Iterator[None]:
        """Call ``fn`` when the token is cancelled while the block runs (at once if it already is)."""
        with self._lock:
            self._next += 1
            handle = self._next
            self._callbacks[handle] = fn
            already = self._set.is_set()
        if already:
            fn()
        try:
            yield
        finally:
            with self._lock:
                self._callbacks.pop(handle, None)
