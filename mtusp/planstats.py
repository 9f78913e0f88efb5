"""What the plan document says about its paths besides them: the :class:`Objective` they achieve,
how the plan was made (:class:`PlanStats`) and its own check (:class:`Verification`)."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any, Mapping

from mtusp.planfields import PlanDocumentError, frozen_extra, integer, is_int, json_object, number, require, string


@dataclass(frozen=True, kw_only=True)
class Objective:
    """What the paths achieve: the longest path and the sum of all paths, in metres."""

    makespan_m: float
    total_m: float
    makespan_s: float | None = None
    """The latest finishing time of a timed plan, holds included (None: untimed)."""

    def to_json(self) -> dict[str, float]:
        out = {"makespan": round(self.makespan_m, 6), "total": round(self.total_m, 6)}
        if self.makespan_s is not None:
            out["makespan_s"] = round(self.makespan_s, 6)
        return out


_STATS_KEYS = {  # JSON key -> Python field
    "sets": "sets", "seconds": "elapsed_s", "iterations": "iterations", "seed": "seed", "method": "method",
    "cover": "cover", "candidates": "candidates", "evaluations": "evaluations", "improvements": "improvements",
    "seconds_setup": "setup_s", "target_cells": "target_cells", "unreachable_cells": "unreachable_cells",
    "grid": "grid", "resolution": "resolution_m",
}


@dataclass(frozen=True, kw_only=True)
class PlanStats:
    """How the plan was made: ``sets`` in the cover, ``elapsed_s`` of planning (``setup_s`` of it
    before the search), search ``iterations`` with ``seed``, and the grid planned on.

    The first four are the format's required keys; the others are None when a file does not
    hold them (and are then not written)."""

    sets: int
    elapsed_s: float
    iterations: int
    seed: int
    method: str | None = None
    cover: str | None = None
    candidates: int | None = None
    evaluations: int | None = None
    improvements: int | None = None
    setup_s: float | None = None
    target_cells: int | None = None
    unreachable_cells: int | None = None
    grid: tuple[int, int] | None = None
    resolution_m: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Keys of the JSON ``stats`` block this module does not know (``version`` in a fleet run), kept."""

    def __post_init__(self) -> None:
        if self.grid is not None:
            object.__setattr__(self, "grid", tuple(int(n) for n in self.grid))
        clash = sorted(set(self.extra) & set(_STATS_KEYS))
        if clash:
            raise PlanDocumentError(clash[0], "is a known stats key, not an extra")
        object.__setattr__(self, "extra", frozen_extra(self.extra))

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, name in _STATS_KEYS.items():
            value = getattr(self, name)
            if value is not None:
                out[key] = list(value) if name == "grid" else value
        out.update(copy.deepcopy(dict(self.extra)))
        return out

    @staticmethod
    def from_json(data: object) -> "PlanStats":
        data = json_object(data, "")
        require(data, ("sets", "seconds", "iterations", "seed"), "")
        kw: dict[str, Any] = {}
        for key in ("sets", "iterations", "candidates", "evaluations", "improvements", "target_cells",
                    "unreachable_cells"):
            if key in data:
                kw[_STATS_KEYS[key]] = integer(data[key], key, minimum=0)
        if "seed" in data:
            kw["seed"] = integer(data["seed"], "seed")
        for key in ("seconds", "seconds_setup"):
            if key in data:
                kw[_STATS_KEYS[key]] = number(data[key], key, minimum=0.0)
        if "resolution" in data:
            kw["resolution_m"] = number(data["resolution"], "resolution", positive=True)
        for key in ("method", "cover"):
            if key in data:
                kw[key] = string(data[key], key)
        if "grid" in data:
            grid = data["grid"]
            if not (isinstance(grid, list) and len(grid) == 2 and all(is_int(n) and n >= 0 for n in grid)):
                raise PlanDocumentError("grid", f"{grid!r} is not [rows, columns]")
            kw["grid"] = tuple(grid)
        kw["extra"] = {k: v for k, v in data.items() if k not in _STATS_KEYS}
        return PlanStats(**kw)


_VERIFICATION_KEYS = ("ok", "coverage", "target_cells", "covered_cells", "unreachable_cells",
                      "blocked_segments", "points_outside")


@dataclass(frozen=True, kw_only=True)
class Verification:
    """The plan's own check, as written: ``ok``, the ``coverage`` share (0..1) of the reachable free
    cells seen, and the (vehicle id, index) of any segment crossing an obstacle or waypoint outside
    free space."""

    ok: bool
    coverage: float
    target_cells: int
    covered_cells: int
    unreachable_cells: int = 0
    blocked_segments: tuple[tuple[str, int], ...] = ()
    points_outside: tuple[tuple[str, int], ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Keys of the JSON ``verification`` block this module does not know, kept."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "blocked_segments", tuple((str(v), int(k)) for v, k in self.blocked_segments))
        object.__setattr__(self, "points_outside", tuple((str(v), int(k)) for v, k in self.points_outside))
        object.__setattr__(self, "extra", frozen_extra(self.extra))

    @staticmethod
    def from_report(report: Any) -> "Verification":
        """From :class:`mtusp.visibility.VerificationReport` (through its JSON, so new fields are kept)."""
        return Verification.from_json(report.to_json())

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"ok": self.ok, "coverage": self.coverage, "target_cells": self.target_cells,
                               "covered_cells": self.covered_cells, "unreachable_cells": self.unreachable_cells,
                               "blocked_segments": [list(s) for s in self.blocked_segments],
                               "points_outside": [list(s) for s in self.points_outside]}
        out.update(copy.deepcopy(dict(self.extra)))
        return out

    @staticmethod
    def from_json(data: object) -> "Verification":
        data = json_object(data, "")
        require(data, ("ok", "coverage", "target_cells", "covered_cells"), "")
        if not isinstance(data["ok"], bool):
            raise PlanDocumentError("ok", f"{data['ok']!r} is not true or false")
        coverage = number(data["coverage"], "coverage", minimum=0.0)
        if coverage > 1.0:
            raise PlanDocumentError("coverage", f"{coverage!r} must be a share in [0, 1]")
        kw: dict[str, Any] = {"ok": data["ok"], "coverage": coverage}
        for key in ("target_cells", "covered_cells", "unreachable_cells"):
            if key in data:
                kw[key] = integer(data[key], key, minimum=0)
        for key in ("blocked_segments", "points_outside"):
            items = data.get(key, [])
            if not isinstance(items, list):
                raise PlanDocumentError(key, "must be a list of [vehicle id, index]")
            for i, item in enumerate(items):
                if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], str) and is_int(item[1])):
                    raise PlanDocumentError(f"{key}[{i}]", f"{item!r} is not [vehicle id, index]")
            kw[key] = tuple(tuple(item) for item in items)
        kw["extra"] = {k: v for k, v in data.items() if k not in _VERIFICATION_KEYS}
        return Verification(**kw)
