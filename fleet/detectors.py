"""The fleet's failure detectors: one small protocol, :class:`FailureDetector`, that each implements.

A detector is handed, at each of its passes, the time and a :class:`FleetView` (the alive rovers'
latest status and assignment, and whether rovers are judged now: not while our own link is down or
just back), and returns what it found as :class:`fleet.dropout.Loss` records (vehicle, cause, when,
why), not yet declared. The coordinator takes every finding alike (:meth:`fleet.losses.LossHandling._take`):
a cause with ``sends_home`` (the battery reserve) sends the rover home and declares it once the command
went; any other is declared at once (once per vehicle, :meth:`fleet.dropout.DropoutDetector.declare`)
and announced (``VehicleLost``); the loop replans for the survivors.

The detectors: :class:`fleet.dropout.DropoutDetector` (liveliness, silence; every pass of the loop),
:class:`fleet.progress.ProgressMonitor` (stalled) and :class:`fleet.battery.BatteryWatch` (battery;
both at each update). Adding one: a :class:`fleet.variants.Cause` member (its flags) and a class with
:meth:`FailureDetector.find`, listed in the coordinator's ``detectors``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Protocol

from fleet.dropout import Loss
from fleet.progress import Observation

__all__ = ["FailureDetector", "FleetView"]


@dataclass(frozen=True)
class FleetView:
    """What a detector judges: ``observations``, vehicle -> :class:`fleet.progress.Observation` of each
    rover not lost; ``judging``: False while our own link is down or just back (no rover's fault)."""

    observations: Mapping[str, Observation] = field(default_factory=dict)
    judging: bool = True


class FailureDetector(Protocol):
    """A watch that finds rovers to give up (see the module doc)."""

    def find(self, now_ns: int, fleet: FleetView) -> list[Loss]:
        """The losses found at ``now_ns`` (monotonic), each once: not yet declared."""
        ...
