"""An independent separation check for the tests: the wall clock sampled, every vehicle anywhere its plan
puts it within the tolerance window (no tracks, no close pairs, no interval algebra)."""

from __future__ import annotations

import numpy as np

from mtusp.document import Plan
from mtusp.timing import positions_at


def brute_force_gaps(plan: Plan, tolerance: float, dt_s: float = 0.04, cap_s: float = 20.0) -> tuple[float, float]:
    """Least gap between bodies as timed, and within the window, by sampling the wall clock: at wall time t
    each vehicle is anywhere its plan puts it between max((1 - tol) t, t - cap) and min((1 + tol) t, t + cap)
    (plan time sampled every dt)."""
    end = max(v.finish_s for v in plan.vehicles) / (1 - tolerance) + 1.0
    walls = np.arange(0.0, end + dt_s, dt_s)
    radii = 2 * plan.vehicle.robot_radius_m
    timed = window = np.inf
    vps = plan.vehicles
    for i in range(len(vps)):
        for j in range(i + 1, len(vps)):
            d = np.hypot(*(positions_at(vps[i], walls) - positions_at(vps[j], walls)).T)
            timed = min(timed, float(d.min()) - radii)
            for t in walls:
                taus = np.arange(max((1 - tolerance) * t, t - cap_s), min((1 + tolerance) * t, t + cap_s) + dt_s, dt_s)
                pa, pb = positions_at(vps[i], taus), positions_at(vps[j], taus)
                dd = np.hypot(pa[:, None, 0] - pb[None, :, 0], pa[:, None, 1] - pb[None, :, 1])
                window = min(window, float(dd.min()) - radii)
    return timed, window


def pair_sampled_window_gap(plan: Plan, tolerance: float, dt_s: float = 0.05, cap_s: float = 20.0) -> float:
    """The least gap within the window for long plans: every pair of plan times (ta, tb), sampled every
    ``dt_s``, whose possible wall times overlap (plan time t comes between max(t / (1 + tol), t - cap) and
    min(t / (1 - tol), t + cap))."""
    early = lambda t: np.maximum(t / (1 + tolerance), t - cap_s)  # noqa: E731
    late = lambda t: np.minimum(t / (1 - tolerance), t + cap_s)  # noqa: E731
    end = max(v.finish_s for v in plan.vehicles) + dt_s
    taus = np.arange(0.0, end + dt_s, dt_s)
    radii = 2 * plan.vehicle.robot_radius_m
    least = np.inf
    vps = plan.vehicles
    for i in range(len(vps)):
        pa = positions_at(vps[i], taus)
        for j in range(i + 1, len(vps)):
            pb = positions_at(vps[j], taus)
            for k in range(0, len(taus), 500):
                ta = taus[k:k + 500, None]
                tb = taus[None, :]
                ok = (early(ta) <= late(tb)) & (early(tb) <= late(ta))
                d = np.hypot(pa[k:k + 500, None, 0] - pb[None, :, 0], pa[k:k + 500, None, 1] - pb[None, :, 1])
                least = min(least, float(np.where(ok, d, np.inf).min()) - radii)
    return least
