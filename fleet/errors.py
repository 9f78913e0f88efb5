"""The fleet package's exception tree.

Every error derives from :class:`FleetError` (a ``RuntimeError``), so the CLI
reports it as one line; bad scenario input also derives from ``ValueError``.
"""

from __future__ import annotations


class FleetError(RuntimeError):
    """Base of every error the fleet package raises."""


class ScenarioError(FleetError, ValueError):
    """A scenario file or argument that makes no sense; the message names the field."""


class RecordError(FleetError, ValueError):
    """A Zenoh payload that is not a valid fleet record."""


class AssignmentError(FleetError):
    """A mission assignment that a bridge did not confirm (no reply, upload failed)."""


class FleetLost(FleetError):
    """Every vehicle has been lost before the area was fully seen."""
