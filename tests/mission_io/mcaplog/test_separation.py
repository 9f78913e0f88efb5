"""`measure_separation` on hand-made logs with known tracks (distances checkable by hand)."""

from __future__ import annotations

import pymap3d
import pytest

from mission_io.mcaplog import LogReadError, RunLog, measure_separation

T0 = 1_700_000_000_000_000_000
S = 1_000_000_000
ORIGIN = (47.3977, 8.5456)


def _fix(log: RunLog, v: str, t_s: float, east_m: float, north_m: float) -> None:
    lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, ORIGIN[0], ORIGIN[1], 0.0)
    log.fix(v, float(lat), float(lon), 0.0, t_ns=T0 + int(round(t_s * S)))


def _write(path, tracks: dict, plan: dict | None = None, rate_hz: float = 5.0, until_s: float = 10.0) -> None:
    """``tracks``: vehicle -> function t_s -> (east, north), or None once the rover is gone."""
    with RunLog(path) as log:
        if plan is not None:
            log.plan(plan, 1, "initial", t_ns=T0)
        for k in range(int(until_s * rate_hz) + 1):
            t = k / rate_hz
            for v, where in tracks.items():
                p = where(t)
                if p is not None:
                    _fix(log, v, t, *p)


CROSSING = {
    "ugv1": lambda t: (t, 0.0),                  # east along y = 0, 1 m/s
    "ugv2": lambda t: (10.0 - t, 1.0),           # west along y = 1: 1.0 m from ugv1 at t = 5
    "ugv3": lambda t: (5.0, -0.8),               # parked 0.8 m south of ugv1's line
}


def test_crossing_pairs_measured_with_the_default_radius_and_separation(tmp_path):
    path = tmp_path / "run.mcap"
    _write(path, CROSSING)
    r = measure_separation(path)
    assert (r.robot_radius_m, r.robot_radius_source, r.separation_m, r.separation_source) == (0.3, "default", 0.3,
                                                                                               "default")
    assert r.vehicles == ("ugv1", "ugv2", "ugv3") and r.span_s == pytest.approx(10.0)
    assert r.max_step_m == pytest.approx(0.2, abs=1e-3)          # 1 m/s, fixes at 5 Hz
    pairs = {(p.a, p.b): p for p in r.pairs}
    p12 = pairs["ugv1", "ugv2"]
    assert p12.least_distance_m == pytest.approx(1.0, abs=1e-3) and p12.least_at_s == pytest.approx(5.0)
    assert p12.least_gap_m == pytest.approx(0.4, abs=1e-3) and p12.below_s == 0 and p12.episodes == 0
    p13 = pairs["ugv1", "ugv3"]
    # gap < 0.3 while |x - 5| < sqrt(0.9^2 - 0.8^2) = 0.412 m: t = 4.6 .. 5.4 on the 10 Hz grid
    assert p13.least_distance_m == pytest.approx(0.8, abs=1e-3) and p13.least_gap_m == pytest.approx(0.2, abs=1e-3)
    assert p13.below_s == pytest.approx(0.9) and p13.episodes == 1
    assert not r.kept and (r.least.a, r.least.b) == ("ugv1", "ugv3")


def test_the_plan_gives_separation_and_radius(tmp_path):
    path = tmp_path / "run.mcap"
    plan = {"vehicles": [{"id": "ugv1", "waypoints": [[0, 0], [10, 0]]}, {"id": "ugv2", "waypoints": [[10, 1], [0, 1]]}],
            "sensor_range": 5.0, "alpha": 1.0, "separation_m": 0.45, "vehicle": {"robot_radius_m": 0.25}}
    _write(path, {v: CROSSING[v] for v in ("ugv1", "ugv2")}, plan)
    r = measure_separation(path)
    assert (r.robot_radius_m, r.robot_radius_source, r.separation_m, r.separation_source) == (0.25, "plan", 0.45, "plan")
    assert r.least.least_gap_m == pytest.approx(0.5, abs=1e-3) and r.kept
    given = measure_separation(path, robot_radius_m=0.3, separation_m=0.45)
    assert given.robot_radius_source == "given" and given.least.least_gap_m == pytest.approx(0.4, abs=1e-3)
    assert not given.kept and given.least.episodes == 1


def test_a_rover_gone_quiet_stays_where_it_was_last_heard(tmp_path):
    path = tmp_path / "run.mcap"
    tracks = {"ugv2": CROSSING["ugv2"], "ugv4": lambda t: (5.0, 1.5) if t <= 2.0 else None}   # killed at 2 s
    _write(path, tracks)
    p = measure_separation(path).pairs[0]
    assert p.least_distance_m == pytest.approx(0.5, abs=1e-3) and p.least_at_s == pytest.approx(5.0)
    assert p.least_gap_m == pytest.approx(-0.1, abs=1e-3)       # ugv2 drove into the dead rover




def test_one_rover_is_nothing_to_compare_and_a_missing_log_is_an_error(tmp_path):
    path = tmp_path / "run.mcap"
    _write(path, {"ugv1": CROSSING["ugv1"]})
    report = measure_separation(path)
    assert report.least is None and report.kept and report.pairs == ()
    with pytest.raises(LogReadError):
        measure_separation(tmp_path / "missing.mcap")
