"""The OR-Tools routing model of a planning instance: the baseline of tools/bench_planner.py.

The model (issue 2, "Speed and quality"), built from the planner's own
:class:`mtusp.planner.Instance` so both solve the same problem:

* one routing node per (set, candidate point) pair, so a point shared by
  several sets has one copy per set, at zero distance from each other;
* one disjunction per set over its copies, mandatory (exactly one visited);
* a start depot per vehicle (its start cell) and one shared dummy end node
  reached from anywhere at zero cost (free finish);
* integer arc costs in centimetres; a "distance" dimension with a global span
  cost (min-max makespan), the arc costs themselves as the tie-breaker (the
  usual OR-Tools min-max VRP formulation);
* PATH_CHEAPEST_ARC, then GUIDED_LOCAL_SEARCH until the wall-time budget is
  spent (the budget counts from before the instance was prepared).

Distances. Where the instance's oracle is exact everywhere (small maps) the
model gets the exact shortest paths. On large maps the oracle knows exact
values only within a neighbourhood (3 R) of each point, plus full rows for the
depots; computing every row would cost more than a 10 s budget (about 45 s on
Berlin_1_256). The remaining pairs get an *upper bound*: the shortest path
through the best of a few hub points (the depots and ``hubs`` spread-out
candidates with full rows), ``min_h d(p, h) + d(h, q)``. A solution is always
scored on its real polyline, so the bound can only make OR-Tools' model
pessimistic for long jumps, never make a plan look shorter than it is.
``exact=True`` computes every row instead (the time counts against the budget).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

log = logging.getLogger(__name__)

SPAN_COEFFICIENT = 100


@dataclass(frozen=True)
class ModelDistances:
    """Candidate-to-candidate distances in metres as given to the model, and how they were obtained."""

    metres: np.ndarray
    bounded_pairs: int  # pairs that carry an upper bound instead of the exact distance
    hubs: int
    seconds: float


@dataclass(frozen=True)
class OrToolsRun:
    """What OR-Tools returned within its budget (candidate node ids per vehicle, in visiting order)."""

    status: str
    routes: tuple[tuple[int, ...], ...] | None
    model_cost: int | None
    model_makespan_m: float | None
    solutions: tuple[tuple[float, int], ...]  # (seconds since the budget started, model cost)
    nodes: int
    pairs: int
    bounded_pairs: int
    seconds_distances: float
    seconds_model: float
    seconds_search: float
    search_limit_s: float


def _status_name(code: int) -> str:
    from ortools.constraint_solver import routing_enums_pb2

    names = {v.number: v.name for v in routing_enums_pb2.RoutingSearchStatus.DESCRIPTOR.enum_types[0].values}
    return names.get(code, str(code)).removeprefix("ROUTING_").lower()


def _spread_hubs(cells: np.ndarray, count: int, first: np.ndarray) -> np.ndarray:
    """``count`` candidate indices far from each other (farthest-point sampling from ``first``)."""
    chosen = list(int(x) for x in first)
    d = np.min(np.hypot(*(cells[:, None, :] - cells[None, chosen, :]).transpose(2, 0, 1)), axis=1)
    for _ in range(count):
        k = int(d.argmax())
        if d[k] == 0:
            break
        chosen.append(k)
        d = np.minimum(d, np.hypot(*(cells - cells[k]).T))
    return np.array(chosen[len(first):], dtype=np.int64)


def model_distances(oracle, start_nodes: list[int], hubs: int = 16, exact: bool = False) -> ModelDistances:
    """All candidate-to-candidate distances for the model (see the module notes)."""
    t = time.monotonic()
    n = len(oracle.nodes)
    if exact and not oracle.complete:
        oracle.block(np.arange(n), np.arange(n))
    D = oracle.D.astype(np.float64)
    missing = np.isinf(D)
    if not missing.any():
        return ModelDistances(D, 0, 0, time.monotonic() - t)
    extra = _spread_hubs(oracle.graph.cells[oracle.nodes].astype(float), hubs, np.asarray(start_nodes))
    rows = np.concatenate([np.asarray(start_nodes, dtype=np.int64), extra])
    oracle.block(rows, np.arange(n))  # full rows for the hubs (the depots have theirs already)
    H = oracle.D[rows].astype(np.float64)
    bound = np.full((n, n), np.inf)
    for h in range(len(rows)):
        np.minimum(bound, H[h][:, None] + H[h][None, :], out=bound)
    D = oracle.D.astype(np.float64)
    missing = np.isinf(D)
    D[missing] = bound[missing]
    if np.isinf(D).any():
        raise RuntimeError("some candidate points are not connected to any hub; the instance is disconnected")
    return ModelDistances(D, int(missing.sum()), len(rows), time.monotonic() - t)


def solve(inst, deadline: float, *, max_candidates: int | None = None, hubs: int = 16, exact: bool = False,
          budget_start: float | None = None) -> OrToolsRun:
    """Build the routing model of ``inst`` and search until the monotonic time ``deadline``."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    t_start = time.monotonic() if budget_start is None else budget_start
    dist = model_distances(inst.oracle, inst.start_nodes, hubs=hubs, exact=exact)
    t1 = time.monotonic()
    sets = [np.asarray(s[:max_candidates] if max_candidates else s, dtype=np.int64) for s in inst.cand.set_nodes]
    pair_cand = np.concatenate(sets) if sets else np.zeros(0, dtype=np.int64)
    n_veh = len(inst.start_nodes)
    P = len(pair_cand)
    node_cand = np.concatenate([pair_cand, np.asarray(inst.start_nodes, dtype=np.int64)])
    n_nodes = P + n_veh + 1  # + the shared dummy end
    cm = np.rint(dist.metres * 100.0).astype(np.int64)
    # One Python list per distinct candidate row, shared by every copy of that point, and one int
    # object per distinct value: the matrix costs 8 bytes a cell on the Python side.
    ints = list(range(int(cm.max()) + 1))
    get = ints.__getitem__
    row_of_cand: dict[int, list[int]] = {}
    cols = node_cand
    matrix = []
    for c in node_cand.tolist():
        row = row_of_cand.get(c)
        if row is None:
            row = list(map(get, cm[c, cols].tolist()))
            row.append(0)  # to the dummy end: free finish
            row_of_cand[c] = row
        matrix.append(row)
    matrix.append([0] * n_nodes)  # from the dummy end (never used)
    manager = pywrapcp.RoutingIndexManager(n_nodes, n_veh, list(range(P, P + n_veh)), [n_nodes - 1] * n_veh)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(matrix)
    del matrix, row_of_cand
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    routing.AddDimension(transit, 0, int(cm.max()) * (len(sets) + 2), True, "distance")
    routing.GetDimensionOrDie("distance").SetGlobalSpanCostCoefficient(SPAN_COEFFICIENT)
    offset = 0
    for s in sets:
        routing.AddDisjunction([manager.NodeToIndex(offset + k) for k in range(len(s))])  # mandatory, one of
        offset += len(s)
    solutions: list[tuple[float, int]] = []
    routing.AddAtSolutionCallback(lambda: solutions.append((time.monotonic() - t_start, routing.CostVar().Value())))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    t2 = time.monotonic()
    limit = deadline - t2
    if limit <= 0.01:
        return OrToolsRun("no time left after set-up", None, None, None, (), n_nodes, P, dist.bounded_pairs,
                          t1 - t_start, t2 - t1, 0.0, limit)
    params.time_limit.FromMilliseconds(max(int(limit * 1000), 1))
    sol = routing.SolveWithParameters(params)
    t3 = time.monotonic()
    status = _status_name(routing.status())
    if sol is None:
        return OrToolsRun(status, None, None, None, tuple(solutions), n_nodes, P, dist.bounded_pairs,
                          t1 - t_start, t2 - t1, t3 - t2, limit)
    dim = routing.GetDimensionOrDie("distance")
    routes, spans = [], []
    for v in range(n_veh):
        idx = sol.Value(routing.NextVar(routing.Start(v)))
        seq: list[int] = []
        while not routing.IsEnd(idx):
            c = int(node_cand[manager.IndexToNode(idx)])
            if not seq or seq[-1] != c:
                seq.append(c)
            idx = sol.Value(routing.NextVar(idx))
        routes.append(tuple(seq))
        spans.append(sol.Value(dim.CumulVar(routing.End(v))) / 100.0)
    return OrToolsRun(status, tuple(routes), int(sol.ObjectiveValue()), max(spans), tuple(solutions), n_nodes, P,
                      dist.bounded_pairs, t1 - t_start, t2 - t1, t3 - t2, limit)
