"""The paper's Tabu search (Section 4.2), kept selectable as ``--method paper``.

The solution is a permutation of the M set ids and N vehicle ids
(vehicle vi is id M + vi); the sets after a vehicle id, up to the next
vehicle id, are that vehicle's route, in order (the sequence is read
cyclically, so sets before the first vehicle id belong to the last one).
The neighbourhood is the pairwise interchange of two components; a pair
once interchanged is tabu for ``tenure`` iterations unless the result beats
the best (aspiration). Each route is costed by the exact route-graph DP.
The full neighbourhood has (M + N)^2 / 2 members, so each iteration
examines a random sample of ``sample`` of them (a candidate list).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from mtusp.objective import SearchResult, objective
from mtusp.routes import RouteGraph
from mtusp.stop import StoppingCriterion

log = logging.getLogger(__name__)


def decode(perm: list[int], m: int, n: int) -> list[list[int]]:
    """Routes (one list of set ids per vehicle) from a permutation of M + N ids."""
    routes: list[list[int]] = [[] for _ in range(n)]
    first = next(k for k, x in enumerate(perm) if x >= m)
    size = len(perm)
    current = perm[first] - m
    for step in range(1, size + 1):
        x = perm[(first + step) % size]
        if x >= m:
            current = x - m
        else:
            routes[current].append(x)
    return routes


def encode(routes: list[list[int]], m: int) -> list[int]:
    perm: list[int] = []
    for vi, r in enumerate(routes):
        perm.append(m + vi)
        perm.extend(r)
    return perm


@dataclass(frozen=True, kw_only=True)
class PaperConfig:
    """Settings of :func:`paper_tabu`."""

    sample: int = 64  # interchanges examined per iteration (a candidate list)
    tenure: int = 10  # iterations an interchanged pair stays tabu

    def __post_init__(self) -> None:
        if self.sample < 1:
            raise ValueError(f"sample = {self.sample} must be at least 1")
        if self.tenure < 0:
            raise ValueError(f"tenure = {self.tenure} must not be negative")


@dataclass(frozen=True)
class Interchange:
    """Swapping the components at positions p and q of the permutation; ``pair`` is its tabu attribute."""

    p: int
    q: int
    pair: tuple[int, int]


def paper_tabu(rg: RouteGraph, routes: list[list[int]], *, alpha: float, rng: np.random.Generator,
               stop: StoppingCriterion, config: PaperConfig = PaperConfig(),
               on_best: Callable[[int, float], None] | None = None) -> SearchResult:
    """The paper's search from ``routes`` (one list of set ids per vehicle) until ``stop(iteration)``."""
    n = len(routes)
    m = len(rg.set_nodes)
    sample, tenure = config.sample, config.tenure
    cache: dict[tuple[int, tuple[int, ...]], float] = {}

    def cost(vi: int, seq: list[int]) -> float:
        key = (vi, tuple(seq))
        c = cache.get(key)
        if c is None:
            if len(cache) > 200_000:
                cache.clear()
            c = cache[key] = rg.cost(vi, seq)
        return c

    perm = encode(routes, m)
    cur_routes = decode(perm, m, n)
    cur_costs = [cost(vi, r) for vi, r in enumerate(cur_routes)]
    best_key = objective(cur_costs, alpha)
    best_routes = [list(r) for r in cur_routes]
    tabu: dict[tuple[int, int], int] = {}
    size = len(perm)
    it = 0
    improvements = 0
    while not stop(it) and size > 1:
        it += 1
        best_move = None
        for _ in range(sample):
            p, q = (int(t) for t in rng.choice(size, size=2, replace=False))
            a, b = perm[p], perm[q]
            pair = (min(a, b), max(a, b))
            trial = perm.copy()
            trial[p], trial[q] = b, a
            routes_t = decode(trial, m, n)
            costs_t = [cur_costs[vi] if routes_t[vi] == cur_routes[vi] else cost(vi, routes_t[vi]) for vi in range(n)]
            key = objective(costs_t, alpha)
            if not math.isfinite(key[0]):
                continue  # a vehicle that cannot reach a set
            if tabu.get(pair, 0) > it and not key < best_key:
                continue
            if best_move is None or key < best_move[0]:
                best_move = (key, Interchange(p, q, pair), routes_t, costs_t)
        if best_move is None:
            continue
        key, move, cur_routes, cur_costs = best_move
        perm[move.p], perm[move.q] = perm[move.q], perm[move.p]
        tabu[move.pair] = it + tenure
        if key < best_key:
            best_key = key
            best_routes = [list(r) for r in cur_routes]
            improvements += 1
            if on_best is not None:
                on_best(it, best_key[0])
    costs = [rg.cost(vi, r) for vi, r in enumerate(best_routes)]
    return SearchResult(tuple(tuple(r) for r in best_routes), tuple(costs), objective(costs, alpha)[0], it,
                        rg.evaluations, improvements)
