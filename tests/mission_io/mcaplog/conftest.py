"""The mcaplog tests' small hand-checkable log (also used by tests/app/test_log.py)."""

from __future__ import annotations

import pytest

from mission_io.mcaplog import RunLog

T0 = 1_700_000_000_000_000_000
S = 1_000_000_000


@pytest.fixture
def small_log(tmp_path):
    """Two rovers, 3 statuses each over 2 s, one dropout, two plans."""
    path = tmp_path / "small.mcap"
    plan = {"vehicles": [{"id": "ugv1", "waypoints": [[0, 0], [12.25, 0]], "surveillance": [1]},
                         {"id": "ugv2", "waypoints": [[0, 1], [7.75, 1]], "surveillance": [1]}],
            "sensor_range": 2.0, "alpha": 1.0, "objective": {"makespan": 12.25, "total": 20.0}}
    with RunLog(path) as log:
        log.plan(plan, 0, "initial", t_ns=T0)
        for k in range(3):
            for v in ("ugv1", "ugv2"):
                log.status(v, {"vehicle": v, "x_m": float(k), "battery": {"pct": 90 - k}, "mode": "AUTO"},
                           t_ns=T0 + k * S)
        log.fix("ugv1", 59.5, 18.25, 3.0, t_ns=T0 + S)
        log.event("dropout", t_ns=T0 + 2 * S, vehicle="ugv2")
        plan2 = {**plan, "vehicles": plan["vehicles"][:1], "objective": {"makespan": 12.25, "total": 12.25}}
        log.plan(plan2, 1, "replan after ugv2 lost", t_ns=T0 + 2 * S)
    return path
