"""The stock peer of issue 10: greedy set cover of viewpoints, then OR-Tools routing.

What "a careful engineer builds from stock parts", exactly as the issue specifies it:

1. **Viewpoints.** The targets are the free cells reachable from the starts. Candidates are the
   reachable cells on a lattice of stride ``max(1, floor(R / (4 * cell)))`` (rows and columns
   ``0, s, 2s, ...``); a candidate sees a target when the target's centre is within R with a free
   line of sight, judged by the project's own rule (``mtusp.seen_mask``, the rule ``mtusp.verify``
   applies). Lazy greedy set cover picks the candidate that sees the most unseen targets until
   none sees a new one; any target left unseen becomes its own viewpoint. At most
   ``cover_share`` (half) of the budget goes to this step; if it runs out, the targets not yet
   seen become viewpoints.
2. **Routing.** OR-Tools routing through every viewpoint (all mandatory), a start depot per
   vehicle and one dummy end node at distance 0 from everything (free finish); arc costs are the
   8-connected grid distances without corner cutting (the project's grid), in centimetres; a
   "distance" dimension with global span cost coefficient 100; PARALLEL_CHEAPEST_INSERTION then
   GUIDED_LOCAL_SEARCH for the rest of the budget (less a small reserve for step 3).
3. **Polylines.** Each leg's shortest grid path is pulled taut by line of sight (from an anchor,
   jump to the last path cell before the first one it cannot see, by ``mtusp.seen_mask`` with an
   unbounded range); the viewpoints stay waypoints.

The wall-time budget covers everything from the call on: reachability, the cover, the distances,
the model, the search and the polylines. Only the public ``mtusp`` API is used.
"""

from __future__ import annotations

import heapq
import logging
import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

import mtusp
from mtusp import Area

log = logging.getLogger(__name__)

_FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]])


@dataclass(frozen=True, kw_only=True)
class PeerConfig:
    """The peer's settings (the issue's values are the defaults)."""

    cover_share: float = 0.5  # at most this share of the budget for the viewpoint cover
    span_coefficient: int = 100  # OR-Tools global span cost coefficient
    pull_reserve_s: float = 0.2  # kept back from the search for the polylines, plus per leg:
    pull_reserve_per_leg_s: float = 1e-3  # seconds a leg on a 256 x 256 map (scaled by the map's size)

    def __post_init__(self) -> None:
        if not 0.0 < self.cover_share < 1.0:
            raise ValueError(f"cover_share = {self.cover_share:g} must be in (0, 1)")
        if self.span_coefficient < 0:
            raise ValueError(f"span_coefficient = {self.span_coefficient} must not be negative")


@dataclass(frozen=True)
class Cover:
    """The viewpoints (grid cells, greedy picks first) and how they were found."""

    cells: np.ndarray  # (V, 2) rows and columns
    lattice_stride: int
    candidates: int  # lattice candidates
    candidates_viewed: int  # candidates whose view was computed before the cover deadline
    greedy: int  # viewpoints picked by the greedy cover
    singletons: int  # targets no picked candidate sees, each its own viewpoint
    truncated: bool  # the cover deadline cut it short
    elapsed_s: float


@dataclass(frozen=True)
class PeerResult:
    """The peer's plan (one waypoint array per vehicle, start first) and where its time went."""

    paths: tuple[np.ndarray, ...]
    targets: np.ndarray
    cover: Cover
    status: str  # OR-Tools' routing status
    solutions: int
    first_solution_s: float | None  # from the call, to OR-Tools' first solution
    model_makespan_m: float | None  # the longest route on the grid distances the model saw
    reach_s: float
    distances_s: float
    model_s: float
    search_s: float
    search_limit_s: float
    pull_s: float
    total_s: float

    @property
    def makespan_m(self) -> float:
        return max((_length(p) for p in self.paths), default=0.0)


def _length(wps: np.ndarray) -> float:
    return float(np.hypot(*np.diff(wps, axis=0).T).sum()) if len(wps) > 1 else 0.0


def reachable_targets(area: Area, starts: Sequence[Sequence[float]]) -> np.ndarray:
    """Free cells connected to some start (without corner cutting, 4-connectivity is the same relation)."""
    labels, _ = ndimage.label(area.free, structure=_FOUR)
    keep = set()
    for k, (x, y) in enumerate(starts):
        r, c = area.cell_of(float(x), float(y))
        if not area.free[r, c]:
            raise ValueError(f"start {k + 1} ({x:g}, {y:g}) lies in an obstacle (cell row {r}, column {c})")
        keep.add(int(labels[r, c]))
    return np.isin(labels, sorted(keep))


def grid_graph(free: np.ndarray, cell_m: float) -> tuple[np.ndarray, np.ndarray, sp.csr_matrix]:
    """Node index per cell (-1 blocked), node cells (n, 2), and the 8-connected graph in metres
    (a diagonal move needs both orthogonal neighbours free): the project's own grid graph, so
    that the peer and the planner move by the same rule."""
    from mtusp.grid import build_graph

    g = build_graph(free, cell_m)
    return g.index, g.cells, g.csr


def lattice_stride(sensor_range_m: float, cell_m: float) -> int:
    return max(1, int(math.floor(sensor_range_m / (4.0 * cell_m))))


def greedy_cover(area: Area, targets: np.ndarray, sensor_range_m: float, deadline: float) -> Cover:
    """Lazy greedy set cover of ``targets`` by lattice candidates (module notes, step 1)."""
    t0 = time.monotonic()
    stride = lattice_stride(sensor_range_m, area.resolution)
    on_lattice = np.zeros_like(targets)
    on_lattice[::stride, ::stride] = True
    cand = np.argwhere(targets & on_lattice)
    target_id = np.full(targets.shape, -1, dtype=np.int64)
    target_cells = np.argwhere(targets)
    target_id[target_cells[:, 0], target_cells[:, 1]] = np.arange(len(target_cells))
    xs, ys = area.cell_center(cand[:, 0], cand[:, 1])
    views: list[np.ndarray] = []
    truncated = False
    for x, y in zip(xs.tolist(), ys.tolist()):
        if time.monotonic() > deadline:
            truncated = True
            break
        seen = mtusp.seen_mask(area, [(x, y)], sensor_range_m, targets)
        views.append(target_id[seen])
    covered = np.zeros(len(target_cells), dtype=bool)
    heap = [(-len(v), i) for i, v in enumerate(views)]
    heapq.heapify(heap)
    picked: list[int] = []
    while heap:
        if time.monotonic() > deadline:
            truncated = True
            break
        _, i = heapq.heappop(heap)
        gain = int((~covered[views[i]]).sum())
        if gain == 0:
            continue
        if heap and gain < -heap[0][0]:
            heapq.heappush(heap, (-gain, i))  # stale bound: re-queue with the true gain
            continue
        picked.append(i)
        covered[views[i]] = True
    left = target_cells[~covered]
    cells = np.concatenate([cand[picked].reshape(-1, 2), left]).astype(np.int64)
    if truncated:
        log.info("cover deadline: %d of %d candidates viewed, %d targets left as their own viewpoints",
                 len(views), len(cand), len(left))
    return Cover(cells, stride, len(cand), len(views), len(picked), len(left), truncated, time.monotonic() - t0)


def _path(pred_row: np.ndarray, src: int, dst: int) -> list[int]:
    out = [dst]
    while out[-1] != src:
        p = int(pred_row[out[-1]])
        if p < 0:
            raise RuntimeError(f"no grid path from node {src} to node {dst}")
        out.append(p)
    out.reverse()
    return out


def pull_taut(area: Area, anchor_xy: tuple[float, float], cells: np.ndarray) -> list[tuple[float, float]]:
    """Waypoints after ``anchor_xy`` along the grid path ``cells`` (its first cell holds the anchor),
    ending at the last cell's centre; sight judged by ``mtusp.seen_mask`` (unbounded range)."""
    xs, ys = area.cell_center(cells[:, 0], cells[:, 1])
    out: list[tuple[float, float]] = []
    anchor, k, last = anchor_xy, 1, len(cells) - 1
    if last == 0:
        return [(float(xs[0]), float(ys[0]))] if (float(xs[0]), float(ys[0])) != tuple(anchor_xy) else []
    while k <= last:
        mask = np.zeros(area.shape, dtype=bool)
        mask[cells[k:, 0], cells[k:, 1]] = True
        seen = mtusp.seen_mask(area, [anchor], math.inf, mask)[cells[k:, 0], cells[k:, 1]]
        blocked = np.flatnonzero(~seen)
        j = last if not len(blocked) else k + int(blocked[0]) - 1
        j = max(j, k)  # neighbouring cells always see each other
        out.append((float(xs[j]), float(ys[j])))
        anchor, k = out[-1], j + 1
    return out


def plan_peer(area: Area, starts: Sequence[Sequence[float]], sensor_range_m: float, *, time_limit_s: float,
              config: PeerConfig = PeerConfig()) -> PeerResult:
    """Plan with the stock peer within ``time_limit_s`` of wall time (module notes)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    if not time_limit_s > 0:
        raise ValueError(f"time_limit_s = {time_limit_s:g} must be positive")
    if not sensor_range_m > 0:
        raise ValueError(f"sensor range {sensor_range_m:g} m must be positive")
    t0 = time.monotonic()
    end = t0 + time_limit_s
    targets = reachable_targets(area, starts)
    index, _, csr = grid_graph(targets, area.resolution)
    t_reach = time.monotonic() - t0
    cover = greedy_cover(area, targets, sensor_range_m, t0 + config.cover_share * time_limit_s)
    start_cells = [area.cell_of(float(x), float(y)) for x, y in starts]
    n_veh, n_vp = len(starts), len(cover.cells)
    vp_nodes = index[cover.cells[:, 0], cover.cells[:, 1]]
    st_nodes = np.array([index[r, c] for r, c in start_cells], dtype=np.int64)
    sources = np.concatenate([vp_nodes, st_nodes])  # model node k < n_vp: viewpoint k; then the depots
    t1 = time.monotonic()
    dist, pred = dijkstra(csr, directed=False, indices=sources, return_predecessors=True)
    sub = dist[:, sources]
    if not np.isfinite(sub).all():
        raise RuntimeError("a viewpoint is not reachable from a start; the targets are not connected")
    cm = np.rint(sub * 100.0).astype(np.int64)
    n_nodes = n_vp + n_veh + 1
    matrix = [row + [0] for row in cm.tolist()] + [[0] * n_nodes]  # last node: the dummy end
    t2 = time.monotonic()
    manager = pywrapcp.RoutingIndexManager(n_nodes, n_veh, list(range(n_vp, n_vp + n_veh)), [n_nodes - 1] * n_veh)
    routing = pywrapcp.RoutingModel(manager)

    transit = routing.RegisterTransitMatrix(matrix)
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    routing.AddDimension(transit, 0, int(cm.max(initial=0)) * (n_vp + 2) + 1, True, "distance")
    dim = routing.GetDimensionOrDie("distance")
    dim.SetGlobalSpanCostCoefficient(config.span_coefficient)
    found: list[float] = []
    routing.AddAtSolutionCallback(lambda: found.append(time.monotonic() - t0))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    t3 = time.monotonic()
    # kept back for the polylines: a few sight tests per leg, each scanning the map once
    reserve = config.pull_reserve_s + config.pull_reserve_per_leg_s * n_vp * (targets.size / 65536.0 + 0.1)
    limit = max(end - reserve - t3, 0.05)
    params.time_limit.FromMilliseconds(int(limit * 1000))
    sol = routing.SolveWithParameters(params)
    t4 = time.monotonic()
    names = {v.number: v.name for v in routing_enums_pb2.RoutingSearchStatus.DESCRIPTOR.enum_types[0].values}
    status = names.get(routing.status(), str(routing.status())).removeprefix("ROUTING_").lower()
    if sol is None:
        raise RuntimeError(f"OR-Tools found no route within {limit:.2f} s (status {status})")
    routes, spans = [], []
    for v in range(n_veh):
        idx = sol.Value(routing.NextVar(routing.Start(v)))
        seq: list[int] = []
        while not routing.IsEnd(idx):
            seq.append(manager.IndexToNode(idx))
            idx = sol.Value(routing.NextVar(idx))
        routes.append(seq)
        spans.append(sol.Value(dim.CumulVar(routing.End(v))) / 100.0)
    paths = []
    graph_cells = np.argwhere(targets)  # node k of the graph is graph_cells[k] (row-major, like index)
    for v, seq in enumerate(routes):
        pts: list[tuple[float, float]] = [(float(starts[v][0]), float(starts[v][1]))]
        prev = n_vp + v  # row of this vehicle's depot in dist / pred
        for k in seq:
            cells = graph_cells[_path(pred[prev], int(sources[prev]), int(sources[k]))]
            pts.extend(pull_taut(area, pts[-1], cells))
            prev = k
        arr = np.array(pts, dtype=float)
        keep = np.ones(len(arr), dtype=bool)
        keep[1:] = np.any(arr[1:] != arr[:-1], axis=1)
        paths.append(arr[keep])
    t5 = time.monotonic()
    return PeerResult(tuple(paths), targets, cover, status, len(found), found[0] if found else None,
                      max(spans), t_reach, t2 - t1, t3 - t2, t4 - t3, limit, t5 - t4, t5 - t0)
