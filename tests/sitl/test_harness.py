"""The SITL harness itself: a test process that dies without cleanup leaves no SITL behind."""

from __future__ import annotations

import contextlib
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


def _wait_output(sitl, text: str, timeout_s: float = 30.0) -> None:
    from tests.sitl.harness import log_tail

    deadline = time.monotonic() + timeout_s
    while text not in log_tail(sitl, 50):
        assert time.monotonic() < deadline, f"{text!r} not in the SITL's output after {timeout_s:g} s"
        time.sleep(0.05)


def test_a_sitl_that_exits_while_booting_is_named_with_its_own_output():
    from tests.sitl.harness import SitlExited, start_sitl, stop_sitl, wait_ready

    s = start_sitl(6)
    try:
        _wait_output(s, "Waiting for connection")
        os.killpg(s.pid, signal.SIGKILL)
        with pytest.raises(SitlExited, match=r"SITL instance 6 \(pid \d+\) exited while booting: .*SERIAL0"):
            wait_ready(s, timeout_s=30)
    finally:
        stop_sitl(s)


def test_a_silent_link_while_booting_is_opened_again_and_the_boot_completes():
    """The SITL frozen (SIGSTOP) for longer than the silence limit right after the link opened:
    wait_ready connects again and the instance still becomes ready."""
    import threading

    from tests.sitl.harness import start_sitl, stop_sitl, wait_ready

    s = start_sitl(6)
    try:
        result = {}
        t = threading.Thread(target=lambda: result.update(r=wait_ready(s, timeout_s=90, silence_s=2.0)))
        t.start()
        _wait_output(s, "Connection on serial port")       # SERIAL0 accepted wait_ready's link
        os.killpg(s.pid, signal.SIGSTOP)
        time.sleep(4.0)
        os.killpg(s.pid, signal.SIGCONT)
        t.join(120)
        assert not t.is_alive() and "r" in result, "wait_ready did not return"
        assert result["r"].reconnects >= 1 and result["r"].fix_type >= 3, result["r"]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(s.pid, signal.SIGCONT)
        stop_sitl(s)
