"""fleet.livestate: the live state fed from records as they come on Zenoh, and from a real run of
mock rovers through the reader ``mtusp status`` uses (fleet.viewfeed)."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

import mtusp
from fleet.events import Finished, VehicleHeld, VehicleLost, VehicleReleased, VehicleStalled
from fleet.livestate import UNSEEN, LiveState, RoverState
from fleet.records import VehicleStatus
from tests.app.test_fleet_loop import area, fleet_run  # noqa: F401  (the fixture)


def _plan(routes: dict, version: int = 1, sensor_range: float = 3.0) -> bytes:
    vehicles = [{"id": v, "waypoints": w} for v, w in routes.items()]
    return json.dumps({"version": version, "reason": "initial",
                       "plan": {"vehicles": vehicles, "sensor_range": sensor_range, "alpha": 1.0,
                                "vehicle": {"robot_radius_m": 0.3}}}).encode()


def _status(v: str, x: float, y: float, reached: int = -1, **kw) -> bytes:
    return VehicleStatus(vehicle=v, sysid=1, time_ns=1, x_m=x, y_m=y, heading_deg=90.0, mode="AUTO", armed=True,
                         battery_remaining_pct=80.0, waypoint_reached=reached, plan_version=1, **kw).to_json()


@pytest.fixture()
def open_area():
    return mtusp.Area(np.ones((20, 30), dtype=bool), 1.0)


def test_seen_cells_belong_to_the_first_rover_and_deltas_add_up_to_the_snapshot(open_area):
    live = LiveState(open_area)
    got = []
    live.subscribe(got.append)
    live.on_plan(_plan({"a": [[2.5, 2.5], [5.5, 2.5], [8.5, 2.5]], "b": [[25.5, 15.5], [20.5, 15.5]]}))
    live.on_status(_status("a", 2.5, 2.5))
    live.on_status(_status("b", 25.5, 15.5))
    first = live.tick()
    live.on_status(_status("a", 5.5, 2.5, reached=1))
    second = live.tick()
    assert live.tick() is None                      # nothing new: no delta
    snap = live.snapshot()
    assert got == [first, second] and snap.seq == second.seq == first.seq + 1
    assert snap.vehicles == ("a", "b")
    rebuilt = np.full(open_area.shape, UNSEEN)
    for d in got:
        rebuilt.flat[d.seen_cells[:, 0]] = d.seen_cells[:, 1]
    assert (rebuilt == snap.seen_by).all()
    assert snap.seen_by[17, 2] == 0 and snap.seen_by[4, 25] == 1 and snap.seen_by[10, 15] == UNSEEN
    assert len(second.seen_cells) and set(second.seen_cells[:, 1]) == {0}  # a's new cells only
    a = {r.vehicle: r for r in snap.rovers}["a"]
    assert a.track == ((2.5, 2.5), (5.5, 2.5)) and a.route == ((8.5, 2.5),)
    assert a.progress == pytest.approx(2 / 3) and a.state is RoverState.DRIVING and a.radius_m == 0.3
    assert [r.vehicle for r in second.rovers] == ["a"] and second.tracks_added == (("a", 1, ((5.5, 2.5),)),)
    assert first.plan_changed and dict(first.routes)["b"] == ((25.5, 15.5), (20.5, 15.5))
    assert not second.plan_changed and second.routes == ()


def test_events_set_the_states_and_the_log(open_area):
    live = LiveState(open_area, describe=lambda ev: None if ev.kind == "release" else f"line {ev.kind}")
    live.on_plan(_plan({"a": [[2.5, 2.5], [8.5, 2.5]], "b": [[9.5, 9.5]], "c": [[4.5, 9.5]]}))
    for v in "abc":
        live.on_status(_status(v, 2.5, 2.5))
    live.on_event(VehicleHeld(vehicle="a", blocker="b").to_json())
    live.on_event(VehicleStalled(vehicle="b", reason="no_progress", detail="stuck", version=1, waypoint=0).to_json())
    live.on_event(VehicleLost(vehicle="c", cause="liveliness", detail="token gone").to_json())
    states = {r.vehicle: (r.state, r.detail) for r in live.snapshot().rovers}
    assert states == {"a": (RoverState.HELD, "b"), "b": (RoverState.STALLED, "stuck"),
                      "c": (RoverState.LOST, "liveliness: token gone")}
    live.on_event(VehicleReleased(vehicle="a", held_s=1.0).to_json())
    live.on_event(Finished(outcome="complete", coverage=0.98, unseen_cells=3, unreachable_cells=0).to_json())
    live.on_event(b"not json")
    snap = live.snapshot()
    assert {r.vehicle: r.state for r in snap.rovers}["a"] is RoverState.DRIVING
    assert [ln.text for ln in snap.log] == ["line hold", "line stalled", "line lost", "line finished"]
    assert snap.outcome == "complete" and snap.coverage == pytest.approx(0.98)


def test_a_real_run_seen_through_the_status_reader(area, tmp_path):  # noqa: F811
    from fleet.viewfeed import subscribe
    from fleet.zconfig import ZenohSettings, open_session

    with fleet_run(area, tmp_path, count=2) as run:
        live = LiveState(area)
        session = open_session(ZenohSettings(connect=run.survey.zenoh.listen))
        done = threading.Event()
        live.subscribe(lambda d: d.outcome and done.set())
        subs = subscribe(session, live)
        ticking = threading.Event()

        def ticker():
            while not ticking.wait(0.2):
                live.tick()
        t = threading.Thread(target=ticker, daemon=True)
        t.start()
        result = run.survey.run()
        assert done.wait(10.0), "no finished delta after the run"
        ticking.set()
        t.join()
        snap = live.snapshot()
        for s in subs:
            s.undeclare()
        session.close()
    assert result.outcome == "complete", result.message
    assert set(snap.vehicles) == {"ugv1", "ugv2"} and snap.outcome == "complete"
    assert snap.plan_version == result.plans[-1].version
    owners = set(np.unique(snap.seen_by)) - {UNSEEN}
    assert owners == {0, 1}, owners
    target = area.free.sum()
    assert (snap.seen_by != UNSEEN).sum() >= 0.9 * target
    for r in snap.rovers:
        # the run ends when all is seen: a rover may be short of its last waypoint then
        assert len(r.track) > 5 and len(r.route) <= 2 and r.state in (RoverState.DONE, RoverState.DRIVING), r
        assert r.progress > 0.8 and r.mode and r.battery_pct is not None and r.yaw_deg is not None, r
    assert any(ln.kind == "plan" for ln in snap.log) and snap.log[-1].kind == "finished"
