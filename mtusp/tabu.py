"""Tabu search over route assignments with exact route-graph deltas (the default method).

Beyond the paper's pairwise interchange: relocating a set into another route
next to one of its nearest sets, exchanging two sets between routes, and
reversing a stretch of a route (2-opt), each evaluated exactly by splicing
the route graph's DP vectors. With alpha >= 0.5 the moves start from the sets
of the longest route. A set that left route v may not return to v for a
random tenure (aspiration: unless that beats the best plan); after a long
stretch without a new best, the search restarts from the best with a
perturbation.
"""

from __future__ import annotations

import logging
import math
from typing import Callable

import numpy as np

from mtusp.routes import RouteGraph, RouteState
from mtusp.search import SearchResult, objective

log = logging.getLogger(__name__)

MAX_REVERSAL = 40


def tabu_search(rg: RouteGraph, states: list[RouteState], alpha: float, near: np.ndarray,
                rng: np.random.Generator, stop: Callable[[int], bool], *, focus: int = 16,
                tenure: tuple[int, int] = (5, 20), restart_after: int = 150,
                on_best: Callable[[int, float], None] | None = None,
                close: np.ndarray | None = None) -> SearchResult:
    n = len(states)
    where: dict[int, int] = {}
    pos: dict[int, int] = {}

    def index(v: int) -> None:
        for k, x in enumerate(states[v].seq):
            where[x] = v
            pos[x] = k + 1

    for v in range(n):
        index(v)
    all_sets = np.array(sorted(where), dtype=np.int64)
    costs = [st.cost for st in states]
    best_key = objective(costs, alpha)
    best_routes = [list(st.seq) for st in states]
    tabu: dict[tuple, int] = {}
    it = 0
    improvements = 0
    since_best = 0
    if len(all_sets) == 0:
        return SearchResult(tuple(tuple(r) for r in best_routes), tuple(costs), best_key[0], 0, rg.evaluations, 0)

    while not stop(it):
        it += 1
        costs = [st.cost for st in states]
        if alpha >= 0.5:
            crit = int(np.argmax(costs))
            pool = states[crit].seq
            picks = list(rng.choice(pool, size=min(focus, len(pool)), replace=False)) if pool else []
            picks += list(rng.choice(all_sets, size=min(3, len(all_sets)), replace=False))
        else:
            picks = list(rng.choice(all_sets, size=min(focus, len(all_sets)), replace=False))
        best_move = None
        best_move_key = None
        for x in dict.fromkeys(int(p) for p in picks):
            va = where[x]
            A = states[va]
            i = pos[x]
            rem = rg.splice(A, i, i + 1, [])
            targets: set[tuple[int, int]] = set()
            for vb in range(n):
                seq_b = states[vb].seq
                if vb != va and (not seq_b or close is None or close[x, seq_b[-1]]):
                    targets.add((vb, len(seq_b) + 1))
            for y in near[x]:
                y = int(y)
                vb = where.get(y)
                if vb is None:
                    continue
                j = pos[y]
                if vb != va:
                    targets.add((vb, j))
                    targets.add((vb, j + 1))
                    # exchange x and y
                    ca = rg.splice(A, i, i + 1, [y])
                    cb = rg.splice(states[vb], j, j + 1, [x])
                    trial = costs.copy()
                    trial[va], trial[vb] = ca, cb
                    key = objective(trial, alpha)
                    if not math.isfinite(key[0]):
                        continue  # a vehicle that cannot reach the set
                    if (tabu.get((x, vb), 0) > it or tabu.get((y, va), 0) > it) and not key < best_key:
                        continue
                    if best_move_key is None or key < best_move_key:
                        best_move_key, best_move = key, ("swap", x, y, va, vb, ca, cb)
                else:
                    # reverse the stretch between x and y so that they become neighbours
                    if j > i + 1 and j - i <= MAX_REVERSAL:
                        a, b = i + 1, j + 1
                    elif j < i - 1 and i - j <= MAX_REVERSAL:
                        a, b = j, i
                    else:
                        continue
                    chain = A.seq[a - 1:b - 1][::-1]
                    c = rg.splice(A, a, b, chain)
                    trial = costs.copy()
                    trial[va] = c
                    key = objective(trial, alpha)
                    if not math.isfinite(key[0]):
                        continue  # a vehicle that cannot reach the set
                    tkey = ("rev", min(x, y), max(x, y))
                    if tabu.get(tkey, 0) > it and not key < best_key:
                        continue
                    if best_move_key is None or key < best_move_key:
                        best_move_key, best_move = key, ("rev", x, y, va, a, b, c)
            for vb, p in targets:
                cb = rg.splice(states[vb], p, p, [x])
                trial = costs.copy()
                trial[va], trial[vb] = rem, cb
                key = objective(trial, alpha)
                if not math.isfinite(key[0]):
                    continue
                if tabu.get((x, vb), 0) > it and not key < best_key:
                    continue
                if best_move_key is None or key < best_move_key:
                    best_move_key, best_move = key, ("move", x, va, vb, p, rem, cb)
        if best_move is None:
            since_best = restart_after  # everything tabu: perturb
        else:
            kind = best_move[0]
            t = int(rng.integers(tenure[0], tenure[1] + 1))
            if kind == "move":
                _, x, va, vb, p, _, _ = best_move
                seq_a = list(states[va].seq)
                seq_a.remove(x)
                seq_b = list(states[vb].seq)
                seq_b.insert(p - 1, x)
                states[va] = rg.build(va, seq_a)
                states[vb] = rg.build(vb, seq_b)
                tabu[(x, va)] = it + t
                index(va)
                index(vb)
            elif kind == "swap":
                _, x, y, va, vb, _, _ = best_move
                seq_a = [y if s == x else s for s in states[va].seq]
                seq_b = [x if s == y else s for s in states[vb].seq]
                states[va] = rg.build(va, seq_a)
                states[vb] = rg.build(vb, seq_b)
                tabu[(x, va)] = it + t
                tabu[(y, vb)] = it + t
                index(va)
                index(vb)
            else:
                _, x, y, va, a, b, _ = best_move
                seq = list(states[va].seq)
                seq[a - 1:b - 1] = seq[a - 1:b - 1][::-1]
                states[va] = rg.build(va, seq)
                tabu[("rev", min(x, y), max(x, y))] = it + t
                index(va)
            key = objective([st.cost for st in states], alpha)
            if key < best_key:
                best_key = key
                best_routes = [list(st.seq) for st in states]
                improvements += 1
                since_best = 0
                if on_best is not None:
                    on_best(it, best_key[0])
            else:
                since_best += 1
        if since_best >= restart_after:
            states = _perturb(rg, best_routes, rng)
            where.clear()
            pos.clear()
            for v in range(n):
                index(v)
            tabu.clear()
            since_best = 0
    costs = [rg.cost(v, r) for v, r in enumerate(best_routes)]
    return SearchResult(tuple(tuple(r) for r in best_routes), tuple(costs), objective(costs, alpha)[0], it,
                        rg.evaluations, improvements)


def _perturb(rg: RouteGraph, routes: list[list[int]], rng: np.random.Generator) -> list[RouteState]:
    """The best routes with a few random sets moved to random places."""
    routes = [list(r) for r in routes]
    sets = [x for r in routes for x in r]
    k = max(1, min(len(sets) // 20, 8))
    for x in rng.choice(sets, size=min(k, len(sets)), replace=False):
        x = int(x)
        for r in routes:
            if x in r:
                r.remove(x)
                break
        v = int(rng.integers(len(routes)))
        routes[v].insert(int(rng.integers(len(routes[v]) + 1)), x)
    return [rg.build(v, r) for v, r in enumerate(routes)]
