"""Coverage-aware search over viewpoints and routes (the default method).

The solution is a route of candidate viewpoints per vehicle (the state:
:mod:`mtusp.viewstate`). The local search (:mod:`mtusp.viewlocal`) applies
improving moves until none is left. Around it runs a large-neighbourhood
search: remove the viewpoints nearest a random viewpoint of the longest
route, repair the lost coverage
greedily (the candidate of least detour per newly seen cell, makespan
penalised), search locally again; keep the best. The first plan is the same
repair from empty routes: a greedy set cover weighted by detour.

The repair's insertion is compiled (:mod:`mtusp.repairkernels`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from mtusp import repairkernels
from mtusp.stop import StoppingCriterion
from mtusp.viewlocal import LocalSearch
from mtusp.viewstate import State, ViewProblem, better

_NO_RAND = np.zeros((0, 0))  # the repair's noise when it has none


@dataclass(frozen=True, kw_only=True)
class SearchConfig:
    """Settings of :func:`search` (the defaults are those the benchmarks use)."""

    destroy: tuple[int, int] = (2, 8)  # viewpoints removed per large-neighbourhood step (range)
    restart_after: int = 60  # steps without a new best before going back to the best
    accept_worse: float = 0.003  # a step may worsen the current makespan by this share
    rounds: int = 4  # local-search rounds after each large-neighbourhood step
    kick_every: int = 2  # every k-th restart from the best is a kick: a large share of it removed, repaired
    kick_share: tuple[float, float] = (0.2, 0.4)  # share of the viewpoints a kick removes (range)

    def __post_init__(self) -> None:
        if not 1 <= self.destroy[0] <= self.destroy[1]:
            raise ValueError(f"destroy = {self.destroy} must be a range 1 <= low <= high")
        if self.restart_after < 1:
            raise ValueError(f"restart_after = {self.restart_after} must be at least 1")
        if self.kick_every < 0 or not 0 < self.kick_share[0] <= self.kick_share[1] <= 1:
            raise ValueError(f"kick_every = {self.kick_every} must be >= 0 (0: no kicks) and kick_share = "
                             f"{self.kick_share} a range 0 < low <= high <= 1")


@dataclass(frozen=True)
class ViewResult:
    """The best routes found (candidate ids per vehicle), their lengths and the work done."""

    routes: tuple[tuple[int, ...], ...]
    lengths: tuple[float, ...]
    objective: float
    iterations: int
    improvements: int
    moves: int


def repair(st: State, rng: np.random.Generator, *, noise: float = 0.0, stop: Callable[[], bool] | None = None) -> None:
    """Insert viewpoints until every target is seen: least (detour + stop cost) per new cell, makespan penalised."""
    prob, D, table = st.prob, st.prob.D, st.prob.table
    unseen = np.flatnonzero(st.count == 0)
    left = len(unseen)
    if not left:
        return
    gain = np.zeros(prob.k, dtype=np.int64)  # unseen targets each candidate sees
    repairkernels.count_viewers(table.viewers_indptr, table.viewers, unseen, gain, 1)
    while True:
        cand = np.flatnonzero((gain > 0) & ~st.chosen)
        if not len(cand):
            if (st.count == 0).any():
                raise RuntimeError("a target no candidate sees (the view table should prevent this)")
            return
        prev, nxt, route, pos = st.edges()
        rand = rng.random((len(cand), len(prev))) if noise > 0 else _NO_RAND
        ci, ei = repairkernels.insert_best(D, cand, prev, nxt, route, st.lengths, gain, float(prob.alpha),
                                     float(prob.stop_cost_m), float(noise), rand)
        q, b, p = int(cand[ci]), int(route[ei]), int(pos[ei])
        newly = prob.table.view(q)
        newly = newly[st.count[newly] == 0]
        st.add(q)
        rb = st.routes[b]
        st.set_route(b, rb[:p - 1] + [q] + rb[p - 1:])
        repairkernels.count_viewers(table.viewers_indptr, table.viewers, newly, gain, -1)
        left -= len(newly)
        if not left:
            return


def _destroy(st: State, rng: np.random.Generator, config: SearchConfig, share: tuple[float, float] | None = None
             ) -> None:
    """Remove the viewpoints nearest a random viewpoint of the longest route (any route when alpha < 0.5):
    ``config.destroy`` of them, or with ``share`` that share of all (a kick)."""
    prob = st.prob
    points = [q for r in st.routes for q in r]
    if not points:
        return
    if prob.alpha >= 0.5 and rng.random() < 0.8:
        pool = st.routes[int(np.argmax(st.lengths))] or points
    else:
        pool = points
    seed = int(pool[int(rng.integers(len(pool)))])
    if share is None:
        k = int(rng.integers(config.destroy[0], config.destroy[1] + 1))
    else:
        k = max(config.destroy[1], int(round(rng.uniform(*share) * len(points))))
    pts = np.array(points)
    near = pts[np.argsort(prob.D[seed, pts], kind="stable")[:k]]
    gone = set(int(x) for x in near)
    for q in gone:
        st.remove(q)
    for v in range(prob.n_vehicles):
        if any(q in gone for q in st.routes[v]):
            st.set_route(v, [q for q in st.routes[v] if q not in gone])


def first_routes(prob: ViewProblem, rng: np.random.Generator, warm: list[list[int]] | None = None) -> State:
    """The first plan: the warm routes (if any), then a repair from there (from empty routes: a detour-weighted cover)."""
    st = State(prob, warm or [[] for _ in range(prob.n_vehicles)])
    repair(st, rng)
    return st


def search(prob: ViewProblem, st: State, *, rng: np.random.Generator, stop: StoppingCriterion,
           config: SearchConfig = SearchConfig(), on_best: Callable[[int, float], None] | None = None,
           hard_stop: Callable[[], bool] = lambda: False, local: LocalSearch | None = None) -> ViewResult:
    """Local search from ``st``, then large-neighbourhood steps until ``stop(iteration)``; the best routes.

    ``local``: the local search to use (default: a new one on ``prob`` and ``rng``)."""
    ls = local or LocalSearch(prob, rng)
    ls.run(st, hard_stop)
    best, best_key = st.copy(), st.key()
    cur = st
    it = improvements = since = restarts = 0
    while not stop(it) and any(cur.routes):
        it += 1
        trial = cur.copy()
        _destroy(trial, rng, config)
        repair(trial, rng, noise=0.3)
        ls.run(trial, hard_stop, rounds=config.rounds)
        key = trial.key()
        if better(key, best_key):
            best, best_key = trial.copy(), key
            improvements += 1
            since = 0
            if on_best is not None:
                on_best(it, key[0])
        else:
            since += 1
        if better(key, cur.key()) or key[0] <= cur.key()[0] * (1 + config.accept_worse):
            cur = trial
        if since >= config.restart_after:
            cur, since = best.copy(), 0
            restarts += 1
            if config.kick_every and restarts % config.kick_every == 0:  # leave the best's basin
                _destroy(cur, rng, config, share=config.kick_share)
                repair(cur, rng, noise=0.3)
                ls.run(cur, hard_stop, rounds=config.rounds)
    lengths = tuple(float(x) for x in best.lengths)
    return ViewResult(tuple(tuple(int(q) for q in r) for r in best.routes), lengths, best_key[0], it,
                      improvements, ls.moves)
