"""mtusp.app.demoevent: the demo's kill or hang of a rover, as an event of the run."""

from __future__ import annotations

from fleet.events import FleetEvent
from mtusp.app.demoevent import FaultInjected


def test_a_kill_and_a_hang_are_two_kinds_of_one_event():
    kill, hang = FaultInjected(vehicle="ugv2"), FaultInjected(vehicle="ugv2", hang=True)
    assert isinstance(kill, FleetEvent) and (kill.kind, hang.kind) == ("demo_kill", "demo_hang")
    assert kill.vehicle == hang.vehicle == "ugv2" and kill != hang
