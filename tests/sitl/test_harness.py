"""The SITL harness itself: a test process that dies without cleanup leaves no SITL behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.sitl.harness import REPO, skip_reason

pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()[0] != "Z"


def test_a_sigkilled_test_process_leaves_no_sitl():
    code = ("import sys, time\n"
            f"sys.path.insert(0, {str(REPO)!r})\n"
            "from tests.sitl.harness import start_sitl\n"
            "s = start_sitl(7)\n"
            "print(s.pid, flush=True)\n"
            "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    sitl_pid = None
    try:
        sitl_pid = int(parent.stdout.readline())
        assert _alive(sitl_pid)
        parent.send_signal(signal.SIGKILL)               # no finally, no fixture teardown
        parent.wait(timeout=5)
        deadline = time.monotonic() + 10
        while _alive(sitl_pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(sitl_pid), "the SITL outlived its test process by 10 s"
    finally:
        if parent.poll() is None:
            parent.kill()
        parent.stdout.close()
        if sitl_pid is not None and _alive(sitl_pid):
            os.killpg(sitl_pid, signal.SIGKILL)
