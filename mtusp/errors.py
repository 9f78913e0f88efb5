"""The planner's exception tree: every error names the value that is wrong."""

from __future__ import annotations


class MtuspError(ValueError):
    """Base of every error the planner raises on bad input."""


class MapError(MtuspError):
    """A map file or array that cannot be read or makes no sense."""


class PlanInputError(MtuspError):
    """A planning request that cannot be planned (bad start, range, alpha...)."""
