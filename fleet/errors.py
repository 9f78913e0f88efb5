"""The fleet package's exception tree.

Every error derives from :class:`FleetError` (a ``RuntimeError``), so the CLI
reports it as one line; bad scenario input also derives from ``ValueError``.
"""

from __future__ import annotations


class FleetError(RuntimeError):
    """Base of every error the fleet package raises."""


class UnreachableError(FleetError):
    """A Zenoh session in client mode (or with ``connect`` endpoints) found none of its routers:
    nothing is wrong with the settings, the router is not there (yet)."""


class ScenarioError(FleetError, ValueError):
    """A scenario file or argument that makes no sense; the message names the field."""


class RecordError(FleetError, ValueError):
    """A Zenoh payload that is not a valid fleet record."""


class FleetLost(FleetError):
    """Every vehicle has been lost before the area was fully seen."""


class StartRefused(FleetError):
    """A rover stands where no plan may start it (outside the map, on an obstacle): nobody is
    sent off. ``vehicles`` names them."""

    def __init__(self, message: str, vehicles: tuple[str, ...]) -> None:
        super().__init__(message)
        self.vehicles = vehicles


class ResumeError(FleetError, ValueError):
    """A run log that cannot be taken back (``mtusp run --resume``): not an MCAP file, no plan in it,
    another map; the message names the log and what is wrong."""
