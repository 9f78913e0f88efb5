"""Tabu search over route assignments with exact route-graph deltas (the method tabu, not the default views).

Beyond the paper's pairwise interchange, three moves, each a small value
behind the :class:`Move` protocol and costed exactly by splicing the route
graph's DP vectors:

- :class:`Relocate`: a set into another route, next to one of its nearest
  sets or at the route's end;
- :class:`Exchange`: two sets (nearest neighbours) trade routes;
- :class:`Reverse` (2-opt): the stretch of a route between two nearest
  neighbours is reversed so that they become adjacent.

With alpha >= 0.5 the moves start from the sets of the longest route. A set
that left route vi may not return to vi for a random tenure, a reversed pair
may not be reversed again; one aspiration check lets a tabu move through
when it beats the best plan. After a long stretch without a new best, the
search restarts from the best with a perturbation.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable, Hashable, Iterator, Protocol

import numpy as np

from mtusp.objective import SearchResult, objective
from mtusp.routes import RouteGraph, RouteState
from mtusp.stop import StoppingCriterion

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class TabuConfig:
    """Settings of :func:`tabu_search` (the defaults are those the benchmarks use)."""

    focus: int = 16  # sets whose moves are tried each iteration
    tenure: tuple[int, int] = (5, 20)  # a tabu attribute lasts a random number of iterations in this range
    restart_after: int = 150  # iterations without a new best before a perturbed restart
    max_reversal: int = 40  # longest stretch a 2-opt move reverses

    def __post_init__(self) -> None:
        if self.focus < 1:
            raise ValueError(f"focus = {self.focus} must be at least 1")
        if not 0 <= self.tenure[0] <= self.tenure[1]:
            raise ValueError(f"tenure = {self.tenure} must be a range 0 <= low <= high")
        if self.restart_after < 1:
            raise ValueError(f"restart_after = {self.restart_after} must be at least 1")


class Solution:
    """The search's working state: one route per vehicle, and where each set stands."""

    def __init__(self, rg: RouteGraph, states: list[RouteState]) -> None:
        self.rg = rg
        self.reset(states)

    def reset(self, states: list[RouteState]) -> None:
        self.states = list(states)
        self.where: dict[int, int] = {}  # set -> route index
        self.pos: dict[int, int] = {}  # set -> 1-based position in its route
        for vi in range(len(self.states)):
            self.index(vi)

    def index(self, vi: int) -> None:
        for k, x in enumerate(self.states[vi].seq):
            self.where[x] = vi
            self.pos[x] = k + 1

    def rebuild(self, vi: int, seq: list[int]) -> None:
        """Route vi becomes ``seq`` (its DP vectors recomputed, its sets re-indexed)."""
        self.states[vi] = self.rg.build(vi, seq)
        self.index(vi)

    @property
    def costs(self) -> list[float]:
        return [st.cost for st in self.states]

    def routes(self) -> list[list[int]]:
        return [list(st.seq) for st in self.states]


# Tabu attributes: a move is tabu while one of its attributes is.
@dataclass(frozen=True)
class Placement:
    """Set ``x`` in route ``vi``."""

    x: int
    vi: int


@dataclass(frozen=True)
class ReversedPair:
    """The stretch between sets ``lo`` and ``hi`` reversed."""

    lo: int
    hi: int


class Move(Protocol):
    """A candidate change of the solution, with the exact new length of each route it changes."""

    @property
    def changes(self) -> tuple[tuple[int, float], ...]:
        """(route index, its new length in metres) for each changed route."""
        ...

    def tabu_attributes(self) -> tuple[Hashable, ...]:
        """The move is tabu while any of these is."""
        ...

    def apply(self, sol: Solution) -> tuple[Hashable, ...]:
        """Make the move; returns the attributes that become tabu."""
        ...


@dataclass(frozen=True)
class Relocate:
    """Set ``x`` leaves route ``src`` and enters route ``dst`` before position ``pos`` (1-based)."""

    x: int
    src: int
    dst: int
    pos: int
    changes: tuple[tuple[int, float], ...]

    def tabu_attributes(self) -> tuple[Hashable, ...]:
        return (Placement(self.x, self.dst),)

    def apply(self, sol: Solution) -> tuple[Hashable, ...]:
        seq_src = list(sol.states[self.src].seq)
        seq_src.remove(self.x)
        seq_dst = list(sol.states[self.dst].seq)
        seq_dst.insert(self.pos - 1, self.x)
        sol.states[self.src] = sol.rg.build(self.src, seq_src)
        sol.states[self.dst] = sol.rg.build(self.dst, seq_dst)
        sol.index(self.src)
        sol.index(self.dst)
        return (Placement(self.x, self.src),)


@dataclass(frozen=True)
class Exchange:
    """Set ``x`` (in route ``vx``) and set ``y`` (in route ``vy``) trade places."""

    x: int
    y: int
    vx: int
    vy: int
    changes: tuple[tuple[int, float], ...]

    def tabu_attributes(self) -> tuple[Hashable, ...]:
        return (Placement(self.x, self.vy), Placement(self.y, self.vx))

    def apply(self, sol: Solution) -> tuple[Hashable, ...]:
        seq_x = [self.y if s == self.x else s for s in sol.states[self.vx].seq]
        seq_y = [self.x if s == self.y else s for s in sol.states[self.vy].seq]
        sol.states[self.vx] = sol.rg.build(self.vx, seq_x)
        sol.states[self.vy] = sol.rg.build(self.vy, seq_y)
        sol.index(self.vx)
        sol.index(self.vy)
        return (Placement(self.x, self.vx), Placement(self.y, self.vy))


@dataclass(frozen=True)
class Reverse:
    """Route ``vi``'s positions a..b-1 (1-based) reversed, which makes sets ``x`` and ``y`` adjacent (2-opt)."""

    x: int
    y: int
    vi: int
    a: int
    b: int
    changes: tuple[tuple[int, float], ...]

    def tabu_attributes(self) -> tuple[Hashable, ...]:
        return (ReversedPair(min(self.x, self.y), max(self.x, self.y)),)

    def apply(self, sol: Solution) -> tuple[Hashable, ...]:
        seq = list(sol.states[self.vi].seq)
        seq[self.a - 1:self.b - 1] = seq[self.a - 1:self.b - 1][::-1]
        sol.rebuild(self.vi, seq)
        return self.tabu_attributes()


def exchange(sol: Solution, x: int, y: int) -> Iterator[Exchange]:
    """Exchanging x with its neighbour y, when they are in different routes."""
    vx, vy = sol.where[x], sol.where.get(y)
    if vy is None or vy == vx:
        return
    cx = sol.rg.splice(sol.states[vx], sol.pos[x], sol.pos[x] + 1, [y])
    cy = sol.rg.splice(sol.states[vy], sol.pos[y], sol.pos[y] + 1, [x])
    yield Exchange(x, y, vx, vy, ((vx, cx), (vy, cy)))


def reverse(sol: Solution, x: int, y: int, max_reversal: int) -> Iterator[Reverse]:
    """Reversing the stretch between x and its neighbour y, when they are in the same route, not adjacent."""
    vi = sol.where[x]
    if sol.where.get(y) != vi:
        return
    i, j = sol.pos[x], sol.pos[y]
    if j > i + 1 and j - i <= max_reversal:
        a, b = i + 1, j + 1
    elif j < i - 1 and i - j <= max_reversal:
        a, b = j, i
    else:
        return
    route = sol.states[vi]
    c = sol.rg.splice(route, a, b, route.seq[a - 1:b - 1][::-1])
    yield Reverse(x, y, vi, a, b, ((vi, c),))


def relocations(sol: Solution, x: int, near: np.ndarray, close: np.ndarray | None) -> Iterator[Relocate]:
    """Moving x to the end of every other route (if close enough) or next to one of its nearest sets there."""
    src = sol.where[x]
    i = sol.pos[x]
    removed = sol.rg.splice(sol.states[src], i, i + 1, [])
    targets: set[tuple[int, int]] = set()  # (route, position); a set, so a position is tried once
    for dst, st in enumerate(sol.states):
        if dst != src and (not st.seq or close is None or close[x, st.seq[-1]]):
            targets.add((dst, len(st.seq) + 1))
    for y in near[x]:
        dst = sol.where.get(int(y))
        if dst is not None and dst != src:
            j = sol.pos[int(y)]
            targets.add((dst, j))
            targets.add((dst, j + 1))
    for dst, p in targets:
        c = sol.rg.splice(sol.states[dst], p, p, [x])
        yield Relocate(x, src, dst, p, ((src, removed), (dst, c)))


def neighbourhood(sol: Solution, x: int, near: np.ndarray, close: np.ndarray | None,
                  config: TabuConfig) -> Iterator[Move]:
    """Every move tried from set x: for each nearest neighbour an exchange or a 2-opt, then the relocations."""
    for y in near[x]:
        y = int(y)
        yield from exchange(sol, x, y)
        yield from reverse(sol, x, y, config.max_reversal)
    yield from relocations(sol, x, near, close)


def is_admissible(move: Move, key: tuple[float, float], best_key: tuple[float, float], tabu: dict[Hashable, int],
                  it: int) -> bool:
    """The one aspiration check: a tabu move is allowed only when it beats the best plan."""
    is_tabu = any(tabu.get(attr, 0) > it for attr in move.tabu_attributes())
    return not is_tabu or key < best_key


def _picks(sol: Solution, all_sets: np.ndarray, alpha: float, focus: int, rng: np.random.Generator) -> list[int]:
    """The sets whose moves are tried this iteration (from the longest route first when time matters)."""
    if alpha >= 0.5:
        pool = sol.states[int(np.argmax(sol.costs))].seq
        picks = list(rng.choice(pool, size=min(focus, len(pool)), replace=False)) if pool else []
        picks += list(rng.choice(all_sets, size=min(3, len(all_sets)), replace=False))
    else:
        picks = list(rng.choice(all_sets, size=min(focus, len(all_sets)), replace=False))
    return list(dict.fromkeys(int(p) for p in picks))


def best_move(sol: Solution, picks: list[int], near: np.ndarray, close: np.ndarray | None, alpha: float,
              best_key: tuple[float, float], tabu: dict[Hashable, int], it: int,
              config: TabuConfig) -> Move | None:
    """The admissible move with the least objective key (the first one found among equals)."""
    costs = sol.costs
    chosen, chosen_key = None, None
    for x in picks:
        for move in neighbourhood(sol, x, near, close, config):
            trial = costs.copy()
            for vi, c in move.changes:
                trial[vi] = c
            key = objective(trial, alpha)
            if not math.isfinite(key[0]):
                continue  # a vehicle that cannot reach the set
            if not is_admissible(move, key, best_key, tabu, it):
                continue
            if chosen_key is None or key < chosen_key:
                chosen_key, chosen = key, move
    return chosen


def tabu_search(rg: RouteGraph, states: list[RouteState], *, alpha: float, near: np.ndarray,
                rng: np.random.Generator, stop: StoppingCriterion, config: TabuConfig = TabuConfig(),
                on_best: Callable[[int, float], None] | None = None,
                close: np.ndarray | None = None) -> SearchResult:
    """Improve ``states`` until ``stop(iteration)``; returns the best routes found.

    ``near[x]`` are set x's nearest sets (the neighbours moves pair it with);
    ``close[x, y]`` says whether the distance between two sets is known
    cheaply (route ends far from x are then not tried); ``on_best(iteration,
    objective)`` is called on each new best.
    """
    sol = Solution(rg, states)
    all_sets = np.array(sorted(sol.where), dtype=np.int64)
    best_key = objective(sol.costs, alpha)
    best_routes = sol.routes()
    tabu: dict[Hashable, int] = {}
    it = 0
    improvements = 0
    since_best = 0
    if len(all_sets) == 0:
        return SearchResult(tuple(tuple(r) for r in best_routes), tuple(sol.costs), best_key[0], 0,
                            rg.evaluations, 0)

    while not stop(it):
        it += 1
        picks = _picks(sol, all_sets, alpha, config.focus, rng)
        move = best_move(sol, picks, near, close, alpha, best_key, tabu, it, config)
        if move is None:
            since_best = config.restart_after  # everything tabu: perturb
        else:
            tenure = int(rng.integers(config.tenure[0], config.tenure[1] + 1))
            for attr in move.apply(sol):
                tabu[attr] = it + tenure
            key = objective(sol.costs, alpha)
            if key < best_key:
                best_key = key
                best_routes = sol.routes()
                improvements += 1
                since_best = 0
                if on_best is not None:
                    on_best(it, best_key[0])
            else:
                since_best += 1
        if since_best >= config.restart_after:
            sol.reset(perturb(rg, best_routes, rng))
            tabu.clear()
            since_best = 0
    costs = [rg.cost(vi, r) for vi, r in enumerate(best_routes)]
    return SearchResult(tuple(tuple(r) for r in best_routes), tuple(costs), objective(costs, alpha)[0], it,
                        rg.evaluations, improvements)


def perturb(rg: RouteGraph, routes: list[list[int]], rng: np.random.Generator) -> list[RouteState]:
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
        vi = int(rng.integers(len(routes)))
        routes[vi].insert(int(rng.integers(len(routes[vi]) + 1)), x)
    return [rg.build(vi, r) for vi, r in enumerate(routes)]
