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

Distances: the very ones our planner searches with. Where the instance's
oracle is exact everywhere (small maps) they are the exact shortest paths. On
large maps the oracle knows exact values only within a neighbourhood (3 R) of
each point, plus full rows for the depots, and estimates a far pair from above
through its hub points (``min_h d(p, h) + d(h, q)``); computing every row
instead would cost more than a 10 s budget (about 45 s on Berlin_1_256). A
solution is always scored on its real polyline, so a bound can only make the
model pessimistic about long jumps, never make a plan look shorter than it is.
``exact=True`` computes every row (the time counts against the budget).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

SPAN_COEFFICIENT = 100


@dataclass(frozen=True)
class ModelDistances:
    """Candidate-to-candidate distances in metres as given to the model, and how they were obtained."""

    metres: np.ndarray
    bounded_pairs: int  # candidate pairs that carry an upper bound instead of the exact distance
    hubs: int  # hub points of the bound (0: all exact)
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
    seconds_distances: float  # from the budget's start (before prepare(), if given) to the distance matrix
    seconds_model: float  # building the routing model
    seconds_search: float  # SolveWithParameters
    search_limit_s: float


def _status_name(code: int) -> str:
    from ortools.constraint_solver import routing_enums_pb2

    names = {v.number: v.name for v in routing_enums_pb2.RoutingSearchStatus.DESCRIPTOR.enum_types[0].values}
    return names.get(code, str(code)).removeprefix("ROUTING_").lower()


def _exact_rows(oracle, nodes: np.ndarray) -> np.ndarray:
    """Shortest paths between the candidates ``nodes`` (Dijkstra from each), in metres."""
    from scipy.sparse.csgraph import dijkstra

    graph_nodes = oracle.nodes[nodes]
    out = np.empty((len(nodes), len(nodes)), dtype=np.float64)
    for lo in range(0, len(nodes), 128):
        out[lo:lo + 128] = dijkstra(oracle.graph.csr, directed=False, indices=graph_nodes[lo:lo + 128])[:, graph_nodes]
    return out


def model_distances(oracle, nodes: np.ndarray | None = None, exact: bool = False) -> ModelDistances:
    """Distances between the candidates ``nodes`` (default all) for the model: the planner's own (module notes)."""
    t = time.monotonic()
    nodes = np.arange(len(oracle.nodes)) if nodes is None else np.asarray(nodes, dtype=np.int64)
    if oracle.complete:
        return ModelDistances(oracle.D[np.ix_(nodes, nodes)].astype(np.float64), 0, 0, time.monotonic() - t)
    if exact:
        return ModelDistances(_exact_rows(oracle, nodes), 0, 0, time.monotonic() - t)
    hubs = int(getattr(oracle, "hub_dist", np.zeros((0, 0))).shape[1])
    D = np.empty((len(nodes), len(nodes)), dtype=np.float64)
    bounded = int(np.isinf(oracle.D[np.ix_(nodes, nodes)]).sum())
    for lo in range(0, len(nodes), 128):  # in row blocks: the estimate is a (rows, n, hubs) array
        D[lo:lo + 128] = oracle.block(nodes[lo:lo + 128], nodes)
    if np.isinf(D).any():
        raise RuntimeError("some candidate points have no distance estimate; the instance is disconnected")
    return ModelDistances(D, bounded, hubs, time.monotonic() - t)


def solve(inst, deadline: float, *, max_candidates: int | None = None, exact: bool = False,
          budget_start: float | None = None, first_solution: str = "PATH_CHEAPEST_ARC") -> OrToolsRun:
    """Build the routing model of ``inst`` and search until the monotonic time ``deadline``.

    ``first_solution`` names an OR-Tools ``FirstSolutionStrategy`` (the protocol's is PATH_CHEAPEST_ARC).
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    t_start = time.monotonic() if budget_start is None else budget_start
    sets = [np.asarray(s[:max_candidates] if max_candidates else s, dtype=np.int64) for s in inst.cand.set_nodes]
    pair_cand = np.concatenate(sets) if sets else np.zeros(0, dtype=np.int64)
    n_veh = len(inst.start_nodes)
    P = len(pair_cand)
    node_cand = np.concatenate([pair_cand, np.asarray(inst.start_nodes, dtype=np.int64)])
    n_nodes = P + n_veh + 1  # + the shared dummy end
    used = np.unique(node_cand)
    dist = model_distances(inst.oracle, used, exact=exact)
    t1 = time.monotonic()
    cm = np.rint(dist.metres * 100.0).astype(np.int64)
    local = np.searchsorted(used, node_cand)  # model node -> row of cm
    # One Python list per distinct candidate row, shared by every copy of that point, and one int
    # object per distinct value: the matrix costs 8 bytes a cell on the Python side.
    ints = list(range(int(cm.max()) + 1))
    get = ints.__getitem__
    row_of_cand: dict[int, list[int]] = {}
    matrix = []
    for c in local.tolist():
        row = row_of_cand.get(c)
        if row is None:
            row = list(map(get, cm[c, local].tolist()))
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
    params.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy, first_solution)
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
