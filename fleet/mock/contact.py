"""When two moving discs first touch: the geometry of the mock fleet's collisions.

Each rover's track over a step is a few timed samples ``(t_s, north_m, east_m)``; between
samples it moves in a straight line at constant speed. :func:`first_contact` walks the common
time of two tracks piece by piece and solves, on each piece, when the centre distance first
comes down to the sum of the radii, so a fast pass-through within one step is found too.
Whether a pair already touching is a new contact is the caller's business (:mod:`fleet.mock.collision`).
Pure computation, no state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

Sample = tuple[float, float, float]
"""(t_s, north_m, east_m) of a rover's centre."""


@dataclass(frozen=True)
class Contact:
    """The first moment two discs touch: when, how far apart their centres were (the sum of the
    radii, or less where they already overlapped at the start of a piece), and where each was."""

    t_s: float
    distance_m: float
    own_ne_m: tuple[float, float]
    other_ne_m: tuple[float, float]


def position_at(track: Sequence[Sample], t_s: float) -> tuple[float, float]:
    """Where a track is at ``t_s``: linear between samples, standing before the first and after the last."""
    if t_s <= track[0][0]:
        return track[0][1], track[0][2]
    for (t0, n0, e0), (t1, n1, e1) in zip(track, track[1:]):
        if t_s <= t1:
            f = 0.0 if t1 <= t0 else (t_s - t0) / (t1 - t0)
            return n0 + (n1 - n0) * f, e0 + (e1 - e0) * f
    return track[-1][1], track[-1][2]


def distance_at(own: Sequence[Sample], other: Sequence[Sample], t_s: float) -> float:
    (n0, e0), (n1, e1) = position_at(own, t_s), position_at(other, t_s)
    return math.hypot(n1 - n0, e1 - e0)


def _first_root(d0: tuple[float, float], d1: tuple[float, float], reach_m: float) -> float | None:
    """Least f in [0, 1] where |d0 + (d1 - d0) f| <= reach_m, or None (d0 is outside the reach)."""
    vn, ve = d1[0] - d0[0], d1[1] - d0[1]
    a = vn * vn + ve * ve
    b = 2.0 * (d0[0] * vn + d0[1] * ve)
    c = d0[0] ** 2 + d0[1] ** 2 - reach_m ** 2
    if a <= 1e-18:
        return None
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return None
    f = (-b - math.sqrt(disc)) / (2.0 * a)
    return f if 0.0 <= f <= 1.0 else None


def first_contact(own: Sequence[Sample], other: Sequence[Sample], reach_m: float,
                  t0_s: float, t1_s: float) -> Contact | None:
    """The first time in ``[t0_s, t1_s]`` the centres are within ``reach_m`` (the sum of the
    radii), or None if they never are."""
    if distance_at(own, other, t0_s) <= reach_m:
        own_ne, other_ne = position_at(own, t0_s), position_at(other, t0_s)
        return Contact(t_s=t0_s, distance_m=distance_at(own, other, t0_s), own_ne_m=own_ne, other_ne_m=other_ne)
    cuts = sorted({t0_s, t1_s, *(s[0] for s in own if t0_s < s[0] < t1_s),
                   *(s[0] for s in other if t0_s < s[0] < t1_s)})
    for ta, tb in zip(cuts, cuts[1:]):
        a0, b0 = position_at(own, ta), position_at(other, ta)
        a1, b1 = position_at(own, tb), position_at(other, tb)
        f = _first_root((b0[0] - a0[0], b0[1] - a0[1]), (b1[0] - a1[0], b1[1] - a1[1]), reach_m)
        if f is None:
            continue
        t = ta + (tb - ta) * f
        own_ne, other_ne = position_at(own, t), position_at(other, t)
        return Contact(t_s=t, distance_m=math.hypot(other_ne[0] - own_ne[0], other_ne[1] - own_ne[1]),
                       own_ne_m=own_ne, other_ne_m=other_ne)
    return None
