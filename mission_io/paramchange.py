"""One autopilot parameter change: the record every path writes it as.

:class:`ParamChange` is what :func:`mission_io.navsettings.apply_nav_settings` reports (set, or kept
with ``keep_params``), what a parameter record holds (:mod:`mission_io.paramrecord`, with the time it
was set), and what the fleet's bridge reports to the coordinator (``AssignmentReply.params_changed``,
the ``ParamsChanged`` event). Its JSON forms are those each path wrote before it: ``[name, old, new]``
on Zenoh and in ``/events`` (:meth:`ParamChange.to_list`, read back by :meth:`ParamChange.of`), and
``{"name", "old", "new", "t"}`` in a parameter record (:meth:`ParamChange.to_json`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

__all__ = ["ParamChange"]


@dataclass(frozen=True)
class ParamChange:
    """Parameter ``name`` from ``old`` to ``new`` (what the plan needs, or what the vehicle read back)."""

    name: str
    old: float
    new: float
    t: str = ""
    """When it was set (UTC, ``2026-01-31T12:00:00Z``), where that is recorded (a parameter record); "" elsewhere."""

    def __str__(self) -> str:
        return f"{self.name} {self.old:g} -> {self.new:g}"

    def __iter__(self) -> Iterator:
        """``name, old, new = change``, as the tuples it replaces."""
        return iter((self.name, self.old, self.new))

    def to_list(self) -> list:
        """``[name, old, new]``: its JSON on Zenoh and in the run log's events."""
        return [self.name, self.old, self.new]

    def to_json(self) -> dict:
        """Its JSON in a parameter record."""
        return {"name": self.name, "old": self.old, "new": self.new, "t": self.t}

    @classmethod
    def of(cls, value) -> "ParamChange":
        """A change from a ``ParamChange`` or a ``(name, old, new)`` sequence (JSON's list): the name a
        string, the values floats; a TypeError or ValueError for anything else."""
        name, old, new = value
        return cls(str(name), float(old), float(new))
