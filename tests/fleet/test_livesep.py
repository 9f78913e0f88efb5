"""fleet.livesep: the keeper holds the lower-ranked of two rovers about to meet at a crossing, lets it go when the
way is clear, and holds a rover before its start when its route runs into another at once.
(The runs with mock rovers are tests/app/test_livesep.py.)"""

from __future__ import annotations

import time
from dataclasses import replace

from fleet.commands import CommandReply, HoldAction
from fleet.events import VehicleHeld, VehicleReleased
from fleet.livesep import SeparationKeeper, Snapshot
from fleet.records import Assignment, VehicleStatus
from fleet.separation import SeparationConfig
from fleet.variants import PlanReason

EAST = ((0.0, 0.0), (10.0, 0.0))
NORTH = ((3.0, -3.0), (3.0, 10.0))    # crosses EAST at (3, 0), both there in 3 s


class Keeper:
    """A keeper whose bridge commands and events are recorded (every command succeeds)."""

    def __init__(self):
        self.sent, self.events = [], []
        self.keeper = SeparationKeeper(SeparationConfig(), robot_radius_m=0.3, speed_m_s=1.0, time_scale=1.0,
                                       send=self._send, emit=self.events.append, reroute=lambda *a: None,
                                       replan=lambda reason: None)

    def _send(self, vehicle, action, why):
        self.sent.append((vehicle, action))
        return CommandReply(vehicle=vehicle, ok=True, method="mode")


def _snap(v, route, xy, speed=1.0, finished=False, held=False):
    st = VehicleStatus(vehicle=v, sysid=1, time_ns=time.time_ns(), x_m=xy[0], y_m=xy[1], ground_speed_m_s=speed,
                       plan_version=1, waypoint_reached=0, mission_finished=finished, heartbeat_fresh=True, held=held)
    return Snapshot(v, st, Assignment.of_route(v, 1, route))


def test_two_rovers_about_to_meet_one_is_held_then_released_when_the_other_has_finished():
    k = Keeper()
    k.keeper.plan_adopted({"ugv1": EAST, "ugv2": NORTH}, PlanReason.INITIAL)
    k.keeper.check(time.monotonic_ns(), [_snap("ugv1", EAST, EAST[0]), _snap("ugv2", NORTH, NORTH[0])])
    assert len(k.sent) == 1 and k.sent[0][1] == HoldAction.HOLD
    held = k.sent[0][0]
    other = "ugv2" if held == "ugv1" else "ugv1"
    assert k.keeper.is_held(held) and not k.keeper.is_held(other)
    (ev,) = [e for e in k.events if isinstance(e, VehicleHeld)]
    assert ev.vehicle == held and ev.blocker == other and ev.ok and ev.gap_m < 0.3
    # the other drove away and finished its mission far off: the way is clear
    routes = {"ugv1": EAST, "ugv2": NORTH}
    far = _snap(other, routes[other], routes[other][1], speed=0.0, finished=True)
    mine = _snap(held, routes[held], routes[held][0], speed=0.0, held=True)   # its bridge says held
    k.keeper.check(time.monotonic_ns(), [mine, far])
    assert k.sent[-1] == (held, HoldAction.RESUME) and not k.keeper.is_held(held)
    assert [e.vehicle for e in k.events if isinstance(e, VehicleReleased)] == [held]
    assert k.keeper.summary().holds == 1


def test_a_rover_whose_new_route_runs_into_another_at_once_starts_held():
    k = Keeper()
    a = Assignment.of_route("ugv1", 1, ((0.0, 0.0), (10.0, 0.0)))
    held = k.keeper.start_held([a], {"ugv1": (0.0, 0.0), "ugv2": (1.5, 0.0)}, time.monotonic_ns())
    assert held == {"ugv1"} and k.keeper.is_held("ugv1") and k.sent == []   # its bridge uploads without a start
    (ev,) = k.events
    assert isinstance(ev, VehicleHeld) and ev.blocker == "ugv2" and ev.method == "not_started"
    clear = k.keeper.start_held([a], {"ugv1": (0.0, 0.0), "ugv2": (1.5, 8.0)}, time.monotonic_ns())
    assert clear == set()


def test_the_summary_does_not_wait_for_a_hold_command_in_flight():
    """A check sends its holds after releasing the keeper's lock: while a bridge has not answered one
    (up to a command timeout), ``summary()`` (and so the coordinator's loop) returns at once."""
    import threading

    in_flight, answer, summarised = threading.Event(), threading.Event(), threading.Event()

    def send(vehicle, action, why):
        in_flight.set()
        assert answer.wait(30), "the test never answered the hold"
        return CommandReply(vehicle=vehicle, ok=True, method="mode")

    keeper = SeparationKeeper(SeparationConfig(), robot_radius_m=0.3, speed_m_s=1.0, time_scale=1.0, send=send,
                              emit=lambda e: None, reroute=lambda *a: None, replan=lambda reason: None)
    keeper.plan_adopted({"ugv1": EAST, "ugv2": NORTH}, PlanReason.INITIAL)
    check = threading.Thread(target=keeper.check, args=(time.monotonic_ns(), [_snap("ugv1", EAST, EAST[0]),
                                                                              _snap("ugv2", NORTH, NORTH[0])]))
    check.start()
    try:
        assert in_flight.wait(10), "no hold was sent"
        threading.Thread(target=lambda: (keeper.summary(), summarised.set()), daemon=True).start()
        assert summarised.wait(10), "summary() waited for the hold command in flight"
        assert keeper.summary().holds == 0          # the hold not answered yet: not counted
    finally:
        answer.set()
        check.join(30)
    assert keeper.summary().holds == 1 and len([v for v in ("ugv1", "ugv2") if keeper.is_held(v)]) == 1


def test_a_hold_its_bridge_never_took_is_dropped_and_the_rover_decided_as_driving():
    """Held before its start, but its bridge's status on that mission, sent after, says not held (the
    rover drives): the keeper stops counting it held (a rover it believed standing would be let drive
    into it)."""
    k = Keeper()
    a = Assignment.of_route("ugv1", 1, EAST)
    assert k.keeper.start_held([a], {"ugv1": EAST[0], "ugv2": (1.5, 0.0)}, time.monotonic_ns()) == {"ugv1"}
    older = _snap("ugv1", EAST, EAST[0], speed=0.0)
    older = Snapshot("ugv1", replace(older.status, plan_version=0), a)   # still its old mission: no news yet
    k.keeper.check(time.monotonic_ns(), [older, _snap("ugv2", ((1.5, 0.0), (1.5, 9.0)), (1.5, 0.0), speed=0.0)])
    assert k.keeper.is_held("ugv1")
    k.keeper.check(time.monotonic_ns(), [_snap("ugv1", EAST, (0.5, 0.0)), _snap("ugv2", ((1.5, 0.0), (1.5, 9.0)),
                                                                             (1.5, 0.0), speed=0.0)])
    released = [e for e in k.events if isinstance(e, VehicleReleased)]
    assert [(e.vehicle, e.detail) for e in released] == [("ugv1", "its bridge does not hold it")]


def test_a_wait_cycle_no_rover_can_back_out_of_is_broken_by_a_replan():
    """Head-on, parked 1 m apart and never driven (no track to back along): no back-off gets either out
    of the other's way, so the keeper asks for a replan (it used to send the lower-ranked one a back-off
    that kept it where it stood, at its back-off point, for ever)."""
    replans, reroutes = [], []
    k = Keeper()
    k.keeper = SeparationKeeper(SeparationConfig(deadlock_after_s=0.5), robot_radius_m=0.3, speed_m_s=1.0,
                                time_scale=1.0, send=k._send, emit=k.events.append,
                                reroute=lambda *a: reroutes.append(a), replan=replans.append)
    east, west = ((0.0, 0.0), (10.0, 0.0)), ((1.0, 0.0), (-10.0, 0.0))
    k.keeper.plan_adopted({"ugv1": east, "ugv2": west}, PlanReason.INITIAL)
    t0 = time.monotonic_ns()
    for dt_s in (0.0, 0.2, 1.0):
        k.keeper.check(t0 + int(dt_s * 1e9), [_snap("ugv1", east, east[0], speed=0.0, held=dt_s > 0),
                                              _snap("ugv2", west, west[0], speed=0.0, held=dt_s > 0)])
    assert k.keeper.is_held("ugv1") and k.keeper.is_held("ugv2")
    assert replans == ["deadlock"] and reroutes == []
    (broken,) = [e for e in k.events if type(e).__name__ == "DeadlockBroken"]
    assert broken.action == "replan" and set(broken.vehicles) == {"ugv1", "ugv2"}


def test_a_rover_skipped_on_is_predicted_towards_the_waypoint_it_was_skipped_to():
    """A stalled rover's recovery makes a later waypoint current: the keeper predicts it driving there
    (north, across ugv2's way), not to the waypoint after the last it reached (east, away from ugv2)."""
    k = Keeper()
    route = ((0.0, 0.0), (-10.0, 0.0), (0.0, 10.0))      # reached waypoint 0; skipped to waypoint 2
    k.keeper.plan_adopted({"ugv1": route}, PlanReason.INITIAL)
    still = _snap("ugv2", ((0.0, 3.0), (0.0, 3.0)), (0.0, 3.0), speed=0.0, finished=True)
    k.keeper.check(time.monotonic_ns(), [_snap("ugv1", route, route[0]), still])
    assert k.sent == []
    k.keeper.skipped("ugv1", 1, 2)
    k.keeper.check(time.monotonic_ns(), [_snap("ugv1", route, route[0]), still])
    assert k.sent == [("ugv1", HoldAction.HOLD)]
