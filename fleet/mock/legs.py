"""The mock's path: straight legs, each a rest-to-rest speed profile (AR_WPNav's path, re-implemented).

A :class:`Profile` is limited by the speed, an acceleration and a jerk (WP_JERK 0: equal to the
acceleration); a :class:`Leg` runs one along a straight line, in metres north/east of the
driver's anchor. :mod:`fleet.mock.dynamics` blends the legs at fast waypoints and steers after them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Profile:
    """A rest-to-rest speed profile along ``length_m``: jerk-limited acceleration, cruise, mirror."""

    length_m: float
    peak_m_s: float
    jerk_s: float        # duration of each jerk phase
    const_s: float       # duration of the constant-acceleration phase
    cruise_s: float

    @property
    def ramp_s(self) -> float:
        return 2.0 * self.jerk_s + self.const_s

    @property
    def duration_s(self) -> float:
        return 2.0 * self.ramp_s + self.cruise_s

    @classmethod
    def plan(cls, length_m: float, speed_m_s: float, accel_m_s2: float, jerk_m_s3: float) -> "Profile":
        if length_m <= 1e-9:
            return cls(0.0, 0.0, 0.0, 0.0, 0.0)

        def ramp(v: float) -> tuple[float, float, float]:      # (jerk time, const time, distance)
            if v * jerk_m_s3 >= accel_m_s2 ** 2:
                tj = accel_m_s2 / jerk_m_s3
                tc = v / accel_m_s2 - tj
            else:
                tj, tc = math.sqrt(v / jerk_m_s3), 0.0
            return tj, tc, v * (2.0 * tj + tc) / 2.0

        tj, tc, d = ramp(speed_m_s)
        if 2.0 * d <= length_m:
            return cls(length_m, speed_m_s, tj, tc, (length_m - 2.0 * d) / speed_m_s)
        lo, hi = 0.0, speed_m_s
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if 2.0 * ramp(mid)[2] > length_m:
                hi = mid
            else:
                lo = mid
        tj, tc, _ = ramp(lo)
        return cls(length_m, lo, tj, tc, 0.0)

    def _ramp_at(self, t: float) -> tuple[float, float, float]:
        tj, tc = self.jerk_s, self.const_s
        if tj <= 0.0:
            return 0.0, 0.0, 0.0
        jerk = self.peak_m_s / (tj * (tj + tc))
        amax = jerk * tj
        if t <= tj:
            return jerk * t ** 3 / 6.0, jerk * t * t / 2.0, jerk * t
        v1, s1 = jerk * tj * tj / 2.0, jerk * tj ** 3 / 6.0
        if t <= tj + tc:
            u = t - tj
            return s1 + v1 * u + amax * u * u / 2.0, v1 + amax * u, amax
        v2, s2 = v1 + amax * tc, s1 + v1 * tc + amax * tc * tc / 2.0
        u = min(t - tj - tc, tj)
        return (s2 + v2 * u + amax * u * u / 2.0 - jerk * u ** 3 / 6.0, v2 + amax * u - jerk * u * u / 2.0,
                amax - jerk * u)

    def at(self, t: float) -> tuple[float, float, float]:
        """(distance, speed, acceleration) ``t`` seconds after the start."""
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if t >= self.duration_s:
            return self.length_m, 0.0, 0.0
        ramp = self.ramp_s
        if t <= ramp:
            return self._ramp_at(t)
        if t <= ramp + self.cruise_s:
            d_ramp = self.peak_m_s * ramp / 2.0
            return d_ramp + self.peak_m_s * (t - ramp), self.peak_m_s, 0.0
        s, v, a = self._ramp_at(self.duration_s - t)
        return self.length_m - s, v, -a


class Leg:
    """One straight leg of the path, in metres north/east of the driver's anchor."""

    def __init__(self, origin: tuple[float, float], dest: tuple[float, float], accel_m_s2: float,
                 speed_m_s: float) -> None:
        self.origin, self.dest = origin, dest
        dn, de = dest[0] - origin[0], dest[1] - origin[1]
        length = math.hypot(dn, de)
        self.unit = (dn / length, de / length) if length > 1e-9 else (0.0, 0.0)
        self.profile = Profile.plan(length, max(speed_m_s, 0.05), accel_m_s2, accel_m_s2)
        self.speed_m_s = speed_m_s
        self.elapsed_s = 0.0

    @property
    def length_m(self) -> float:
        return self.profile.length_m

    @property
    def remaining_s(self) -> float:
        return self.profile.duration_s - self.elapsed_s

    @property
    def finished(self) -> bool:
        return self.elapsed_s >= self.profile.duration_s

    def state(self, t: float | None = None) -> tuple[float, float, float]:
        return self.profile.at(self.elapsed_s if t is None else t)
