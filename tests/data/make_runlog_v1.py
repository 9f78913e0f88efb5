"""Writes runlog-v1.mcap: a small run log in the format of December 2026 (kept as a fixture).

Run once, with the code of that date, from the repository root:
``python tests/data/make_runlog_v1.py``. The file is committed; tests read it to check
that a log written before a change still reads, replays and re-plans (the wire format holds).
"""

from __future__ import annotations

import pathlib

import mtusp
from fleet.events import ParamsChanged
from fleet.recorder import RunRecorder
from fleet.replan import PlanRequest, make_plan
from mission_io.geodesy import GeoFrame
from mission_io.mcaplog import RunLog

OUT = pathlib.Path(__file__).with_name("runlog-v1.mcap")
T0 = 1_790_000_000_000_000_000
MS = 1_000_000


def main() -> None:
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    frame = GeoFrame(59.0, 18.0, 10.0)
    req = PlanRequest(vehicle_ids=("ugv1", "ugv2"), starts_m=((0.5, 0.5), (31.5, 31.5)), sensor_range_m=8.0,
                      alpha=1.0, time_limit_s=30.0, seed=7, iterations=40)
    out = make_plan(area, req)
    with RunLog(OUT, metadata={"map": area.name}, compression="zstd") as log:
        rec = RunRecorder(log, area, frame)
        rec.plan(version=1, reason="initial", plan_json=out.plan.to_json(), outcome=out)
        rec.event(ParamsChanged(vehicle="ugv1", changes=(("WP_SPEED", 2.0, 1.5),)))
        for k in range(5):
            for i, v in enumerate(req.vehicle_ids):
                t = T0 + (k + 1) * 100 * MS
                log.status(v, {"vehicle": v, "time_ns": t, "x_m": float(k), "y_m": float(i), "mode": "AUTO"}, t_ns=t)
                log.fix(v, 59.0 + 1e-6 * k, 18.0 + 1e-6 * i, 0.0, t_ns=t)
                log.mavlink(v, "rx", bytes([0xFD, 0, 0, 0, k, 1, 1, 0, 0, 0, 0xAA, 0xBB]), t_ns=t)
        log.event("dropout", t_ns=T0 + 650 * MS, vehicle="ugv2")


if __name__ == "__main__":
    main()
