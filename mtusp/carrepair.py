"""Moving a viewpoint a car cannot reach to one that sees the same cells (issue 21).

When a car's path still has a leg it cannot drive after :mod:`mtusp.car` (with its cusps and the
retry), the viewpoint at that leg is the trouble: a pocket by a wall, a dead end too narrow to
turn in. Each such viewpoint is tried at other free cells nearby, the most open first (farthest
from obstacles), and taken where the cells that only it saw on this path are seen from there
too (the views of :func:`mtusp.visibility.seen_mask`, the check's rule). "Only it": no other viewpoint
nor start of any vehicle sees them -- those are the points the shaping keeps exactly, so the plan's
coverage rests on them alone (a corner of the old polyline may be routed or shaped away, and
counting what it saw lost cells: issue 21's random-64-64-20 car case). The path is routed
through the new viewpoint by the planner's grid paths pulled taut, shaped again, and kept when
it has fewer undrivable legs. Coverage is kept by construction.
"""

from __future__ import annotations

import logging

import numpy as np

from mtusp.area import Area

log = logging.getLogger(__name__)

SEARCH_RADII = 3.0     # alternative viewpoints within this many turning radii of the old one
MAX_TRIES = 40         # candidate cells looked at per viewpoint, most open first
MAX_SHAPES = 6         # of those that see the cells, how many are routed and shaped (each shapes the whole path)


def _route(area: Area, graph, a_xy, b_xy) -> list[tuple[float, float]] | None:
    """Taut grid path from ``a_xy`` to ``b_xy`` (both included), None when there is none."""
    from mtusp.taut import taut_path

    try:
        return taut_path(area, graph, a_xy, b_xy)
    except (ValueError, IndexError):
        return None


def _candidates(area: Area, view_xy, radius_m: float) -> np.ndarray:
    """Cell centres (n, 2) within ``radius_m`` of ``view_xy``, the most open (clearance) first."""
    from scipy import ndimage

    r0, c0 = area.cell_of(*view_xy)
    k = int(np.ceil(radius_m / area.resolution))
    rs, cs = slice(max(r0 - k, 0), r0 + k + 1), slice(max(c0 - k, 0), c0 + k + 1)
    free = area.free[rs, cs]
    depth = ndimage.distance_transform_edt(np.pad(free, 1, constant_values=False))[1:-1, 1:-1]
    rr, cc = np.nonzero(free)
    xs, ys = area.cell_center(rr + rs.start, cc + cs.start)
    near = np.hypot(xs - view_xy[0], ys - view_xy[1]) <= radius_m
    order = np.lexsort((np.hypot(xs - view_xy[0], ys - view_xy[1]), -depth[rr, cc]))
    order = order[near[order]]
    return np.stack([xs[order], ys[order]], axis=1)[:MAX_TRIES]


def _kept(wps: np.ndarray, marks: tuple[int, ...], k: int, elsewhere: np.ndarray | None) -> np.ndarray:
    """The points the shaping keeps exactly, but viewpoint ``k``: this path's start, end and other
    viewpoints, and ``elsewhere`` (the other vehicles')."""
    own = wps[sorted({0, len(wps) - 1, *marks} - {marks[k]})]
    return own if elsewhere is None else np.concatenate([own, np.asarray(elsewhere, dtype=float).reshape(-1, 2)])


def move_viewpoints(area: Area, waypoints: np.ndarray, surveillance: tuple[int, ...], vehicle, seen_range_m: float,
                    shaped, shape, deadline: float | None = None, elsewhere: np.ndarray | None = None
                    ) -> tuple[np.ndarray, tuple[int, ...], object]:
    """The polyline with the viewpoints at ``shaped``'s undrivable legs moved where the car can reach
    them; returns (waypoints, surveillance, shaped) of the best found (the input where nothing helps).
    ``shape(waypoints, surveillance)`` shapes a polyline (:func:`mtusp.drivable.shape_path`). A move is
    judged on the stretch between the viewpoints either side (shaped alone), the whole path is
    shaped once at the end and kept if it has fewer undrivable legs. No new move is tried after
    ``deadline`` (``time.monotonic()``). ``elsewhere``: the other vehicles' viewpoints and starts
    ((n, 2) map frame), whose cells a moved viewpoint need not see."""
    import time

    from mtusp.grid import build_graph
    from mtusp.visibility import seen_mask

    graph = build_graph(area.free, area.resolution)
    wps, marks = np.asarray(waypoints, dtype=float), tuple(surveillance)
    bad = {i for leg in shaped.undrivable for i in leg}
    moved = 0
    for k in [k for k, s in enumerate(shaped.surveillance) if s in bad and marks[k] > 0]:   # never the start
        if deadline is not None and time.monotonic() > deadline:
            log.info("no time left to move the viewpoints a car cannot reach")
            break
        view = wps[marks[k]]
        only = seen_mask(area, view[None, :], seen_range_m) & ~seen_mask(area, _kept(wps, marks, k, elsewhere),
                                                                          seen_range_m)
        prev_i = marks[k - 1] if k > 0 else 0
        next_i = marks[k + 1] if k + 1 < len(marks) else len(wps) - 1
        shapes = 0
        taken = {tuple(p) for p in wps[list(marks)].tolist()}   # never onto another viewpoint (a zero-length leg)
        for cand in _candidates(area, view, SEARCH_RADII * float(vehicle.turn_radius_m)):
            if shapes >= MAX_SHAPES:
                break
            if tuple(cand.tolist()) in taken:
                continue
            if only.any() and not seen_mask(area, cand[None, :], seen_range_m)[only].all():
                continue
            into = _route(area, graph, wps[prev_i], cand)
            out = _route(area, graph, cand, wps[next_i]) if next_i != marks[k] else [tuple(cand)]
            if into is None or out is None:
                continue
            new = np.concatenate([wps[:prev_i], np.asarray(into), np.asarray(out[1:]), wps[next_i + 1:]])
            shift = len(into) + len(out) - 2 - (next_i - prev_i)
            new_marks = tuple(m if m <= prev_i else (prev_i + len(into) - 1 if m == marks[k] else m + shift)
                              for m in marks)
            shapes += 1
            lo = marks[k - 1] if k > 0 else 0                      # the stretch from the viewpoint before ...
            hi = new_marks[k + 1] if k + 1 < len(marks) else len(new) - 1   # ... to the one after
            local = shape(new[lo:hi + 1], tuple(m - lo for m in new_marks if lo <= m <= hi))
            if not local.undrivable:
                log.info("viewpoint (%.2f, %.2f) moved to (%.2f, %.2f)", view[0], view[1], cand[0], cand[1])
                wps, marks, moved = new, new_marks, moved + 1
                break
    if not moved:
        return np.asarray(waypoints, dtype=float), tuple(surveillance), shaped
    again = shape(wps, marks)
    if len(again.undrivable) < len(shaped.undrivable):
        return wps, marks, again
    return np.asarray(waypoints, dtype=float), tuple(surveillance), shaped
