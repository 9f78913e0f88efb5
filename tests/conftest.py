"""Suite-wide guards: no test may leave a non-daemon thread behind.

A non-daemon thread that outlives its test holds the interpreter at exit
(``threading._shutdown`` waits for it), so the suite would report its result
and then never end: CI sees a timeout instead of a verdict. Each test is
therefore checked for threads it started and did not end (it fails, naming
them and where they stand), and if any such thread is still alive when pytest
is done, the process is ended with pytest's own exit status after the threads'
stacks are written to stderr.

The suite runs on two pytest-xdist workers (``-n 2 --dist loadgroup`` in pyproject.toml);
``-n 0`` runs it in one process.
"""

from __future__ import annotations

import os
import sys
import threading
import time
import traceback

import pytest

_GRACE_S = 10.0  # a thread being joined or winding down gets this long after its test
_exit_status: list[int] = []


def _lingering(before: set[int] | None = None) -> list[threading.Thread]:
    return [t for t in threading.enumerate()
            if t is not threading.main_thread() and not t.daemon and t.is_alive()
            and not isinstance(t, threading._DummyThread)  # foreign (Rust/C) threads seen by Python
            and (before is None or t.ident not in before)]


def _describe(threads: list[threading.Thread]) -> str:
    frames = sys._current_frames()
    parts = []
    for t in threads:
        stack = "".join(traceback.format_stack(frames[t.ident])) if t.ident in frames else "  (no frame)\n"
        parts.append(f"thread {t.name!r} (ident {t.ident}):\n{stack}")
    return "\n".join(parts)


@pytest.fixture(autouse=True)
def _no_leaked_threads():
    before = {t.ident for t in threading.enumerate()}
    yield
    deadline = time.monotonic() + _GRACE_S
    left = _lingering(before)
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = _lingering(before)
    if left:
        pytest.fail(f"the test left {len(left)} non-daemon thread(s) running, which would hold the "
                    f"interpreter at exit:\n{_describe(left)}", pytrace=False)


def pytest_collection_modifyitems(config, items):
    """With pytest-xdist (``-n 2``, the default in pyproject.toml): every test on ArduPilot SITL
    runs on one worker, one after another (each SITL at SPEEDUP 10 wants a core of its own)."""
    sitl = os.path.join(os.path.dirname(__file__), "sitl") + os.sep
    for item in items:
        if str(item.path).startswith(sitl):
            item.add_marker(pytest.mark.xdist_group("sitl"))


def pytest_sessionfinish(session, exitstatus):
    _exit_status.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    left = _lingering()
    if not left:
        return
    sys.stderr.write(f"\nnon-daemon threads still alive after the run; ending the process so that "
                     f"the result stands:\n{_describe(left)}\n")
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_exit_status[-1] if _exit_status else 1)


def _until(pred, timeout_s: float = 5.0) -> bool:
    """Whether ``pred()`` becomes true within ``timeout_s`` (polled: the rover's state is read from its
    heartbeats, an event the test does not own)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return False


@pytest.fixture
def until():
    """``until(pred, timeout_s=5.0) -> bool``: ``pred()`` became true in time."""
    return _until
