"""How close the rovers of a run came to each other, from its MCAP log alone.

Every ``/fleet/<v>/fix`` is put in metres (local east-north about the first fix of the log,
``pymap3d.geodetic2enu``) and interpolated at ``rate_hz`` (10 Hz) on one time grid from the
first fix of the log to its last. A rover stands where it was last heard until the end of the
log (a dead rover stays where it stopped) and is not there before its first fix. For each pair
of rovers: the least centre distance and when, the least gap between their bodies (centre
distance less both radii), how long the gap was below the separation and in how many episodes.

The separation and the radius come from the logged plans (their ``separation_m`` and the
vehicle block's ``robot_radius_m``, the largest any plan gives), else 0.3 m each
(:data:`DEFAULT_SEPARATION_M`, :data:`DEFAULT_ROBOT_RADIUS_M`), unless the caller says.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import topics
from .errors import LogReadError
from .reader import iter_records, read_summary

DEFAULT_SEPARATION_M = 0.3
DEFAULT_ROBOT_RADIUS_M = 0.3
RATE_HZ = 10.0


@dataclass(frozen=True)
class PairSeparation:
    """Two rovers over the time both were on the floor; times in seconds from the log's start (as
    ``mtusp log info`` counts them)."""

    a: str
    b: str
    common_s: float
    least_distance_m: float
    least_at_s: float
    least_gap_m: float
    below_s: float
    episodes: int

    def to_json(self) -> dict[str, Any]:
        return {"pair": [self.a, self.b], "common_s": round(self.common_s, 3),
                "least_distance_m": round(self.least_distance_m, 3), "least_at_s": round(self.least_at_s, 3),
                "least_gap_m": round(self.least_gap_m, 3), "below_separation_s": round(self.below_s, 3),
                "episodes": self.episodes}


@dataclass(frozen=True)
class SeparationReport:
    """The pairs of one log, and what they were measured against (``*_source``: plan, default, given)."""

    path: str
    vehicles: tuple[str, ...]
    separation_m: float
    separation_source: str
    robot_radius_m: float
    robot_radius_source: str
    rate_hz: float
    span_s: float
    pairs: tuple[PairSeparation, ...]
    max_step_m: float = 0.0
    """The farthest any rover moved between two of its fixes: what the straight lines between fixes
    may cut short (at 5 Hz and 2 m/s, 0.4 m; in 5x simulated time, 2 m)."""

    @property
    def least(self) -> PairSeparation | None:
        """The pair whose bodies came closest, or None with fewer than two rovers."""
        return min(self.pairs, key=lambda p: p.least_gap_m, default=None)

    @property
    def kept(self) -> bool:
        """No two bodies closer than the separation (true where there is no pair)."""
        return all(p.below_s == 0 for p in self.pairs)

    def to_json(self) -> dict[str, Any]:
        least = self.least
        return {"log": self.path, "vehicles": list(self.vehicles), "separation_m": self.separation_m,
                "separation_source": self.separation_source, "robot_radius_m": self.robot_radius_m,
                "robot_radius_source": self.robot_radius_source, "rate_hz": self.rate_hz,
                "span_s": round(self.span_s, 3), "max_step_m": round(self.max_step_m, 3), "kept": self.kept,
                "least_gap_m": None if least is None else round(least.least_gap_m, 3),
                "least_pair": None if least is None else [least.a, least.b],
                "pairs": [p.to_json() for p in self.pairs]}


def measure_separation(path: str | os.PathLike[str], *, robot_radius_m: float | None = None,
                       separation_m: float | None = None, rate_hz: float = RATE_HZ) -> SeparationReport:
    """Measure every pair of rovers of a complete run log (see the module doc)."""
    for name, value in (("robot_radius_m", robot_radius_m), ("separation_m", separation_m)):
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise LogReadError(f"{name}={value!r} not understood: metres >= 0 expected")
    if not rate_hz > 0:
        raise LogReadError(f"rate_hz={rate_hz!r} not understood: a rate > 0 expected")
    fixes, plan_sep, plan_radius, start_s = _read(path)
    sep, sep_src = _choose(separation_m, plan_sep, DEFAULT_SEPARATION_M)
    radius, radius_src = _choose(robot_radius_m, plan_radius, DEFAULT_ROBOT_RADIUS_M)
    vehicles = tuple(sorted(fixes))
    if not vehicles:
        return SeparationReport(os.fspath(path), (), sep, sep_src, radius, radius_src, rate_hz, 0.0, ())
    tracks = _enu_tracks(fixes)
    t0 = min(t[0, 0] for t in tracks.values())
    t1 = max(t[-1, 0] for t in tracks.values())
    grid = t0 + np.arange(int(np.floor((t1 - t0) * rate_hz)) + 1) / rate_hz
    pairs = tuple(_pair(a, b, tracks[a], tracks[b], grid, start_s, 2 * radius, sep, rate_hz)
                  for a, b in itertools.combinations(vehicles, 2))
    steps = [float(np.hypot(*np.diff(t[:, 1:], axis=0).T).max()) for t in tracks.values() if len(t) > 1]
    return SeparationReport(os.fspath(path), vehicles, sep, sep_src, radius, radius_src, rate_hz,
                            float(t1 - t0), tuple(p for p in pairs if p is not None), max(steps, default=0.0))


def _choose(given: float | None, logged: float | None, default: float) -> tuple[float, str]:
    if given is not None:
        return float(given), "given"
    if logged is not None:
        return float(logged), "plan"
    return default, "default"


def _read(path) -> tuple[dict[str, list[tuple[float, float, float]]], float | None, float | None, float]:
    """The fixes per vehicle (t_s, lat, lon), the largest separation and radius the plans name, and
    when the log starts (s)."""
    summary = read_summary(path)
    names = {ch.topic for ch in summary.channels.values()}
    fix_topics = [t for t in names if (p := topics.parse(t)) is not None and p.kind == topics.FIX]
    wanted = fix_topics + ([topics.PLAN] if topics.PLAN in names else [])
    fixes: dict[str, list[tuple[float, float, float]]] = {}
    seps: list[float] = []
    radii: list[float] = []
    for rec in iter_records(path, wanted) if wanted else ():
        msg = rec.decoded()
        if rec.topic == topics.PLAN:
            plan = msg.get("plan") if isinstance(msg, dict) else None
            plan = plan if isinstance(plan, dict) else {}
            vehicle = plan.get("vehicle") if isinstance(plan.get("vehicle"), dict) else {}
            seps += [float(plan["separation_m"])] if _metres(plan.get("separation_m")) else []
            radii += [float(vehicle["robot_radius_m"])] if _metres(vehicle.get("robot_radius_m"), positive=True) else []
            continue
        try:
            lat, lon = float(msg["latitude"]), float(msg["longitude"])
        except (KeyError, TypeError, ValueError):
            raise LogReadError(f"{rec.topic} message {rec.sequence}: no latitude/longitude") from None
        fixes.setdefault(topics.vehicle_of(rec.topic), []).append((rec.log_time_ns / 1e9, lat, lon))
    return fixes, max(seps, default=None), max(radii, default=None), summary.statistics.message_start_time / 1e9


def _metres(value: Any, positive: bool = False) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)
            and (value > 0 if positive else value >= 0))


def _enu_tracks(fixes: dict[str, list[tuple[float, float, float]]]) -> dict[str, np.ndarray]:
    """Per vehicle an array of rows (t_s, east_m, north_m), times increasing, about the first fix."""
    import pymap3d

    first = min((rows[0] for rows in fixes.values()), key=lambda r: r[0])
    out = {}
    for v, rows in fixes.items():
        a = np.array(sorted(rows), dtype=float)
        east, north, _ = pymap3d.geodetic2enu(a[:, 1], a[:, 2], 0.0, first[1], first[2], 0.0)
        out[v] = np.column_stack([a[:, 0], east, north])
    return out


def _pair(a: str, b: str, ta: np.ndarray, tb: np.ndarray, grid: np.ndarray, t0: float, radii_m: float,
          sep_m: float, rate_hz: float) -> PairSeparation | None:
    on = grid[grid >= max(ta[0, 0], tb[0, 0])]   # both on the floor; each stays where last heard
    if on.size == 0:
        return None
    d = np.hypot(np.interp(on, ta[:, 0], ta[:, 1]) - np.interp(on, tb[:, 0], tb[:, 1]),
                 np.interp(on, ta[:, 0], ta[:, 2]) - np.interp(on, tb[:, 0], tb[:, 2]))
    k = int(np.argmin(d))
    below = (d - radii_m) < sep_m
    episodes = int(below[0]) + int(np.count_nonzero(below[1:] & ~below[:-1]))
    return PairSeparation(a=a, b=b, common_s=float(on[-1] - on[0]), least_distance_m=float(d[k]),
                          least_at_s=float(on[k] - t0), least_gap_m=float(d[k] - radii_m),
                          below_s=float(np.count_nonzero(below)) / rate_hz, episodes=episodes)
