"""Recovering a killed run's log: a prefix kept wherever the file is cut, a complete log unchanged, an idle log
flushed within its interval. (A SIGKILLed writer repaired by `mtusp log recover`: tests/app/test_log.py,
with this module's writer.)"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from mission_io.mcaplog import RecoverError, RunLog, iter_records, read_summary, recover

REPO = Path(__file__).resolve().parents[3]
CHUNK = 4096
PAD = "x" * 40

CHILD = textwrap.dedent(f"""
    import sys
    sys.path.insert(0, {str(REPO)!r})
    from mission_io.mcaplog import RunLog
    log = RunLog(sys.argv[1], chunk_size={CHUNK}, flush_interval_s=60.0)
    log.plan({{"vehicles": [{{"id": "ugv1", "waypoints": [[0, 0]]}}], "sensor_range": None, "alpha": 1.0}}, 0, "initial")
    i = 0
    while True:
        log.status("ugv1", {{"i": i, "pad": {PAD!r}}})
        print(i, flush=True)
        i += 1
""")


def _kill_mid_run(path: Path, at_least: int) -> int:
    """Run the writer, SIGKILL it after it logged ``at_least`` statuses; return how many it logged."""
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, text=True)
    printed = -1
    try:
        deadline = time.monotonic() + 30
        while printed < at_least:
            line = proc.stdout.readline()
            assert line, "writer died early"
            printed = int(line)
            assert time.monotonic() < deadline, "writer too slow"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        for line in proc.stdout:  # what it printed before it died
            printed = int(line)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    return printed + 1


def test_recover_keeps_a_prefix_wherever_the_file_is_cut(tmp_path):
    whole = tmp_path / "whole.mcap"
    with RunLog(whole, chunk_size=512, flush_interval_s=60.0) as log:
        for i in range(120):
            log.status("ugv1", {"i": i})
            log.event("tick", i=i)
    data = whole.read_bytes()
    summary = read_summary(whole)
    chunk_ends = sorted(c.chunk_start_offset + c.chunk_length for c in summary.chunk_indexes)
    counts = []
    for cut in range(len(data) // 3, len(data), 41):
        part = tmp_path / "part.mcap"
        part.write_bytes(data[:cut])
        r = recover(part, tmp_path / "fixed.mcap")
        got = [rec.decoded()["i"] for rec in iter_records(tmp_path / "fixed.mcap", ["/fleet/ugv1/status"])]
        assert got == list(range(len(got)))
        assert r.messages == 2 * len(got) or r.messages == 2 * len(got) - 1 or r.messages == 2 * len(got) + 1
        complete_chunks = sum(1 for e in chunk_ends if e <= cut)
        assert r.chunks == complete_chunks  # every chunk that fully made it is kept
        counts.append(r.messages)
    assert counts == sorted(counts) and counts[-1] == 240


def test_recover_of_a_complete_log_changes_nothing(tmp_path):
    whole = tmp_path / "whole.mcap"
    with RunLog(whole) as log:
        for i in range(10):
            log.fix("ugv3", 59.0, 18.0 + i * 1e-5, 0.0, t_ns=1_000 + i)
    r = recover(whole, tmp_path / "again.mcap")
    assert r.complete and r.dropped_bytes == 0 and r.messages == 10
    a = [(x.topic, x.log_time_ns, x.data) for x in iter_records(whole)]
    b = [(x.topic, x.log_time_ns, x.data) for x in iter_records(tmp_path / "again.mcap")]
    assert a == b


IDLE_CHILD = textwrap.dedent(f"""
    import sys, time
    sys.path.insert(0, {str(REPO)!r})
    from mission_io.mcaplog import RunLog
    log = RunLog(sys.argv[1], chunk_size=1 << 20, flush_interval_s=0.1)
    for i in range(5):
        log.event("tick", i=i)
    print("done", flush=True)
    time.sleep(60)
""")


def test_an_idle_log_is_flushed_within_its_interval(tmp_path):
    broken, fixed = tmp_path / "idle.mcap", tmp_path / "fixed.mcap"
    proc = subprocess.Popen([sys.executable, "-c", IDLE_CHILD, str(broken)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "done"
        # wait (on the file, not a clock) until the flusher has written the idle records: far
        # below the chunk size, only the flush interval can have put them there
        probe = tmp_path / "probe.mcap"
        deadline = time.monotonic() + 20
        while True:
            try:
                if len(list(iter_records(recover(broken, probe) and probe))) == 5:
                    break
            except Exception:  # the file is still being written
                pass
            assert time.monotonic() < deadline, "idle records never flushed"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        proc.stdout.close()
    r = recover(broken, fixed)
    assert not r.complete
    assert [x.decoded()["i"] for x in iter_records(fixed)] == [0, 1, 2, 3, 4]


def test_what_is_not_mcap_or_is_the_same_file_is_refused(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(RecoverError, match="not an MCAP file"):
        recover(junk, tmp_path / "out.mcap")
    log = tmp_path / "log.mcap"
    with RunLog(log) as w:
        w.event("x", t_ns=1)
    with pytest.raises(RecoverError, match="must not be the broken file"):
        recover(log, log)
