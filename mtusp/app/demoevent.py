"""The demo's own event: its kill (or hang) of a rover, shown to the caller among the fleet's events."""

from __future__ import annotations

from dataclasses import dataclass

from fleet.events import FleetEvent


@dataclass(frozen=True, kw_only=True)
class FaultInjected(FleetEvent):
    """The demo's own kill (or hang) of a rover: shown to the caller, not published or logged."""

    vehicle: str
    hang: bool = False

    @property
    def kind(self) -> str:
        return "demo_hang" if self.hang else "demo_kill"
