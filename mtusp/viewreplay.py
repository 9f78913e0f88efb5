"""What a deadline decided in a plan of the default method, so that the plan can be made again.

Under a wall-clock deadline the ``views`` method decides four things by time:
the coarsening of a large map, the number of distance hubs, where the
viewing of lattice candidates stops, and where a local search is cut short.
Each is recorded in the plan's ``stats`` (key ``replay``) and
``plan(..., iterations=K, replay=ViewReplay.from_stats(stats), time_limit_s=None)``
takes them as explicit bounds: the same inputs then give the identical plan.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from mtusp.errors import PlanInputError

STATS_KEY = "replay"


@dataclass(frozen=True, kw_only=True)
class ViewReplay:
    """The deadline's decisions: ``coarsen`` (cells merged per side), ``hubs`` asked for,
    ``view_limit`` (candidates viewed before the lattice stopped; None: every level),
    ``local_checks`` (stop checks of the local searches passed before the deadline cut one; None: never)."""

    coarsen: int = 1
    hubs: int = 48
    view_limit: int | None = None
    local_checks: int | None = None

    def __post_init__(self) -> None:
        if self.coarsen < 1:
            raise PlanInputError(f"replay coarsen = {self.coarsen} must be at least 1")
        if self.hubs < 1:
            raise PlanInputError(f"replay hubs = {self.hubs} must be at least 1")
        for name in ("view_limit", "local_checks"):
            v = getattr(self, name)
            if v is not None and v < 0:
                raise PlanInputError(f"replay {name} = {v} must not be negative")

    def to_json(self) -> dict[str, Any]:
        return {"coarsen": self.coarsen, "hubs": self.hubs, "view_limit": self.view_limit,
                "local_checks": self.local_checks}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "ViewReplay":
        try:
            return cls(coarsen=int(data.get("coarsen", 1)), hubs=int(data.get("hubs", 48)),
                       view_limit=None if data.get("view_limit") is None else int(data["view_limit"]),
                       local_checks=None if data.get("local_checks") is None else int(data["local_checks"]))
        except (TypeError, ValueError, AttributeError) as exc:
            raise PlanInputError(f"replay record {data!r} is not valid: {exc}") from exc

    @classmethod
    def from_stats(cls, stats: Mapping[str, Any]) -> "ViewReplay | None":
        """The record in a plan's JSON ``stats`` (None when it holds none: another method, or an older plan)."""
        rec = stats.get(STATS_KEY) if stats else None
        return None if rec is None else cls.from_json(rec)
