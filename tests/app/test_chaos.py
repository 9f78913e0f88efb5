"""The chaos suite (issue 26): a fleet whose every process is a Zenoh client of one router
(as across machines), with the router stopped for 1, 3 and 10 s at each phase of a run, a
bridge restarted, loss and latency on the rovers' MAVLink links, a CPU hog beside the
coordinator; each alone and a few two at once.

Three mock rovers (MAVLink over UDP, loopback), one bridge process each, the coordinator in
this process, an MCAP log and a summary. Every case must end ``complete`` at 100 %, with no
rover lost but the one a case takes away itself (and that one re-admitted when it returns),
its log readable and its summary written. The cases are independent: under pytest-xdist
(``-n 2``, the default) they spread over the workers; ``-m chaos`` selects them. The table of
cases and outcomes is in docs/chaos.md (``-s`` prints each case's row; ``CHAOS_TABLE=FILE``
appends it to FILE). Loss and latency together are marked ``xfail`` and not run by default
(see docs/chaos.md).
"""

from __future__ import annotations

import json
import os
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass

import pytest

import mtusp
from fleet.coordinator import CoordinatorConfig
from fleet.events import AssignmentHeld, AssignmentSent, FleetUp, VehicleLost, VehicleReadmitted, Waiting
from fleet.router import RouterProcess
from fleet.scenario import VehicleEntry
from fleet.zconfig import ZenohSettings, free_tcp_port, loopback_endpoint
from mission_io.geodesy import GeoFrame
from mission_io.mcaplog.info import log_info
from mtusp.app.launch import Survey
from fleet.bridgeproc import BridgeProcess
from mtusp.vehicle import VehicleModel
from tools.chaos import MAP, ORIGIN, Hogs, mock_rovers

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(120)]

FRAME = GeoFrame(*ORIGIN)
SCALE = 8.0
PHASES = ("before_plan", "planning", "uploads", "driving", "replan")


@dataclass(frozen=True)
class Case:
    """One chaos case: the router stopped at ``phase`` for ``down_s``, and/or the other faults."""

    phase: str | None = None
    down_s: float = 0.0
    bridge_restart: bool = False
    loss: float = 0.0
    latency_ms: float = 0.0
    hogs: int = 0

    @property
    def name(self) -> str:
        parts = [f"router-{self.phase}-{self.down_s:g}s"] if self.phase else []
        parts += ["bridge-restart"] if self.bridge_restart else []
        parts += [f"loss-{100 * self.loss:g}%"] if self.loss else []
        parts += [f"latency-{self.latency_ms:g}ms"] if self.latency_ms else []
        parts += [f"hog-{self.hogs}"] if self.hogs else []
        return "+".join(parts)

    @property
    def victim(self) -> str | None:
        """The rover the case takes away itself (its loss is the truth)."""
        return "ugv3" if self.phase == "replan" else "ugv2" if self.bridge_restart else None


_BOTH_LINKS = pytest.mark.xfail(run=False, reason="20 % loss and 300 ms latency at once: nobody lost, but each "
                                "assignment takes about 30 s and the run passes 120 s (docs/chaos.md)")
CASES = ([Case(phase=p, down_s=d) for p in PHASES for d in (1.0, 3.0, 10.0)]
         + [Case(bridge_restart=True), Case(loss=0.2), Case(latency_ms=300.0),
            Case(hogs=1), pytest.param(Case(loss=0.2, latency_ms=300.0), marks=_BOTH_LINKS),
            Case(phase="planning", down_s=3.0, hogs=1),
            Case(phase="driving", down_s=3.0, loss=0.2),
            Case(bridge_restart=True, hogs=1)])


class Chaos:
    """Injects a case's faults, each when its phase of the run begins (seen on the event bus)."""

    def __init__(self, case: Case, survey: Survey, router: RouterProcess, mocks) -> None:
        self.case, self.survey, self.router, self.mocks = case, survey, router, mocks
        self.log: dict[str, float] = {}
        self._held: set[str] = set()
        self._threads: list[threading.Thread] = []
        self._lock = threading.Lock()

    def _once(self, what: str, delay_s: float, action) -> None:
        with self._lock:
            if what in self.log:
                return
            self.log[what] = time.monotonic()

        def go():
            time.sleep(delay_s)
            action()
        t = threading.Thread(target=go, daemon=True)
        t.start()
        self._threads.append(t)

    def outage(self) -> None:
        self.router.kill()
        self.log["router_down"] = time.monotonic()
        time.sleep(self.case.down_s)
        self.router.start()
        self.log["router_up"] = time.monotonic()

    def outage_once_connected(self) -> None:
        """The outage as soon as every bridge's token reached the coordinator (their sessions are
        open: a bridge that starts while its router is unreachable exits, which is not this case)."""
        coord = self.survey.coordinator
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not set(self.survey.coordinator.vehicle_ids) <= coord._alive:
            time.sleep(0.01)
        self.outage()

    def kill_victim(self) -> None:
        i = int(self.case.victim[3:]) - 1
        self.mocks.rovers[i].kill()
        self.survey.bridges[self.case.victim].kill()

    def restart_bridge(self) -> None:
        old = self.survey.bridges[self.case.victim]
        old.kill()
        old.popen.wait(timeout=10)
        time.sleep(0.5)
        self.survey.bridges[self.case.victim] = BridgeProcess.spawn(old.config, old.log_path)
        self.log["bridge_back"] = time.monotonic()

    def on_event(self, ev) -> None:
        c = self.case
        if isinstance(ev, AssignmentHeld) and ev.version == 1:
            self._held.add(ev.vehicle)
        all_held = len(self._held) == len(self.survey.vehicles)
        if c.phase == "before_plan" and isinstance(ev, Waiting):
            self._once("outage", 0.0, self.outage_once_connected)
        elif c.phase == "planning" and isinstance(ev, FleetUp):
            self._once("outage", 0.2, self.outage)
        elif c.phase == "uploads" and isinstance(ev, AssignmentSent) and ev.version == 1:
            with self._lock:
                first = "outage" not in self.log
                self.log.setdefault("outage", time.monotonic())
            if first:  # at once, before the first query goes out
                self.router.kill()
                self.log["router_down"] = time.monotonic()
                self._once("restart", c.down_s, lambda: (self.router.start(), self.log.update(router_up=time.monotonic())))
        elif c.phase == "driving" and all_held:
            self._once("outage", 1.0, self.outage)
        elif c.phase == "replan" and all_held:
            self._once("kill", 1.0, self.kill_victim)
        if c.phase == "replan" and isinstance(ev, VehicleLost) and ev.vehicle == c.victim:
            self._once("outage", 0.0, self.outage)
        if c.bridge_restart and all_held:
            self._once("bridge", 1.0, self.restart_bridge)

    def join(self) -> None:
        for t in self._threads:
            t.join(timeout=30)


def run_case(case: Case, tmp_path):
    """Run ``case``; the result, the events, what was injected when, the wall time."""
    area = mtusp.read_map(mtusp.bundled_map(MAP))
    endpoint = loopback_endpoint(free_tcp_port())
    zenoh = ZenohSettings(mode="client", connect=(endpoint,), listen=())
    config = CoordinatorConfig(sensor_range_m=8.0, plan_seconds=1.5, replan_seconds=0.5, seed=1, run_timeout_s=100.0,
                               time_scale=SCALE, vehicle_model=VehicleModel(speed_m_s=2.0))
    events: list = []
    with ExitStack() as stack:
        router = stack.enter_context(RouterProcess((endpoint,)))
        mocks = stack.enter_context(mock_rovers(3, time_scale=SCALE, loss=case.loss, latency_ms=case.latency_ms))
        vehicles = [VehicleEntry(f"ugv{i + 1}", r.url, r.sysid) for i, r in enumerate(mocks.rovers)]
        survey = stack.enter_context(Survey(area, FRAME, vehicles, config, tmp_path, zenoh=zenoh))
        chaos = Chaos(case, survey, router, mocks)
        survey.coordinator.bus.subscribe(events.append)
        survey.coordinator.bus.subscribe(chaos.on_event)
        stack.enter_context(Hogs(case.hogs, max_s=150.0))
        survey.start_bridges()
        t0 = time.monotonic()
        result = survey.run()
        wall = time.monotonic() - t0
        chaos.join()
        outputs = survey.write_outputs(case.name)
        survey.close()
    return result, events, chaos.log, wall, outputs


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_chaos(case, tmp_path):
    result, events, injected, wall, outputs = run_case(case, tmp_path)
    lost = sorted({l.vehicle for l in result.losses})
    readmitted = sorted({e.vehicle for e in events if isinstance(e, VehicleReadmitted)})
    line = (f"| {case.name} | {result.outcome} | {100 * result.coverage:.1f} % | {len(result.plans)} | "
            f"{', '.join(f'{l.vehicle} ({l.cause})' for l in result.losses) or '-'} | "
            f"{', '.join(readmitted) or '-'} | {len(result.outages)} | {wall:.1f} s |")
    print("\n" + line)
    if os.environ.get("CHAOS_TABLE"):  # the table of docs/chaos.md, one row a case
        with open(os.environ["CHAOS_TABLE"], "a") as f:
            f.write(line + "\n")
    if case.phase:
        assert "router_up" in injected, f"the router was not stopped and started again: {injected}"
    assert result.outcome == "complete", result.message
    assert result.coverage == 1.0
    # nobody lost for the coordinator's own trouble: only the rover a case takes away, if any
    assert set(lost) <= ({case.victim} if case.victim else set()), result.losses
    if case.bridge_restart:
        assert readmitted == [case.victim], "the restarted bridge's rover was not taken back"
    summary = json.loads(outputs.summary_json.read_text())
    assert summary["outcome"] == "complete" and summary["coverage"] == 1.0
    info = log_info(outputs.mcap)
    assert [p.version for p in info.plans] == [p.version for p in result.plans]
    assert info.event_counts().get("finished") == 1
