"""Benchmark: the CPU the live layers add to the run recorder (issue 24 item 3).

Protocol: ``RunRecorder.status`` on a real MCAP log for 2000 statuses of 10 rovers on a 256 x 256
map, timed with ``time.process_time``, five rounds alternating a recorder whose layers go nowhere
(the layer messages are still built: the baseline is the log's own statuses and fixes) and one
whose layers go into the log (``/scene/rovers``, ``/fleet/<v>/pose``, ``/tf``); the median of each
and their ratio, and what that adds at 10 rovers x 5 Hz. Then the ``/seen`` grid of that map, sent
20 times (it goes out at most once a second): median CPU per send.

    PYTHONPATH=. python tools/bench_layers.py
"""

from __future__ import annotations

import pathlib
import statistics
import tempfile
import time

import numpy as np

import mtusp
from fleet.recorder import RunRecorder
from fleet.records import VehicleStatus
from fleet.seen import SeenTracker
from mission_io.mcaplog import RunLog

N = 2000


def per_status_us(area, path: pathlib.Path, layers_on: bool) -> float:
    with RunLog(path) as log:
        rec = RunRecorder(log, area)
        if not layers_on:
            rec.layers.sinks.clear()
        sts = [VehicleStatus(f"ugv{i % 10}", 1, i, latitude_deg=47.0, longitude_deg=8.0, x_m=10.0 + i * 0.01,
                             y_m=20.0, heading_deg=30.0, mode="AUTO", battery_remaining_pct=80.0) for i in range(N)]
        t = time.process_time()
        for st in sts:
            rec.status(st)
        return (time.process_time() - t) / N * 1e6


def main() -> None:
    area = mtusp.Area(np.ones((256, 256), dtype=bool), 1.0)
    d = pathlib.Path(tempfile.mkdtemp())
    on, off = [], []
    for k in range(5):
        off.append(per_status_us(area, d / f"off{k}.mcap", False))
        on.append(per_status_us(area, d / f"on{k}.mcap", True))
    m_on, m_off = statistics.median(on), statistics.median(off)
    print(f"status record: log alone median {m_off:.1f} us, with the layers {m_on:.1f} us (ratio {m_on / m_off:.2f}); "
          f"10 rovers at 5 Hz: +{(m_on - m_off) * 50 / 1e4:.2f} % of one core")
    tracker = SeenTracker(area, 8.0, area.free)
    tracker.seen[:100] = True
    with RunLog(d / "seen.mcap") as log:
        rec = RunRecorder(log, area)
        ts = []
        for k in range(20):
            t = time.process_time()
            rec.seen(tracker, force=True)
            ts.append((time.process_time() - t) * 1e3)
            tracker.seen[100 + k] = True
    print(f"/seen grid of 256 x 256 cells: median {statistics.median(ts):.2f} ms CPU per send (at most 1 Hz)")


if __name__ == "__main__":
    main()
