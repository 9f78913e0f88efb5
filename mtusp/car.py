"""Car steering: a forward path of curvature at most 1 / turn radius through the key points.

The key points are the skid path's vertices (start, surveillance points, the
corners the path bends at, the end). Each gets a few candidate headings (along its
incoming and outgoing legs, their bisector, and every 45 degrees); consecutive key
points are joined by Dubins paths (:mod:`mtusp.dubins`), and a corner vertex that
is not a surveillance point may be skipped (a Dubins path straight to one of the
next four). The cheapest chain of poses is found by a dynamic programme over
(key point, heading), lazily: the chain is computed on lengths alone, its Dubins
pieces are then checked (swept path free on the grid, clearance kept), a piece that
collides is removed and one short of clearance made dearer, and the programme runs
again until every piece of the chosen chain has been checked.

Where no Dubins piece between two consecutive key points is free whatever the
headings (a dead end, a room too small to turn in), the chain takes the straight
leg there as it is and marks it *undrivable*: the result says which, and the check
of the driven path flags its corners. Nothing is silently smoothed over.

Reversing (``reverse_ok``, the default for a car): the car may stop at a key point and drive on
backwards (a cusp), and forward again at a later one, as a Reeds-Shepp path does. A leg driven
backwards with the car's heading h traces a curve of motion heading h + pi, so the same Dubins
table serves both directions: the programme's state is (key point, motion heading, direction),
a cusp flips the motion heading (the candidate headings are closed under + pi) and the
direction, at :data:`CUSP_COST_M`, and a backward leg costs :data:`REVERSE_FACTOR` times its
length. This is how the car gets into a dead end and out again (a three-point turn at its end).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mtusp import dubins
from mtusp.area import Area
from mtusp.jit import kernel, warmer
from mtusp.swept import Clearance, chords_free, pairs_free

log = logging.getLogger(__name__)

HEADINGS = 12             # evenly spaced candidate headings at each key point, besides the legs' own
SKIP = 4                 # a non-surveillance vertex may be skipped by pieces reaching up to SKIP ahead
RADIUS_MARGIN = 1.03     # plan on a slightly larger circle so the sampled chords stay under 1/R
_BREAK = 1e6             # cost of taking an undrivable straight leg
_MAX_ROUNDS = 200
_BATCHES = (8, 96, 480)   # pieces of a leg checked at once, cheapest first; then the leg is given up
CUSP_COST_M = 2.0        # a stop and a change of direction, in metres of driving
REVERSE_FACTOR = 1.25    # a backward leg costs this much more than a forward one of the same length


@dataclass(frozen=True)
class CarPath:
    """A car's dense waypoints, the index of each surveillance point in them, and where it cannot drive."""

    waypoints: np.ndarray
    surveillance: tuple[int, ...]
    undrivable: tuple[tuple[int, int], ...]   # (from, to) waypoint indices of legs a car cannot drive
    reverse: tuple[int, ...] = ()             # waypoints reached driving backwards (the leg into each)
    undrivable_keys: tuple[tuple[int, int], ...] = ()   # the same legs as key point indices (for the retry)


def _headings(pts: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Candidate headings (n, K) for each key point, and each heading's opposite (K,) when ``closed``
    (the legs' own headings then come with their opposites; the even grid is closed by itself)."""
    n = len(pts)
    d = np.diff(pts, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    h_in = np.concatenate([[ang[0]], ang]) if n > 1 else np.zeros(1)
    h_out = np.concatenate([ang, [ang[-1]]]) if n > 1 else np.zeros(1)
    bis = np.angle(np.exp(1j * h_in) + np.exp(1j * h_out))
    grid = np.arange(HEADINGS) * (2 * np.pi / HEADINGS)
    own = np.stack([bis, h_in, h_out], axis=1)
    g = np.arange(HEADINGS)
    if not closed:
        return np.concatenate([own, np.broadcast_to(grid, (n, HEADINGS))], axis=1), None
    heads = np.concatenate([own, own + np.pi, np.broadcast_to(grid, (n, HEADINGS))], axis=1)
    return heads, np.concatenate([[3, 4, 5, 0, 1, 2], 6 + (g + HEADINGS // 2) % HEADINGS])


def car_path(area: Area, key_points: np.ndarray, surveillance: tuple[int, ...], *, turn_radius_m: float,
             clearance_m: float, step_m: float, reverse_ok: bool = True, retry: bool = True) -> CarPath:
    """Dense waypoints (every ``step_m`` at most) of curvature <= 1 / ``turn_radius_m`` through the key points,
    forward, or with backward stretches where ``reverse_ok``.

    Where a car that may reverse still finds a leg undrivable, the chain is made again with more
    places to change direction: points on the legs near each undrivable one, one and two turning
    radii from their ends and at their middle (:func:`_densify`), so that a three-point turn can
    stop where there is room (not with ``retry`` False: a shaping past its deadline)."""
    kw = dict(turn_radius_m=turn_radius_m, clearance_m=clearance_m, step_m=step_m, reverse_ok=reverse_ok)
    out = _car_path(area, key_points, surveillance, **kw)
    if out.undrivable and reverse_ok and retry:
        near = {leg for i, j in out.undrivable_keys for leg in range(i - 2, j + 2)}
        pts, marks = _densify(np.asarray(key_points, dtype=float).reshape(-1, 2), surveillance, turn_radius_m, near)
        again = _car_path(area, pts, marks, **kw)
        if len(again.undrivable) < len(out.undrivable):
            out = again
    return out


def _densify(pts: np.ndarray, surveillance: tuple[int, ...], radius_m: float, legs: set[int]
             ) -> tuple[np.ndarray, tuple[int, ...]]:
    """The key points with points added on the ``legs`` (leg i: key point i to i + 1; 1 and 2 radii from
    either end, the middle), and the surveillance indices into them."""
    out, index = [pts[0]], [0]
    for leg, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        length = float(np.hypot(*(b - a)))
        ts = {0.5} if leg in legs else set()
        for d in (radius_m, 2 * radius_m):
            if leg in legs and 2 * d < length:
                ts |= {d / length, 1 - d / length}
        out.extend(a + t * (b - a) for t in sorted(ts))
        out.append(b)
        index.append(len(out) - 1)
    return np.array(out), tuple(index[i] for i in surveillance)


def _car_path(area: Area, key_points: np.ndarray, surveillance: tuple[int, ...], *, turn_radius_m: float,
              clearance_m: float, step_m: float, reverse_ok: bool) -> CarPath:
    """:func:`car_path` on the key points as given."""
    pts = np.asarray(key_points, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n < 2:
        return CarPath(pts.copy(), tuple(surveillance), ())
    radius = turn_radius_m * RADIUS_MARGIN
    heads, opp = _headings(pts, reverse_ok)
    must = np.zeros(n, dtype=bool)
    must[list(surveillance)] = True
    must[[0, n - 1]] = True
    W, L = _pieces(pts, heads, must, radius)
    straight = np.hypot(*np.diff(pts, axis=0).T)
    cl = Clearance(area.free, clearance_m / area.resolution)
    c_cells = clearance_m / area.resolution
    need = np.minimum(c_cells, cl.points(np.stack(area.to_grid(pts[:, 0], pts[:, 1]), axis=1)))
    check_step = min(0.2, area.resolution, step_m)
    legs = _Legs(area, cl, pts, heads, W, L, radius, check_step, need, np.zeros(W.shape, dtype=bool),
                 np.zeros((n, SKIP), dtype=np.int64))
    for _ in range(_MAX_ROUNDS):
        chain = _dp(W, straight, opp)
        todo = [p[:5] for p in chain if p[4] >= 0 and not legs.checked[p[:5]]]
        if not todo:
            break
        for (i, s, a, b, w) in todo:
            if not legs.checked[i, s, a, b, w]:
                legs.check(i, s, (a, b, w))
    else:
        log.warning("car path: stopped after %d rounds of checking; using checked pieces only", _MAX_ROUNDS)
        W[~legs.checked] = np.inf
        chain = _dp(W, straight, opp)
    return _assemble(area, cl, pts, heads, L, chain, surveillance, radius, step_m, check_step)


def _pieces(pts: np.ndarray, heads: np.ndarray, must: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Every Dubins piece the chain may use: ``W[i, s, a, b, w]``, the length of word w from (i, heading a)
    to (i + 1 + s, heading b) (inf where no piece is tried: a skip over a key point that ``must`` be
    visited, a piece looping more than twice around), and ``L[..., 3]`` its three parts' lengths."""
    n, k = heads.shape
    W = np.full((n, SKIP, k, k, 6), np.inf)
    L = np.full((n, SKIP, k, k, 6, 3), np.inf)
    for s in range(SKIP):
        i = np.arange(n - 1 - s)
        if not len(i):
            continue
        j = i + 1 + s
        ok = np.ones(len(i), dtype=bool)
        for m in range(1, s + 1):
            ok &= ~must[i + m]
        i, j = i[ok], j[ok]
        if not len(i):
            continue
        ii = np.repeat(i, k * k)
        jj = np.repeat(j, k * k)
        aa = np.tile(np.repeat(np.arange(k), k), len(i))
        bb = np.tile(np.tile(np.arange(k), k), len(i))
        start = np.stack([pts[ii, 0], pts[ii, 1], heads[ii, aa]], axis=1)
        goal = np.stack([pts[jj, 0], pts[jj, 1], heads[jj, bb]], axis=1)
        seg = dubins.solve(start, goal, radius)
        L[ii, s, aa, bb] = seg
        total = seg.sum(axis=2)
        # a piece that loops more than twice around is never worth checking
        direct = np.hypot(pts[jj, 0] - pts[ii, 0], pts[jj, 1] - pts[ii, 1])
        total[total > (direct + 4 * np.pi * radius)[:, None]] = np.inf
        W[ii, s, aa, bb] = total
    return W, L


@dataclass
class _Legs:
    """The pieces of every leg, checked as the chain asks for them: ``W`` (inf once a piece is found
    blocked or given up; longer where it passes closer than the clearance), which are ``checked``, and
    each leg's ``stage`` (how many batches it has had)."""

    area: Area
    cl: Clearance
    pts: np.ndarray
    heads: np.ndarray
    W: np.ndarray
    L: np.ndarray
    radius: float
    check_step: float
    need: np.ndarray  # the clearance (cells) each key point allows
    checked: np.ndarray
    stage: np.ndarray

    def check(self, i: int, s: int, chosen: tuple[int, int, int]) -> None:
        """Check the chosen piece of leg (i, s) and the leg's next cheapest unchecked ones, all at once."""
        W, checked, stage, pts, heads, cl = self.W, self.checked, self.stage, self.pts, self.heads, self.cl
        k = heads.shape[1]
        if stage[i, s] >= (2 if s > 0 else len(_BATCHES)):
            W[i, s][~checked[i, s]] = np.inf     # given up: a skip after two batches, a leg after all of them
            return
        size = _BATCHES[stage[i, s]]
        stage[i, s] += 1
        leg = np.where(checked[i, s], np.inf, W[i, s]).ravel()
        order = np.argsort(leg, kind="stable")[:size]
        flat = np.unique(np.concatenate([[np.ravel_multi_index(chosen, (k, k, 6))], order[np.isfinite(leg[order])]]))
        aa, bb, ww = np.unravel_index(flat, (k, k, 6))
        j = i + 1 + s
        starts = np.stack([np.full(len(aa), pts[i, 0]), np.full(len(aa), pts[i, 1]), heads[i, aa]], axis=1)
        xy, piece = dubins.sample_many(starts, ww, self.L[i, s, aa, bb, ww], self.radius, self.check_step)
        u, v = self.area.to_grid(xy[:, 0], xy[:, 1])
        uv = np.stack([u, v], axis=1)
        same = piece[1:] == piece[:-1]                         # chords within one piece
        hit = ~pairs_free(cl.blocked, uv[:-1][same], uv[1:][same])
        ok = np.ones(len(aa), dtype=bool)
        ok[piece[:-1][same][hit]] = False
        checked[i, s, aa, bb, ww] = True
        W[i, s, aa[~ok], bb[~ok], ww[~ok]] = np.inf
        want = min(self.need[i], self.need[j])
        if want > 0 and ok.any():
            sel = ok[piece]
            clear = np.full(len(aa), np.inf)
            np.minimum.at(clear, piece[sel], cl.points(uv[sel]))
            short = np.flatnonzero(ok & (clear < want - 1e-9))
            W[i, s, aa[short], bb[short], ww[short]] *= 1.5
            W[i, s, aa[short], bb[short], ww[short]] += 1.0


def _dp(W: np.ndarray, straight: np.ndarray, opp: np.ndarray | None) -> list[tuple[int, int, int, int, int, int]]:
    """The cheapest chain of pieces (i, s, a, b, w, d): from key point i (motion heading a) to i + 1 + s
    (heading b) by word w (-1: the undrivable straight leg), d = 1 driven backwards. ``opp`` (each
    heading's opposite) allows cusps at the key points; None: forward only."""
    n, _, k = W.shape[:3]
    dirs = 1 if opp is None else 2
    best = np.full((n, k, dirs), np.inf)
    back = np.full((n, k, dirs, 4), -1, dtype=np.int64)
    cusp = np.zeros((n, k, dirs), dtype=np.bool_)
    opp_ = np.zeros(k, dtype=np.int64) if opp is None else np.asarray(opp, dtype=np.int64)
    _dp_kernel(np.ascontiguousarray(W), np.ascontiguousarray(straight, dtype=float), opp_, opp is not None,
               REVERSE_FACTOR, CUSP_COST_M, _BREAK, best, back, cusp)
    b, d = np.unravel_index(int(np.argmin(best[n - 1])), best[n - 1].shape)
    b, d, j = int(b), int(d), n - 1
    out = []
    while j > 0:
        if cusp[j, b, d]:
            b, d = int(opp[b]), 1 - d
        i, s, a, w = (int(t) for t in back[j, b, d])
        out.append((i, s, a, b, w, d))
        j, b = i, a
    return out[::-1]


@kernel
def _dp_kernel(W, straight, opp, cusps, reverse_factor, cusp_cost, brk, best, back, cusp):
    """The programme of :func:`_dp` (``best``, ``back``, ``cusp`` filled in place): for each key point in
    turn, every piece into it from the SKIP before, in each direction (ties: the lowest a * 6 + w, then
    the earliest s), then the undrivable straight leg from the one before, then a cusp there."""
    n, skip, k = W.shape[0], W.shape[1], W.shape[2]
    dirs = best.shape[2]
    best[0, :, 0] = 0.0
    for j in range(1, n):
        for s in range(skip):
            i = j - 1 - s
            if i < 0:
                break
            for d in range(dirs):
                f = reverse_factor if d == 1 else 1.0
                for b in range(k):
                    lo, arg = np.inf, -1
                    for a in range(k):
                        base = best[i, a, d]
                        if base == np.inf:
                            continue
                        for w in range(6):
                            v = base + f * W[i, s, a, b, w]
                            if v < lo:
                                lo, arg = v, a * 6 + w
                    if lo < best[j, b, d]:
                        best[j, b, d] = lo
                        back[j, b, d, 0] = i
                        back[j, b, d, 1] = s
                        back[j, b, d, 2] = arg // 6
                        back[j, b, d, 3] = arg % 6
        for d in range(dirs):
            a = 0
            for t in range(1, k):
                if best[j - 1, t, d] < best[j - 1, a, d]:
                    a = t
            v = best[j - 1, a, d] + brk + straight[j - 1]
            for b in range(k):
                if v < best[j, b, d]:
                    best[j, b, d] = v
                    back[j, b, d, 0] = j - 1
                    back[j, b, d, 1] = 0
                    back[j, b, d, 2] = a
                    back[j, b, d, 3] = -1
        if cusps and j < n - 1:
            flipped = np.empty((k, dirs))
            for b in range(k):
                for d in range(dirs):
                    flipped[b, d] = best[j, opp[b], 1 - d] + cusp_cost
            for b in range(k):
                for d in range(dirs):
                    if flipped[b, d] < best[j, b, d]:
                        best[j, b, d] = flipped[b, d]
                        cusp[j, b, d] = True


@warmer
def _warm() -> None:
    """Compile (or load) the chain's programme with the argument types a car path passes, forward only
    and with cusps."""
    W = np.zeros((2, SKIP, 2, 2, 6))
    for opp in (None, np.array([1, 0])):
        _dp(W, np.zeros(1), opp)


def _drop_repeats(wps: np.ndarray, keep: np.ndarray, back: np.ndarray, fixed: set[int]) -> None:
    """Drop (in ``keep``) a waypoint at the same place as the kept one before it (a piece of no length:
    no heading, so no curvature either), the earlier of the two where the later is ``fixed`` (which
    then takes the earlier's direction, ``back``: the leg into the place is the earlier's)."""
    last = 0
    for i in range(1, len(wps)):
        if not keep[i]:
            continue
        if np.hypot(*(wps[i] - wps[last])) < 1e-9:
            if i in fixed and last not in fixed and last > 0:
                keep[last] = False
                back[i] = back[last]
            elif i not in fixed:
                keep[i] = False
                continue
        last = i


def _assemble(area, cl, pts, heads, L, chain, surveillance, radius: float, step_m: float,
              fine_step: float) -> CarPath:
    """Sample the chosen chain at ``step_m``; a piece whose chords would touch an obstacle is sampled finer."""
    out = [pts[0][None, :]]
    index = {0: 0}
    count = 1
    undrivable, backwards, keys = [], [], []
    for (i, s, a, b, w, d) in chain:
        j = i + 1 + s
        if w < 0:
            piece = pts[j][None, :]
            undrivable.append((count - 1, count))
            keys.append((i, j))
        else:
            start = (pts[i, 0], pts[i, 1], heads[i, a])
            full = dubins.sample(start, dubins.WORDS[w], L[i, s, a, b, w], radius, step_m)[:, :2]
            full[0], full[-1] = pts[i], pts[j]
            u, v = area.to_grid(full[:, 0], full[:, 1])
            if not chords_free(cl.blocked, np.stack([u, v], axis=1)).all():
                # the coarser chords graze an obstacle: use the very points the piece was checked on
                full, _ = dubins.sample_many(np.array([start]), np.array([w]), L[i, s, a, b, w][None, :], radius,
                                             fine_step)
                full[0], full[-1] = pts[i], pts[j]
            piece = full[1:]
        if d:
            backwards.extend(range(count, count + len(piece)))
        out.append(piece)
        count += len(piece)
        index[j] = count - 1
    wps = np.concatenate(out)
    marks = [index[i] for i in surveillance]
    # Points inside straight stretches add nothing for the autopilot: keep the stretch's ends only.
    keep = np.ones(len(wps), dtype=bool)
    if len(wps) > 2:
        d = np.diff(wps, axis=0)
        cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
        dot = (d[:-1] * d[1:]).sum(axis=1)
        straight = (np.abs(cross) <= 1e-9 * np.hypot(*d[:-1].T) * np.hypot(*d[1:].T)) & (dot > 0)
        keep[1:-1] = ~straight
    keep[marks] = True
    for a, b in undrivable:
        keep[[a, b]] = True
    back = np.zeros(len(wps), dtype=bool)
    back[backwards] = True
    keep[:-1] |= back[:-1] != back[1:]      # every change of direction (a cusp) stays a waypoint
    _drop_repeats(wps, keep, back, set(marks) | {i for leg in undrivable for i in leg})
    new = np.cumsum(keep) - 1
    return CarPath(wps[keep], tuple(int(new[m]) for m in marks),
                   tuple((int(new[a]), int(new[b])) for a, b in undrivable),
                   tuple(int(i) for i in np.flatnonzero(back[keep])), tuple(keys))
