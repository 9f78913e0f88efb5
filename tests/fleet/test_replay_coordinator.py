"""A recorded dropout replayed into the real coordinator gives the same decision and the same plans.

Run A: the coordinator (fleet.coordinator, its own Zenoh session and RunLog) surveys against
a recorded fleet of three standing rovers whose ugv2 bridge dies at 2 s (the replay holds
their liveliness tokens and answers their mission assignments). Run B: a fresh coordinator
against a replay of run A's own MCAP log. B must lose the same rover for the same cause and
make the same plans (vehicles, waypoints, objective) as A, read back from the two logs.
The rovers stand still so that the plans' inputs do not depend on when, to the millisecond,
the loss is noticed; each plan's search is bounded by its iterations (with the seed), never by a
deadline, so a loaded machine makes the same plans.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from fleet.coordinator import Coordinator, CoordinatorConfig
from fleet.events import Replanned
from fleet.records import VehicleStatus
from fleet.replay import replay
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mission_io.mcaplog import RunLog, iter_records
from mtusp.area import Area

IDS = ("ugv1", "ugv2", "ugv3")
STARTS = {"ugv1": (0.5, 0.5), "ugv2": (2.5, 0.5), "ugv3": (4.5, 0.5)}
T0 = 1_700_000_000_000_000_000
MS = 1_000_000


def _area() -> Area:
    free = np.ones((8, 20), dtype=bool)
    free[3:6, 9] = False  # a short wall
    return Area(free, resolution=1.0, name="corridor")


def _recorded_fleet(path) -> None:
    """10 Hz statuses for 8 s; ugv2's bridge dies after 2 s."""
    with RunLog(path) as log:
        for k in range(80):
            t = T0 + k * 100 * MS
            for i, v in enumerate(IDS):
                if v == "ugv2" and k > 20:
                    continue
                x, y = STARTS[v]
                st = VehicleStatus(vehicle=v, sysid=i + 1, time_ns=t, x_m=x, y_m=y, mode="AUTO", armed=True,
                                   last_heartbeat_ns=t, heartbeat_fresh=True)
                log.status(v, st.to_dict(), t_ns=t + i)


def _run_coordinator(fleet_log, out_log, linger_s: float = 0.0) -> list:
    """One coordinator run against a replay of ``fleet_log``; stops ``linger_s`` after the first replan."""
    endpoint = loopback_endpoint()
    events = []
    replanned = threading.Event()

    def on_event(ev):
        events.append(ev)
        if isinstance(ev, Replanned):
            replanned.set()

    # the plans are bounded by search iterations, not by a deadline: they must not depend on the load
    config = CoordinatorConfig(sensor_range_m=5.0, plan_seconds=30.0, replan_seconds=30.0, plan_iterations=150, seed=3,
                               status_timeout_s=1.5, assign_timeout_s=5.0, startup_timeout_s=10.0,
                               run_timeout_s=30.0)
    runlog = RunLog(out_log)
    coordinator = Coordinator(_area(), IDS, config, ZenohSettings(listen=(endpoint,)), runlog=runlog,
                              on_event=on_event)
    outcome: dict = {}
    stop_replay = threading.Event()
    session = None
    try:
        coordinator.open()
        thread = threading.Thread(target=lambda: outcome.setdefault("result", coordinator.run()), daemon=True)
        session = open_session(ZenohSettings(connect=(endpoint,)))
        deadline = time.monotonic() + 10
        while not list(session.info.peers_zid()):
            assert time.monotonic() < deadline, "replay session did not connect"
            time.sleep(0.02)
        time.sleep(0.3)
        thread.start()
        player = threading.Thread(target=lambda: replay(fleet_log, session, speed=1.0, topics=["/fleet/*/status"],
                                                        stop=stop_replay, liveliness=True, answer_missions=True),
                                  daemon=True)
        player.start()
        assert replanned.wait(20), f"no replan; events: {[e.kind for e in events]}"
        time.sleep(linger_s)
        coordinator.stop()
        thread.join(timeout=10)
        assert not thread.is_alive()
        stop_replay.set()
        player.join(timeout=10)
    finally:
        stop_replay.set()
        coordinator.stop()
        coordinator.close()
        if session is not None:
            session.close()
        runlog.close()
    assert outcome["result"].outcome == "stopped", [e.to_dict() for e in events]
    return events


def _plans(path) -> list:
    return [(p["version"], p["reason"], p["plan"]["vehicles"], p["plan"]["objective"])
            for p in (r.decoded() for r in iter_records(path, ["/plan"]))]


def _losses(path) -> list:
    return [(e["vehicle"], e["cause"]) for e in (r.decoded() for r in iter_records(path, ["/events"]))
            if e["kind"] == "lost"]


def test_replaying_a_recorded_dropout_into_the_coordinator_reproduces_its_plans(tmp_path):
    fleet_log, run_a, run_b = tmp_path / "fleet.mcap", tmp_path / "a.mcap", tmp_path / "b.mcap"
    _recorded_fleet(fleet_log)
    _run_coordinator(fleet_log, run_a, linger_s=2.0)  # its log goes on well past the replan
    plans_a, losses_a = _plans(run_a), _losses(run_a)
    assert losses_a == [("ugv2", "liveliness")]
    assert [(v, r) for v, r, _, _ in plans_a] == [(1, "initial"), (2, "dropout")]
    assert [veh["id"] for veh in plans_a[1][2]] == ["ugv1", "ugv3"]
    for veh in plans_a[1][2]:  # the replan starts where the survivors stand
        assert veh["waypoints"][0] == pytest.approx(list(STARTS[veh["id"]]))

    _run_coordinator(run_a, run_b)  # run A's own log, replayed
    assert _losses(run_b) == losses_a
    assert _plans(run_b) == plans_a
