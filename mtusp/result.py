"""The planner's output records and the plan JSON contract (DESIGN.md)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from mtusp.area import Area
from mtusp.cover import Cover
from mtusp.errors import PlanInputError
from mtusp.visibility import VerificationReport


@dataclass(frozen=True)
class VehiclePlan:
    """One vehicle's path: ``waypoints[0]`` is its start; ``surveillance`` indexes waypoints in cover sets."""

    id: str
    waypoints: np.ndarray
    surveillance: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        wps = np.asarray(self.waypoints, dtype=float).reshape(-1, 2)
        if len(wps) == 0:
            raise PlanInputError(f"vehicle {self.id!r} has no waypoints (not even its start)")
        wps = wps.copy()
        wps.setflags(write=False)
        object.__setattr__(self, "waypoints", wps)
        object.__setattr__(self, "surveillance", tuple(int(i) for i in self.surveillance))

    @property
    def length_m(self) -> float:
        if len(self.waypoints) < 2:
            return 0.0
        return float(np.hypot(*np.diff(self.waypoints, axis=0).T).sum())


@dataclass(frozen=True)
class PlanStats:
    """How the plan was made."""

    sets: int
    seconds: float
    iterations: int
    seed: int
    method: str = "tabu"
    cover: str = "maximal"
    candidates: int = 0
    evaluations: int = 0
    improvements: int = 0
    seconds_setup: float = 0.0
    target_cells: int = 0
    unreachable_cells: int = 0
    grid: tuple[int, int] = (0, 0)
    resolution: float = 1.0


@dataclass(frozen=True)
class Plan:
    """Paths for every vehicle, with the objective they achieve (lengths in metres)."""

    vehicles: tuple[VehiclePlan, ...]
    sensor_range: float
    alpha: float
    stats: PlanStats | None = None

    @property
    def makespan(self) -> float:
        return max((v.length_m for v in self.vehicles), default=0.0)

    @property
    def total(self) -> float:
        return float(sum(v.length_m for v in self.vehicles))

    def vehicle(self, vid: str) -> VehiclePlan:
        for v in self.vehicles:
            if v.id == vid:
                return v
        raise LookupError(f"no vehicle {vid!r} in the plan (vehicles: {', '.join(v.id for v in self.vehicles)})")

    def to_json(self) -> dict:
        out = {
            "vehicles": [{"id": v.id, "waypoints": [[round(float(x), 6), round(float(y), 6)] for x, y in v.waypoints],
                          "surveillance": list(v.surveillance)} for v in self.vehicles],
            "sensor_range": None if math.isinf(self.sensor_range) else float(self.sensor_range),
            "alpha": float(self.alpha),
            "objective": {"makespan": round(self.makespan, 6), "total": round(self.total, 6)},
        }
        if self.stats is not None:
            stats = asdict(self.stats)
            stats["grid"] = list(self.stats.grid)
            out["stats"] = stats
        return out

    @staticmethod
    def from_json(data: dict) -> "Plan":
        try:
            vehicles = tuple(VehiclePlan(str(v["id"]), np.asarray(v["waypoints"], dtype=float),
                                         tuple(v.get("surveillance", ()))) for v in data["vehicles"])
            rng = data.get("sensor_range")
            sensor_range = math.inf if rng is None else float(rng)
            alpha = float(data.get("alpha", 1.0))
        except (KeyError, TypeError, ValueError) as exc:
            raise PlanInputError(f"not a plan JSON (see DESIGN.md's contract): {exc}") from exc
        stats = None
        if isinstance(data.get("stats"), dict):
            known = {k: v for k, v in data["stats"].items() if k in PlanStats.__dataclass_fields__}
            try:
                if "grid" in known:
                    known["grid"] = tuple(known["grid"])
                stats = PlanStats(**known)
            except TypeError:
                stats = None
        return Plan(vehicles, sensor_range, alpha, stats)


@dataclass(frozen=True)
class PlanResult:
    """What :func:`mtusp.plan` returns: the plan, its objective, its check, and what it was planned on."""

    plan: Plan
    objective: float
    report: VerificationReport
    cover: Cover
    area: Area
    targets: np.ndarray = field(repr=False)
    stats: PlanStats

    def summary(self) -> str:
        p = self.plan
        busy = sum(1 for v in p.vehicles if len(v.waypoints) > 1)
        return (f"{len(p.vehicles)} vehicles ({busy} moving), {self.stats.sets} sets, makespan {p.makespan:.1f} m, "
                f"total {p.total:.1f} m, objective {self.objective:.1f}; {self.report.summary()}; "
                f"{self.stats.iterations} iterations in {self.stats.seconds:.1f} s (seed {self.stats.seed})")
