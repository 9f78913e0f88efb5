"""The operator's fleet commands end to end: mock rovers, their bridge processes, real Zenoh over
loopback, the coordinator in this process, the commands sent from another Zenoh session as
`mtusp fleet` sends them. Each command's time to the rover obeying is measured from the command to
the first status (5 Hz) of the rover in the mode it was told (printed with -s)."""

from __future__ import annotations

import threading
import time

import pytest

from fleet import keys
from fleet.events import OperatorCommanded, VehicleLost
from fleet.operator import OperatorAction, OperatorCommand, send_operator_command
from fleet.records import VehicleStatus
from fleet.zconfig import ZenohSettings, open_session
from tests.app.test_fleet_loop import area, fleet_run  # noqa: F401  (the fixture)


class Operator:
    """The test's own Zenoh session: sends fleet commands and watches every rover's status."""

    def __init__(self, run) -> None:
        self.session = open_session(ZenohSettings(connect=run.survey.zenoh.listen))
        self.status: dict[str, list[tuple[int, VehicleStatus]]] = {}
        self.cond = threading.Condition()
        self.sub = self.session.declare_subscriber(keys.ALL_STATUS, self._on)

    def _on(self, sample) -> None:
        st = VehicleStatus.from_json(sample.payload.to_bytes())
        with self.cond:
            self.status.setdefault(st.vehicle, []).append((time.monotonic_ns(), st))
            self.cond.notify_all()

    def send(self, action: str, *vehicles: str):
        t0 = time.monotonic_ns()
        reply = send_operator_command(self.session, OperatorCommand(OperatorAction(action), vehicles), timeout_s=10)
        return t0, reply

    def obeyed_s(self, vehicle: str, t0: int, pred, timeout_s: float = 10.0) -> float:
        """Seconds from ``t0`` to the first status of ``vehicle`` after it satisfying ``pred``."""
        def first():
            return next((t for t, st in self.status.get(vehicle, []) if t >= t0 and pred(st)), None)
        with self.cond:
            assert self.cond.wait_for(lambda: first() is not None, timeout_s), \
                (vehicle, [st.mode for _, st in self.status.get(vehicle, [])[-5:]])
            return (first() - t0) / 1e9

    def latest(self, vehicle: str) -> VehicleStatus:
        with self.cond:
            return self.status[vehicle][-1][1]

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


def _when(run, vehicle, fraction, action):
    return run.when_reached(vehicle, fraction, action, version=1)


def test_pause_all_then_resume_the_run_completes_with_no_stall_and_no_loss(area, tmp_path, capsys):  # noqa: F811
    with fleet_run(area, tmp_path) as run:
        op = Operator(run)
        got: dict = {}

        def act():
            t0, got["pause"] = op.send("pause")
            got["obey"] = {v: op.obeyed_s(v, t0, lambda st: st.mode == "HOLD" and st.held) for v in run.mocks}
            stop_x = {v: op.latest(v).x_m for v in run.mocks}
            time.sleep(2.0)                       # 20 s of the rovers' time: nobody moves, nobody is stalled
            got["moved"] = {v: abs(op.latest(v).x_m - stop_x[v]) for v in run.mocks}
            got["unknown"] = op.send("resume", "ugv9")[1]
            got["some"] = op.send("resume", "ugv2")[1]
            t1, got["resume"] = op.send("resume")
            got["again"] = op.send("resume", "ugv1")[1]
            got["go"] = {v: op.obeyed_s(v, t1, lambda st: st.mode == "AUTO" and not st.held) for v in ("ugv1", "ugv3")}

        _when(run, "ugv1", 0.25, act)
        result = run.survey.run()
        op.close()
    assert result.outcome == "complete", result.message
    assert result.losses == () or list(result.losses) == [], result.losses
    assert got["pause"].ok and got["pause"].message.startswith("paused ugv1, ugv2, ugv3 in "), got["pause"]
    assert max(got["moved"].values()) < 0.05, got["moved"]
    assert not got["unknown"].ok and got["unknown"].message == "unknown vehicle ugv9 (the run has ugv1, ugv2, ugv3)"
    assert got["some"].ok and got["some"].vehicles == ("ugv2",)
    assert got["resume"].ok and got["resume"].vehicles == ("ugv1", "ugv3")
    assert not got["again"].ok and got["again"].message == "ugv1 is not paused"
    assert [e.action for e in run.kinds(OperatorCommanded)] == ["pause", "resume", "resume", "resume", "resume"]
    assert not [e for e in run.events if type(e).__name__ == "VehicleStalled"]
    print(f"\npause: obeyed (status in HOLD) after {sorted(round(s, 3) for s in got['obey'].values())} s, "
          f"reply '{got['pause'].message}'; resume: AUTO after {sorted(round(s, 3) for s in got['go'].values())} s")


def test_home_sends_one_rover_home_the_others_take_its_work_and_a_paused_one_stays_paused(area, tmp_path):  # noqa: F811
    with fleet_run(area, tmp_path) as run:
        op = Operator(run)
        got: dict = {}

        def act():
            got["pause"] = op.send("pause", "ugv1")[1]
            t0, got["home"] = op.send("home", "ugv2")
            got["obey"] = op.obeyed_s("ugv2", t0, lambda st: st.mode == "RTL")
            got["twice"] = op.send("pause", "ugv2")[1]
            # the replan gives ugv1 a new mission, which its bridge starts: it is held again at once
            op.obeyed_s("ugv1", t0, lambda st: st.plan_version == 2 and st.held and st.mode == "HOLD", 20.0)
            x = op.latest("ugv1").x_m, op.latest("ugv1").y_m
            time.sleep(1.0)
            got["drift"] = abs(op.latest("ugv1").x_m - x[0]) + abs(op.latest("ugv1").y_m - x[1])
            got["resume"] = op.send("resume", "ugv1")[1]

        _when(run, "ugv2", 0.3, act)
        result = run.survey.run()
        op.close()
    assert got["home"].ok and got["home"].message.startswith("sent home (RTL) ugv2 in "), got["home"]
    assert not got["twice"].ok and "no longer in the run" in got["twice"].message
    assert got["pause"].ok and got["resume"].ok and got["drift"] < 0.05, got
    assert result.outcome == "complete", result.message
    assert [(l.vehicle, l.cause) for l in result.losses] == [("ugv2", "home")]
    assert result.replans and result.replans[0].survivors == ("ugv1", "ugv3")
    assert [e.cause for e in run.kinds(VehicleLost)] == ["home"]
    assert not [e for e in run.events if type(e).__name__ == "VehicleReadmitted"]
    print(f"\nhome: RTL in the status after {got['obey']:.3f} s")


def test_abort_ends_the_run_aborted_and_the_bridges_leave_the_rovers_holding(area, tmp_path):  # noqa: F811
    with fleet_run(area, tmp_path) as run:
        op = Operator(run)
        got: dict = {}

        def act():
            t0, got["abort"] = op.send("abort")
            got["obey"] = {v: op.obeyed_s(v, t0, lambda st: st.mode == "HOLD") for v in run.mocks}

        _when(run, "ugv1", 0.25, act)
        t_run = time.monotonic()
        result = run.survey.run()
        ended_s = time.monotonic() - t_run
        time.sleep(1.0)
        modes = {v: op.latest(v).mode for v in run.mocks}
        late = op.send("pause")[1]
        op.close()
    assert got["abort"].ok and got["abort"].message.startswith("aborted the run; held ugv1, ugv2, ugv3 in ")
    assert result.outcome == "aborted" and "aborted by the operator" in result.message
    assert set(modes.values()) == {"HOLD"}, modes
    assert not late.ok and late.message == "no run: the run has ended (aborted)"
    print(f"\nabort: HOLD after {sorted(round(s, 3) for s in got['obey'].values())} s; run ended {ended_s:.1f} s in")


@pytest.mark.parametrize("action", ["pause", "abort"])
def test_no_run_is_one_clear_line(action):
    from fleet.zconfig import loopback_endpoint

    session = open_session(ZenohSettings(listen=(loopback_endpoint(),)))
    try:
        reply = send_operator_command(session, OperatorCommand(OperatorAction(action)), timeout_s=0.5)
    finally:
        session.close()
    assert not reply.ok and reply.message == "no run: no coordinator answered on mtusp/fleet/command within 0.5 s"


def test_close_an_area_replans_around_it_for_everyone_and_opening_it_replans_again(area, tmp_path):  # noqa: F811
    from fleet.events import AssignmentHeld, PlanMade

    box = ((16.0, 16.0), (32.0, 16.0), (32.0, 32.0), (16.0, 32.0))       # the map's north-east quarter
    with fleet_run(area, tmp_path) as run:
        op = Operator(run)
        got: dict = {}
        held = threading.Condition()
        run.hooks.append(lambda ev: (held.acquire(), held.notify_all(), held.release())
                         if isinstance(ev, AssignmentHeld) else None)

        def areas_plans():
            return [e for e in run.kinds(PlanMade) if e.reason == "areas"]

        def act():
            t0 = time.monotonic()
            got["close"] = send_operator_command(op.session, OperatorCommand(OperatorAction.CLOSE,
                                                                             polygon_m=box), timeout_s=10)
            with held:
                held.wait_for(lambda: areas_plans() and run.kinds(AssignmentHeld, version=areas_plans()[0].version),
                              20.0)
            got["closed_s"] = time.monotonic() - t0
            got["plan"] = run.survey.coordinator.plans[-1].plan
            got["coverage_closed"] = run.survey.coordinator.tracker.target.sum()
            got["bad"] = send_operator_command(op.session, OperatorCommand(OperatorAction.OPEN, area_id="area7"))
            time.sleep(1.0)
            got["open"] = send_operator_command(op.session, OperatorCommand(OperatorAction.OPEN, area_id="area1"))

        _when(run, "ugv1", 0.25, act)
        result = run.survey.run()
        op.close()
        plans = [(e.version, e.reason) for e in run.kinds(PlanMade)]
    assert got["close"].ok and got["close"].message == "closed area1: the unseen work is replanned for every rover"
    assert not got["bad"].ok and got["bad"].message == "no closed area 'area7' (closed: area1)"
    assert got["open"].ok and got["open"].message.startswith("opened area1")
    assert [r for _, r in plans].count("areas") == 2, plans
    inside = [p for v in got["plan"].vehicles for p in v.waypoints[1:] if 16.0 < p[0] < 32.0 and 16.0 < p[1] < 32.0]
    assert inside == [], inside                                  # the plan made while closed keeps out of it
    assert got["coverage_closed"] < run.survey.coordinator.closures.first_target.sum()
    assert result.outcome == "complete" and result.coverage == 1.0, result.message   # reopened: all of it seen
    print(f"\nclose: new plan held by the rovers {got['closed_s']:.2f} s after the command")
