"""Dubins paths: the shortest forward-only paths of bounded curvature between two poses.

The six words (LSL, RSR, LSR, RSL, RLR, LRL) in closed form (Shkel and Lumelsky,
"Classification of the Dubins set", 2001), vectorised over many pose pairs. A pose
is (x, y, heading) in the map frame (metres, radians counter-clockwise from east).
Every solution is integrated back and kept only if it lands on the goal pose, so a
word that does not apply comes out as infinitely long rather than wrong.
"""

from __future__ import annotations

import math

import numpy as np

from mtusp.jit import kernel, warmer

WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_TURN = {"L": 1.0, "R": -1.0, "S": 0.0}
_TWO_PI = 2.0 * np.pi


def _mod(x):
    return np.mod(x, _TWO_PI)


def _step(x, y, th, kind: float, length):
    """Pose after driving ``length`` (in turning radii) on a segment of ``kind`` (+1 L, -1 R, 0 S)."""
    if kind == 0.0:
        return x + length * np.cos(th), y + length * np.sin(th), th
    s = kind
    return (x + s * (np.sin(th + s * length) - np.sin(th)), y - s * (np.cos(th + s * length) - np.cos(th)),
            th + s * length)


def solve(start: np.ndarray, goal: np.ndarray, radius: float) -> np.ndarray:
    """Segment lengths (N, 6, 3) in metres for each word; ``inf`` where a word has no solution.

    ``start`` and ``goal`` are (N, 3) arrays of poses.
    """
    start = np.atleast_2d(np.asarray(start, dtype=float))
    goal = np.atleast_2d(np.asarray(goal, dtype=float))
    dx, dy = goal[:, 0] - start[:, 0], goal[:, 1] - start[:, 1]
    d = np.hypot(dx, dy) / radius
    theta = np.arctan2(dy, dx)
    out = _words(d, _mod(start[:, 2] - theta), _mod(goal[:, 2] - theta))
    out = np.where(np.isfinite(out).all(axis=2, keepdims=True), out, np.inf)
    _drop_misses(out, start, goal, radius)
    return out * radius


def _words(d: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Each word's three segment lengths (N, 6, 3) in turning radii, by the closed forms, for the
    normalised problem: distance ``d`` (radii), headings ``a``, ``b`` relative to the line between."""
    sa, sb, ca, cb, cab = np.sin(a), np.sin(b), np.cos(a), np.cos(b), np.cos(a - b)
    out = np.full((len(d), 6, 3), np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        # LSL
        p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
        t1 = np.arctan2(cb - ca, d + sa - sb)
        out[:, 0] = np.stack([_mod(-a + t1), np.sqrt(p2), _mod(b - t1)], axis=1)
        out[p2 < 0, 0] = np.inf
        # RSR
        p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
        t1 = np.arctan2(ca - cb, d - sa + sb)
        out[:, 1] = np.stack([_mod(a - t1), np.sqrt(p2), _mod(-b + t1)], axis=1)
        out[p2 < 0, 1] = np.inf
        # LSR
        p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
        p = np.sqrt(p2)
        t2 = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        out[:, 2] = np.stack([_mod(-a + t2), p, _mod(-b + t2)], axis=1)
        out[p2 < 0, 2] = np.inf
        # RSL
        p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
        p = np.sqrt(p2)
        t2 = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        out[:, 3] = np.stack([_mod(a - t2), p, _mod(b - t2)], axis=1)
        out[p2 < 0, 3] = np.inf
        # RLR
        tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
        p = _mod(_TWO_PI - np.arccos(tmp))
        t = _mod(a - np.arctan2(ca - cb, d - sa + sb) + p / 2)
        out[:, 4] = np.stack([t, p, _mod(a - b - t + p)], axis=1)
        out[np.abs(tmp) > 1, 4] = np.inf
        # LRL
        tmp = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
        p = _mod(_TWO_PI - np.arccos(tmp))
        t = _mod(-a - np.arctan2(ca - cb, d + sa - sb) + p / 2)
        out[:, 5] = np.stack([t, p, _mod(b - a - t + p)], axis=1)
        out[np.abs(tmp) > 1, 5] = np.inf
    return out


def _drop_misses(out: np.ndarray, start: np.ndarray, goal: np.ndarray, radius: float) -> None:
    """Integrate each solution (``out``, in radii) back and set inf where it misses the goal."""
    for w, word in enumerate(WORDS):
        ok = np.isfinite(out[:, w, 0])
        if not ok.any():
            continue
        x, y, th = np.zeros(ok.sum()), np.zeros(ok.sum()), start[ok, 2].copy()
        for k, ch in enumerate(word):
            x, y, th = _step(x, y, th, _TURN[ch], out[ok, w, k])
        ex = start[ok, 0] + radius * x - goal[ok, 0]
        ey = start[ok, 1] + radius * y - goal[ok, 1]
        eth = np.angle(np.exp(1j * (th - goal[ok, 2])))
        bad = (np.hypot(ex, ey) > 1e-6 * max(radius, 1.0)) | (np.abs(eth) > 1e-6)
        idx = np.flatnonzero(ok)[bad]
        out[idx, w] = np.inf


def sample(start, word: str, lengths_m, radius: float, step_m: float) -> np.ndarray:
    """Points (n, 3) along one Dubins path at arc-length steps of at most ``step_m``, both ends included.

    The steps are equal along the whole path, so consecutive chords differ little in length.
    """
    lengths = np.asarray(lengths_m, dtype=float) / radius
    total = float(lengths.sum())
    n = max(1, int(np.ceil(total * radius / step_m - 1e-9)))
    s = np.linspace(0.0, total, n + 1)
    x0, y0, th0 = (float(t) for t in start)
    xs, ys, ths = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    bx, by, bth, acc = 0.0, 0.0, th0, 0.0
    for k, ch in enumerate(word):
        seg = lengths[k]
        sel = (s >= acc - 1e-12) & (s <= acc + seg + 1e-12) if k < 2 else (s >= acc - 1e-12)
        px, py, pth = _step(bx, by, bth, _TURN[ch], s[sel] - acc)
        xs[sel], ys[sel], ths[sel] = px, py, pth
        bx, by, bth = _step(bx, by, bth, _TURN[ch], seg)
        acc += seg
    return np.stack([x0 + radius * xs, y0 + radius * ys, ths], axis=1)


_KINDS = np.array([[_TURN[ch] for ch in word] for word in WORDS])


def sample_many(start: np.ndarray, words: np.ndarray, lengths_m: np.ndarray, radius: float, step_m: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Points along N Dubins paths, every ``step_m`` of arc and each path's end: (points (P, 2), piece (P,)).

    ``start`` (N, 3) poses, ``words`` (N,) indices into :data:`WORDS`, ``lengths_m`` (N, 3).
    ``piece[p]`` is the path point p lies on; a path's points are consecutive, in order.
    """
    start = np.ascontiguousarray(np.asarray(start, dtype=float).reshape(-1, 3))
    lengths = np.ascontiguousarray(np.asarray(lengths_m, dtype=float).reshape(-1, 3) / radius)
    kinds = np.ascontiguousarray(_KINDS[np.asarray(words, dtype=np.int64)])
    total = lengths.sum(axis=1)
    counts = np.ceil(total * radius / step_m - 1e-9).astype(np.int64) + 1
    piece = np.repeat(np.arange(len(start)), counts)
    out = np.empty((len(piece), 2))
    _sample_kernel(start, kinds, lengths, counts, float(radius), float(step_m / radius), out)
    return out, piece


@kernel
def _sample_kernel(start, kinds, lengths, counts, radius, step, out):
    """Fill ``out`` with ``counts[n]`` points of path n at arc steps ``step`` (in radii), the last at its end."""
    p = 0
    for n in range(len(start)):
        total = lengths[n, 0] + lengths[n, 1] + lengths[n, 2]
        for q in range(counts[n]):
            s = min(q * step, total)
            x, y, th = 0.0, 0.0, start[n, 2]
            acc = 0.0
            for k in range(3):
                seg = min(max(s - acc, 0.0), lengths[n, k])
                kind = kinds[n, k]
                if kind == 0.0:
                    x += seg * math.cos(th)
                    y += seg * math.sin(th)
                else:
                    x += kind * (math.sin(th + kind * seg) - math.sin(th))
                    y -= kind * (math.cos(th + kind * seg) - math.cos(th))
                    th += kind * seg
                acc += lengths[n, k]
                if s <= acc:
                    break
            out[p, 0] = start[n, 0] + radius * x
            out[p, 1] = start[n, 1] + radius * y
            p += 1


@warmer
def _warm() -> None:
    """Compile (or load) the sampling with the argument types a car path passes."""
    sample_many(np.zeros((1, 3)), np.zeros(1, dtype=np.int64), np.array([[0.5, 1.0, 0.5]]), 1.0, 0.5)
