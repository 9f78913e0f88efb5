"""Signals end `mtusp demo` cleanly, and no child outlives it, whatever ends it."""

import os
import signal
import subprocess
import sys
import time

import pytest

from fleet.childenv import child_env


def _children(pid: int) -> set[int]:
    """Every descendant of ``pid`` now (from /proc)."""
    out: set[int] = set()
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            tids = os.listdir(f"/proc/{p}/task")
        except FileNotFoundError:
            continue
        for tid in tids:
            try:
                with open(f"/proc/{p}/task/{tid}/children") as f:
                    kids = [int(k) for k in f.read().split()]
            except FileNotFoundError:
                continue
            for k in kids:
                if k not in out:
                    out.add(k)
                    todo.append(k)
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _start_demo(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "mtusp", "demo", "--time-scale", "1", "--kill", "none",
                             "--out-dir", str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=child_env())
    lines = []
    deadline = time.monotonic() + 120
    for line in proc.stdout:
        lines.append(line)
        if "holds plan v1" in line:
            break
        assert time.monotonic() < deadline, "".join(lines)
    else:
        pytest.fail("demo ended before the rovers held plan v1:\n" + "".join(lines))
    return proc, lines


def _wait_gone(pids: set[int], timeout_s: float) -> set[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        left = {p for p in pids if _alive(p)}
        if not left:
            return set()
        time.sleep(0.2)
    return {p for p in pids if _alive(p)}


def test_sigkill_leaves_no_child_running(tmp_path):
    proc, _ = _start_demo(tmp_path)
    kids = _children(proc.pid)
    assert len(kids) >= 3, "expected mock rovers and bridge processes"
    proc.kill()
    proc.wait(timeout=10)
    left = _wait_gone(kids, 20.0)
    for p in left:
        os.kill(p, signal.SIGKILL)
    assert not left, f"{len(left)} children outlived a SIGKILLed demo"


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    proc, lines = _start_demo(tmp_path)
    kids = _children(proc.pid)
    proc.send_signal(signal.SIGTERM)
    rest, _ = proc.communicate(timeout=60)
    left = _wait_gone(kids, 20.0)
    for p in left:
        os.kill(p, signal.SIGKILL)
    assert not left, f"{len(left)} children outlived a SIGTERMed demo"
    assert proc.returncode == 143, "".join(lines) + rest  # 128 + SIGTERM, as shells report it
    assert "Traceback" not in rest, rest
    out = tmp_path / "out"
    assert (out / "summary.json").is_file() and (out / "paths.png").is_file(), rest
    from mission_io.mcaplog import log_info

    info = log_info(out / "run.mcap")  # a footer was written: the log reads without recovery
    assert info is not None
