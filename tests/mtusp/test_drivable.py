"""Drivable paths: skid clearance, car curvature, and the check of what is driven.

Contract tests on random small maps (Hypothesis): a taut polyline is made from a
shortest grid path (breadth-first, 8-connected, no corner cutting) pulled taut by
line of sight, some of its vertices are marked as surveillance points, and the
shaped path must keep them, stay in free space, and (car) never turn sharper than
the turning radius, measured on the dense waypoints themselves.
"""

import dataclasses
from collections import deque

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mtusp import dubins
from mtusp.area import Area
from mtusp.drivable import check_driven, curvature_per_m, recommended_wp_radius_m, shape_path
from mtusp.swept import Clearance, chords_free, padded_blocked
from mtusp.vehicle import VehicleModel

CAR = VehicleModel(steering="car", turn_radius_m=0.9, clearance_m=0.2)


def _bfs(free: np.ndarray, a, b):
    h, w = free.shape
    prev = {a: None}
    q = deque([a])
    while q:
        r, c = q.popleft()
        if (r, c) == b:
            break
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr or dc) and 0 <= rr < h and 0 <= cc < w and free[rr, cc] and (rr, cc) not in prev \
                        and free[r, cc] and free[rr, c]:
                    prev[(rr, cc)] = (r, c)
                    q.append((rr, cc))
    if b not in prev:
        return None
    out = [b]
    while prev[out[-1]] is not None:
        out.append(prev[out[-1]])
    return out[::-1]


def _uv(area, xy):
    u, v = area.to_grid(xy[:, 0], xy[:, 1])
    return np.stack([u, v], axis=1)


def _taut(area: Area, cells) -> np.ndarray:
    """Cell-centre polyline along ``cells``, pulled taut by line of sight."""
    xs, ys = area.cell_center(np.array([c[0] for c in cells]), np.array([c[1] for c in cells]))
    pts = np.stack([xs, ys], axis=1)
    blocked = padded_blocked(area.free)
    out, k = [pts[0]], 0
    while k < len(pts) - 1:
        j = k + 1
        while j + 1 < len(pts) and chords_free(blocked, _uv(area, np.array([pts[k], pts[j + 1]])))[0]:
            j += 1
        out.append(pts[j])
        k = j
    return np.array(out)


@st.composite
def routes(draw):
    """(area, taut waypoints through three stops, surveillance indices)."""
    h = draw(st.integers(8, 14))
    w = draw(st.integers(8, 14))
    seed = draw(st.integers(0, 10_000))
    rho = draw(st.sampled_from([0.0, 0.1, 0.2]))
    rng = np.random.default_rng(seed)
    free = rng.random((h, w)) >= rho
    cells = [tuple(int(t) for t in c) for c in np.argwhere(free)]
    if len(cells) < 4:
        free[:] = True
        cells = [tuple(int(t) for t in c) for c in np.argwhere(free)]
    stops = [cells[int(i)] for i in rng.choice(len(cells), size=3, replace=False)]
    area = Area(free, float(draw(st.sampled_from([1.0, 0.5]))))
    pts, marks = [], []
    for a, b in zip(stops, stops[1:]):
        path = _bfs(free, a, b)
        if path is None:
            break
        leg = _taut(area, path)
        pts.extend(leg if not pts else leg[1:])
        marks.append(len(pts) - 1)
    if len(pts) < 2:
        xs, ys = area.cell_center(stops[0][0], stops[0][1])
        return area, np.array([[float(xs), float(ys)]]), ()
    return area, np.array(pts, dtype=float), tuple(marks)


def _all_free(area, wps):
    return bool(chords_free(padded_blocked(area.free), _uv(area, wps)).all())


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(routes())
def test_car_paths_keep_curvature_stay_free_and_keep_the_viewpoints(route):
    area, wps, marks = route
    car = VehicleModel(steering="car", turn_radius_m=0.9 * area.resolution, clearance_m=0.2 * area.resolution)
    out = shape_path(area, wps, marks, car)
    assert np.allclose(out.waypoints[0], wps[0]) and np.allclose(out.waypoints[-1], wps[-1])
    assert np.allclose(out.waypoints[list(out.surveillance)], wps[list(marks)])
    assert list(out.surveillance) == sorted(out.surveillance)
    assert _all_free(area, out.waypoints)
    report = check_driven(area, {"v": out.waypoints}, car, {"v": out.undrivable}, {"v": out.reverse})
    assert report.blocked_chords == 0
    if not out.undrivable:
        assert report.ok, report.summary()
        assert (curvature_per_m(out.waypoints, out.reverse) <= 1 / car.turn_radius_m + 1e-9).all()
        # dense along the arcs: no vertex turns the car's heading by more than one waypoint spacing's worth of arc
        d = np.diff(out.waypoints, axis=0)
        ang = np.arctan2(d[:, 1], d[:, 0])
        ang[np.asarray(out.reverse, dtype=int) - 1] += np.pi
        turn = np.abs(np.angle(np.exp(1j * np.diff(ang))))
        assert (turn <= min(0.5, 0.5 * car.turn_radius_m) / car.turn_radius_m + 1e-9).all()
    else:
        assert not report.ok and "not drivable" in report.summary()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(routes())
def test_skid_paths_stay_free_keep_viewpoints_and_never_lose_the_clearance(route):
    area, wps, marks = route
    skid = VehicleModel(clearance_m=0.2 * area.resolution)
    out = shape_path(area, wps, marks, skid)
    assert np.allclose(out.waypoints[list(out.surveillance)], wps[list(marks)])
    assert _all_free(area, out.waypoints)
    assert check_driven(area, {"v": out.waypoints}, skid).ok
    if len(wps) > 1:
        cl = Clearance(area.free, 1.0)
        before = min(cl.chord(a, b)[0] for a, b in zip(_uv(area, wps), _uv(area, wps)[1:]))
        after = min(cl.chord(a, b)[0] for a, b in zip(_uv(area, out.waypoints), _uv(area, out.waypoints)[1:]))
        assert after >= min(before, 0.2) - 1e-9     # clearance (0.2 cells) is never lost where the taut path had it


def _corridor() -> Area:
    """An L-shaped corridor three cells wide around a block: the taut path grazes the block's corner."""
    free = np.zeros((12, 12), dtype=bool)
    free[1:4, 1:11] = True       # top arm, rows 1-3
    free[1:11, 8:11] = True      # right arm, columns 8-10
    return Area(free, 1.0)


def test_skid_keeps_clearance_past_a_pillar_where_there_is_room():
    free = np.ones((12, 12), dtype=bool)
    free[5, 5] = False                                  # a pillar: u in [5, 6], v in [5, 6]
    area = Area(free, 1.0)
    uv = np.array([[2.5, 6.6], [9.5, 5.9]])             # passes 0.25 m from the pillar's corner (6, 6)
    wps = np.stack([uv[:, 0], 12 - uv[:, 1]], axis=1)
    cl = Clearance(area.free, 1.0)
    assert cl.chord(uv[0], uv[1])[0] < 0.3
    out = shape_path(area, wps, (), VehicleModel(clearance_m=0.3))
    got = _uv(area, out.waypoints)
    assert len(out.waypoints) > 2
    assert min(cl.chord(a, b)[0] for a, b in zip(got, got[1:])) >= 0.3 - 1e-6
    report = check_driven(area, {"v": out.waypoints}, VehicleModel(clearance_m=0.3))
    assert report.ok and report.short_of_clearance == 0 and report.min_clearance.value >= 0.3 - 1e-6
    # the taut leg itself is reported short of clearance, but not as a failure
    taut = check_driven(area, {"v": wps}, VehicleModel(clearance_m=0.3))
    assert taut.ok and taut.short_of_clearance == 1 and taut.min_clearance.value < 0.3


def test_skid_in_a_passage_too_narrow_for_the_clearance_keeps_the_path_free():
    free = np.zeros((5, 10), dtype=bool)
    free[2, :] = True                                   # one cell wide: 0.5 m each side at most
    area = Area(free, 1.0)
    wps = np.array([area.cell_center(2, 0), area.cell_center(2, 9)], dtype=float)
    out = shape_path(area, wps, (), VehicleModel(clearance_m=0.8))
    assert _all_free(area, out.waypoints)
    report = check_driven(area, {"v": out.waypoints}, VehicleModel(clearance_m=0.8))
    assert report.ok and report.short_of_clearance >= 1


def test_the_check_catches_a_path_that_cuts_a_corner():
    area = _corridor()
    a, b = np.array(area.cell_center(2, 2)), np.array(area.cell_center(9, 9))   # straight across the block
    report = check_driven(area, {"ugv1": np.array([a, b])}, VehicleModel())
    assert not report.ok and report.blocked_chords == 1
    w = report.worst_blocked
    r, c = area.cell_of(w.x, w.y)
    assert not area.free[r, c] and w.value > 0 and w.vehicle == "ugv1" and w.index == 0
    assert "leave free space" in report.summary()


def test_the_check_catches_a_car_turning_too_sharply():
    area = Area(np.ones((10, 10), dtype=bool), 1.0)
    zigzag = np.array([[1.5, 1.5], [4.5, 1.5], [4.5, 4.5]])
    car = VehicleModel(steering="car", turn_radius_m=2.0)
    report = check_driven(area, {"ugv1": zigzag}, car)
    assert report.curvature_violations == 1 and not report.ok
    assert report.worst_curvature.index == 1 and report.worst_curvature.value == pytest.approx(np.pi / 2 / 3)
    # the same corner shaped for the car passes
    out = shape_path(area, zigzag, (), car)
    assert check_driven(area, {"ugv1": out.waypoints}, car).ok


def test_a_dead_end_a_car_cannot_turn_in_is_reported():
    free = np.zeros((7, 12), dtype=bool)
    free[3, 1:11] = True                 # a one-cell corridor: no room to turn
    area = Area(free, 1.0)
    wps = np.array([area.cell_center(3, 1), area.cell_center(3, 10), area.cell_center(3, 4)], dtype=float)
    forward = dataclasses.replace(CAR, can_reverse=False)    # a car that may reverse backs out (tests/mtusp/test_car.py)
    out = shape_path(area, wps, (1,), forward)
    assert out.undrivable
    report = check_driven(area, {"ugv1": out.waypoints}, forward, {"ugv1": out.undrivable})
    assert not report.ok and report.blocked_chords == 0 and report.undrivable
    assert np.allclose(out.waypoints[out.surveillance[0]], wps[1])


def test_dubins_pieces_reach_the_goal_with_bounded_curvature():
    rng = np.random.default_rng(3)
    starts = np.c_[rng.uniform(-4, 4, (200, 2)), rng.uniform(-np.pi, np.pi, 200)]
    goals = np.c_[rng.uniform(-4, 4, (200, 2)), rng.uniform(-np.pi, np.pi, 200)]
    seg = dubins.solve(starts, goals, 1.0)
    total = seg.sum(axis=2)
    assert np.isfinite(total).any(axis=1).all()            # some word always applies
    assert (total.min(axis=1) >= np.hypot(*(goals[:, :2] - starts[:, :2]).T) - 1e-9).all()
    for n in range(0, 200, 20):
        w = int(np.argmin(total[n]))
        pts = dubins.sample(starts[n], dubins.WORDS[w], seg[n, w], 1.0, 0.25)
        assert np.allclose(pts[-1, :2], goals[n, :2], atol=1e-6)
        assert (curvature_per_m(pts[:, :2]) <= 1.0 * 1.02).all()


def test_recommended_wp_radius():
    # the upload's own rule (mtusp.vehicle.waypoint_radius_m): within the clearance, half the
    # shortest leg, 0.25..0.5 m
    assert recommended_wp_radius_m(CAR) == pytest.approx(0.25)
    assert recommended_wp_radius_m(VehicleModel(), np.array([[0, 0], [1, 0], [1, 3.0]])) == pytest.approx(0.25)
    wide = VehicleModel(clearance_m=1.0)
    assert recommended_wp_radius_m(wide, np.array([[0, 0], [10, 0.0]])) == pytest.approx(0.5)
    assert recommended_wp_radius_m(wide, np.array([[0, 0], [0.7, 0.0], [5, 0]])) == pytest.approx(0.35)


# -- through plan() ------------------------------------------------------------------------------

def test_plan_shapes_the_paths_for_the_vehicle_and_checks_what_is_driven():
    import mtusp
    from mtusp.carsites import car_sites

    area = mtusp.random_area((14, 14), 0.1, seed=4)
    starts = [tuple(float(t) for t in area.cell_center(*np.argwhere(area.free)[0]))]
    taut = mtusp.plan(area, starts, 5.0, iterations=20, time_limit_s=None, seed=1,
                      vehicle=VehicleModel(clearance_m=0.0))
    car = VehicleModel(steering="car", turn_radius_m=0.9, clearance_m=0.2)
    result = mtusp.plan(area, starts, 5.0, iterations=20, time_limit_s=None, seed=1, vehicle=car)
    vp, tp = result.plan.vehicles[0], taut.plan.vehicles[0]
    # the car's viewpoints are chosen among the places it can reach and leave (mtusp.carsites), not the skid's
    sites = car_sites(area, area.free, 0.9, True).sites
    cells = [area.cell_of(*p) for p in vp.waypoints[list(vp.surveillance)]]
    assert all(sites[c] for c in cells) and not sites.all()
    assert result.report.coverage == 1.0
    data = result.plan.to_json()
    assert data["vehicle"] == car.to_json()
    driven = data["verification"]["driven"]
    assert driven["blocked_chords"] == 0 and driven["ok"] == (not driven["undrivable"]) == data["verification"]["ok"]
    assert result.plan.makespan_m == pytest.approx(float(np.hypot(*np.diff(vp.waypoints, axis=0).T).sum()))
    if driven["ok"]:
        assert (curvature_per_m(vp.waypoints) <= 1 / 0.9 + 1e-9).all()
    assert "driven path (car" in result.report.summary()


def test_plan_reports_a_car_that_cannot_turn_in_a_dead_end():
    import mtusp

    free = np.zeros((5, 14), dtype=bool)
    free[2, 1:13] = True
    area = Area(free, 1.0)
    result = mtusp.plan(area, [(1.5, 2.5)], 3.0, iterations=5, time_limit_s=None, seed=1, finish="start",
                        vehicle=dataclasses.replace(CAR, can_reverse=False))
    assert result.report.coverage == 1.0
    assert not result.report.ok and result.report.driven.undrivable
    assert "not drivable" in result.report.summary() and "PLAN INVALID" in result.report.summary()
    assert result.plan.to_json()["verification"]["ok"] is False
    assert result.plan.to_json()["vehicle"]["can_reverse"] is False
    # a car that may reverse drives out to the end and back in reverse
    back = mtusp.plan(area, [(1.5, 2.5)], 3.0, iterations=5, time_limit_s=None, seed=1, finish="start", vehicle=CAR)
    assert back.report.ok, back.report.summary()
    vp = back.plan.vehicles[0]
    assert vp.reverse and back.plan.to_json()["vehicles"][0]["reverse"] == list(vp.reverse)
    assert "can_reverse" not in back.plan.to_json()["vehicle"]


def _chord_reference(cl, p, q):
    """The chord's nearest blocked square by whole-array numpy: the code the compiled one replaced (which
    summed the squared length with ``np.dot``, last-bit different at times; here as the kernel sums it)."""
    k = cl.k
    h, w = cl.free.shape
    c0, c1 = max(int(np.floor(min(p[0], q[0]))) - k, -1), min(int(np.floor(max(p[0], q[0]))) + k, w)
    r0, r1 = max(int(np.floor(min(p[1], q[1]))) - k, -1), min(int(np.floor(max(p[1], q[1]))) + k, h)
    if c0 > c1 or r0 > r1:
        return cl.reach + 1.0, p, p
    rr, cc = np.nonzero(cl.blocked[r0 + 1:r1 + 2, c0 + 1:c1 + 2])
    cs, rs = (cc + c0).astype(float), (rr + r0).astype(float)
    if len(cs) == 0:
        return cl.reach + 1.0, p, p
    best = (np.inf, p, p)
    for e in (p, q):
        ox, oy = np.clip(e[0], cs, cs + 1), np.clip(e[1], rs, rs + 1)
        d = np.hypot(ox - e[0], oy - e[1])
        i = int(np.argmin(d))
        if d[i] < best[0]:
            best = (float(d[i]), np.array([ox[i], oy[i]]), e)
    cx, cy = np.concatenate([cs, cs + 1, cs, cs + 1]), np.concatenate([rs, rs, rs + 1, rs + 1])
    dvec = q - p
    ll = float(dvec[0] * dvec[0] + dvec[1] * dvec[1])
    t = np.zeros(len(cx)) if ll == 0 else np.clip(((cx - p[0]) * dvec[0] + (cy - p[1]) * dvec[1]) / ll, 0, 1)
    mx, my = p[0] + t * dvec[0], p[1] + t * dvec[1]
    d = np.hypot(cx - mx, cy - my)
    i = int(np.argmin(d))
    if d[i] < best[0]:
        best = (float(d[i]), np.array([cx[i], cy[i]]), np.array([mx[i], my[i]]))
    return best


def test_compiled_chord_clearance_agrees_with_the_array_version():
    """``Clearance.chord`` (compiled) gives the distance and both nearest points the whole-array
    computation gives, on random grids and chords (points, lattice-aligned and anywhere, near the edge)."""
    rng = np.random.default_rng(3)
    for trial in range(30):
        free = rng.random((14, 11)) > 0.25
        cl = Clearance(free, float(rng.uniform(0.5, 4)))
        for _ in range(40):
            p = rng.uniform(-0.5, 11.5, size=2) if trial % 2 else rng.integers(0, 24, size=2) / 2.0
            q = p if rng.random() < 0.1 else p + rng.uniform(-3, 3, size=2)
            got, want = cl.chord(p, q), _chord_reference(cl, p, q)
            assert got[0] == want[0] and (got[1] == want[1]).all() and (got[2] == want[2]).all(), (p, q, got, want)


def _points_reference(cl, uv):
    """Each point's clearance by whole-array numpy: the code the compiled ``Clearance.points`` replaced."""
    k = cl.k
    offs = np.arange(-k, k + 1)
    dr, dc = (a.ravel() for a in np.meshgrid(offs, offs, indexing="ij"))
    h, w = cl.free.shape
    u, v = uv[:, 0:1], uv[:, 1:2]
    c = np.floor(u).astype(np.int64) + dc[None, :]
    r = np.floor(v).astype(np.int64) + dr[None, :]
    blk = cl.blocked[np.clip(r, -1, h) + 1, np.clip(c, -1, w) + 1]
    dx = np.maximum(np.maximum(c - u, 0.0), u - (c + 1))
    dy = np.maximum(np.maximum(r - v, 0.0), v - (r + 1))
    d = np.where(blk, np.hypot(dx, dy), np.inf)
    return np.minimum(cl.reach + 1.0, d.min(axis=1, initial=np.inf))


def test_compiled_point_clearance_agrees_with_the_array_version():
    """``Clearance.points`` (compiled) gives the distances the whole-array computation gives, bit for bit,
    on random grids and points (on the lattice, anywhere, outside the map)."""
    rng = np.random.default_rng(4)
    for trial in range(30):
        free = rng.random((13, 17)) > 0.3
        cl = Clearance(free, float(rng.uniform(0.5, 4)))
        uv = rng.uniform(-1.5, 18.5, size=(60, 2)) if trial % 2 else rng.integers(-2, 36, size=(60, 2)) / 2.0
        got, want = cl.points(uv), _points_reference(cl, uv)
        assert (got == want).all(), (uv[got != want], got[got != want], want[got != want])
    assert Clearance(np.ones((3, 3), dtype=bool), 1.0).points(np.zeros((0, 2))).shape == (0,)
