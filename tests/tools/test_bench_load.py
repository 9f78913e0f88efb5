"""tools/bench_load.py and its load generator (tools.chaos.Hogs): the hogs run and end, the table is printed."""

from __future__ import annotations

import os
import time

from tools import bench_load
from tools.chaos import Hogs


def test_hogs_burn_cpu_while_open_and_are_gone_after():
    with Hogs(1, max_s=30.0) as hogs:
        (pid,) = hogs.pids
        time.sleep(0.5)
        with open(f"/proc/{pid}/stat") as f:
            ticks = sum(int(x) for x in f.read().split(")")[1].split()[11:13])
        assert ticks > 0  # it has used CPU
    assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split(")")[1].split()[0] == "Z"


def test_the_table_has_a_row_per_number_of_hogs(capsys):
    assert bench_load.main(["--seconds", "1", "--replan-seconds", "0.2", "--runs", "1", "--hogs", "0"]) == 0
    out = capsys.readouterr().out
    assert "| 0 |" in out and "mtusp plan --seconds 1 (whole process)" in out and "replan of 0.2 s" in out
