"""From route-graph nodes to a polyline a rover can drive.

Consecutive route points are joined by shortest grid paths, then each path
is pulled taut by line of sight: from an anchor, the path jumps to the last
grid vertex before the first one it cannot see. Every segment is checked
free with the same rule as the verifier; the route points themselves (the
surveillance points) are kept as waypoints.
"""

from __future__ import annotations

import numpy as np

from mtusp.area import Area
from mtusp.distances import DistanceOracle, grid_path
from mtusp.visibility import free_segments, padded_blocked


def pull_taut(area: Area, anchor_xy: tuple[float, float], cells: np.ndarray) -> list[tuple[float, float]]:
    """Waypoints after ``anchor_xy`` along the grid path ``cells``, ending at the last cell's centre."""
    xs, ys = area.cell_center(cells[:, 0], cells[:, 1])
    us, vs = cells[:, 1] + 0.5, cells[:, 0] + 0.5
    out: list[tuple[float, float]] = []
    au, av = (float(t) for t in area.to_grid(*anchor_xy))
    k, last = 0, len(cells) - 1
    grid = padded_blocked(area.free)
    while True:
        # the first cell after k that the anchor cannot see: tested in growing chunks, so that a path
        # that turns soon is not tested to its end
        j, lo, size = last, k, 16
        while lo <= last:
            hi = min(last + 1, lo + size)
            blocked = np.flatnonzero(~free_segments(area.free, au, av, us[lo:hi], vs[lo:hi], blocked=grid))
            if len(blocked):
                j = lo + int(blocked[0]) - 1
                break
            lo, size = hi, 2 * size
        # Adjacent grid cells always see each other; only an exact start point
        # touching an obstacle may fail to see its own cell's centre.
        j = max(j, k)
        out.append((float(xs[j]), float(ys[j])))
        au, av = float(us[j]), float(vs[j])
        if j == last:
            return out
        k = j + 1



def taut_path(area: Area, graph, from_xy, to_xy) -> list[tuple[float, float]]:
    """The shortest grid path (``graph``, :func:`mtusp.grid.build_graph` of ``area``) from ``from_xy``'s cell
    to ``to_xy``'s, pulled taut: ``from_xy`` first, ``to_xy`` last (in the place of its cell's centre).
    Raises ValueError when the two cells are not connected."""
    cells = grid_path(graph, int(graph.index[area.cell_of(*from_xy)]), int(graph.index[area.cell_of(*to_xy)]),
                      np.inf)
    pts = [(float(from_xy[0]), float(from_xy[1]))] + pull_taut(area, from_xy, cells)
    pts[-1] = (float(to_xy[0]), float(to_xy[1]))
    return pts

LEG_CACHE_LIMIT = 200_000  # legs kept in a ``legs`` cache (a few points each)


def build_polyline(area: Area, oracle: DistanceOracle, start_xy: tuple[float, float], start_node: int,
                   route_nodes: list[int], finish: tuple[tuple[float, float], int] | None,
                   legs: dict | None = None) -> tuple[np.ndarray, tuple[int, ...]]:
    """Waypoints (n, 2) from the exact start through ``route_nodes``, and the waypoint index of each node.

    ``legs`` caches the taut legs between graph nodes across calls on one grid: every leg after
    the first starts at its node's cell centre, so it is the same wherever it appears."""
    graph = oracle.graph
    points: list[tuple[float, float]] = [(float(start_xy[0]), float(start_xy[1]))]
    marks: list[int] = []
    prev = start_node
    stops = list(route_nodes) + ([finish[1]] if finish is not None else [])
    for k, node in enumerate(stops):
        a, b = int(oracle.nodes[prev]), int(oracle.nodes[node])
        key = (a, b) if k > 0 and legs is not None else None  # the first leg starts at the exact start
        leg = legs.get(key) if key is not None else None
        if leg is None:
            leg = pull_taut(area, points[-1], grid_path(graph, a, b, float(oracle.D[prev, node])))
            if key is not None and len(legs) < LEG_CACHE_LIMIT:
                legs[key] = leg
        points.extend(leg)
        if k < len(route_nodes):
            marks.append(len(points) - 1)
        prev = node
    if finish is not None:
        points.append((float(finish[0][0]), float(finish[0][1])))
    wps, new_index = dedupe(np.array(points, dtype=float))
    return wps, tuple(_remap(marks, new_index))


def dedupe(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop repeated consecutive points; also returns old index -> new index."""
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
    new_index = np.cumsum(keep) - 1
    return pts[keep], new_index


def _remap(marks: list[int], new_index: np.ndarray) -> list[int]:
    out: list[int] = []
    for m in marks:
        i = int(new_index[m])
        if not out or out[-1] != i:
            out.append(i)
    return out
