"""How a SITL rover stopped when it was paused, from what its autopilot reported, and the bound a
stop must keep by principle.

Rover's HOLD cuts the throttle and centres the steering (it does not brake), so a rover driving at
``v`` when the command leaves goes on at ``v`` until the autopilot has switched (``obey_s``, the
command to HOLD in its heartbeat), then slows by its own drag until it stands (``stop_s``). SITL's
skid rover slows as ``dv/dt = -v / tau`` (``tau`` = its top speed over its top acceleration, 4 m/s
over 14 m/s^2: 0.29 s), so it stops within about ``v * (obey + tau)``; a real rover by its motors'
braking. Nothing drives it faster than ``v`` meanwhile, so the distance from the command to the
stop is at most ``v * (obey_s + stop_s)``, and the stop must end within ``v / a + lag_s``: ``a`` the
deceleration limit the rover's parameters give its speed controller (ATC_DECEL_MAX, 0: ATC_ACCEL_MAX),
``lag_s`` the telemetry's own delay (positions at 10 Hz, the EKF's GPS delay). Once stopped it stands.
All times in SITL's seconds (wall seconds times its speed-up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

STOPPED_M_S = 0.1          # a reported ground speed below this is standing (the EKF's velocity noise is ~0.04 m/s)
TELEMETRY_LAG_S = 0.5      # SITL seconds between the autopilot slowing and its reports showing it
POSITION_NOISE_M = 0.1     # how far a standing SITL rover's reported position may wander in 15 s (seen: 0.02-0.04 m)


@dataclass(frozen=True)
class Stop:
    vehicle: str
    speed_m_s: float
    """Its reported ground speed at the command."""
    obey_s: float
    """From its last report before the command to HOLD in its heartbeat (SITL s)."""
    stop_s: float | None
    """HOLD in its heartbeat to its first report under :data:`STOPPED_M_S` (SITL s); None: it never stopped."""
    stop_m: float
    """From its last position before the command to where it stopped."""
    still_m: float
    """The farthest it was, after it stopped, from where it stopped."""

    def bound_m(self) -> float:
        """The most it may travel from the command to its stop: ``v * (obey + stop)`` plus the noise."""
        return self.speed_m_s * (self.obey_s + (self.stop_s or 0.0)) + POSITION_NOISE_M

    def stop_limit_s(self, decel_m_s2: float) -> float:
        """How long the stop may take at the deceleration ``decel_m_s2``: ``v / a`` plus the telemetry's lag."""
        return self.speed_m_s / decel_m_s2 + TELEMETRY_LAG_S

    def problems(self, decel_m_s2: float) -> list[str]:
        """What breaks the bounds ('' none)."""
        out = []
        if self.stop_s is None or self.stop_s > self.stop_limit_s(decel_m_s2):
            out.append(f"{self.vehicle}: stop took {self.stop_s} s, more than v/a + lag = {self.stop_limit_s(decel_m_s2):.2f} s")
        if self.stop_m > self.bound_m():
            out.append(f"{self.vehicle}: went {self.stop_m:.3f} m to its stop, more than v (obey + stop) = {self.bound_m():.3f} m")
        if self.still_m > POSITION_NOISE_M:
            out.append(f"{self.vehicle}: moved {self.still_m:.3f} m after it stopped")
        return out


def stop_of(vehicle: str, recorder, sent_s: float, until_s: float, speedup: float, hold_mode: int) -> Stop:
    """The stop of the rover ``recorder`` (a :class:`tests.sitl.drive.TrackRecorder`) after a pause sent
    at ``sent_s`` (monotonic), from its reports until ``until_s``."""
    fixes = recorder.fixes_xy(sent_s - 2.0)
    before = [f for f in fixes if f[0] <= sent_s]
    after = [f for f in fixes if sent_s < f[0] <= until_s]
    held_at = next((t for t, mode in list(recorder.modes) if t >= sent_s and mode == hold_mode), None)
    if not before or not after or held_at is None:
        raise AssertionError(f"{vehicle}: no position before and after the pause, or no HOLD heartbeat")
    t0, x0, y0, v0 = before[-1]
    stopped = next((f for f in after if f[0] >= held_at and f[3] < STOPPED_M_S), None)
    if stopped is None:
        return Stop(vehicle, v0, (held_at - t0) * speedup, None, math.hypot(after[-1][1] - x0, after[-1][2] - y0), 0.0)
    ts, xs, ys, _ = stopped
    still = max(math.hypot(x - xs, y - ys) for t, x, y, _ in after if t >= ts)
    return Stop(vehicle, v0, (held_at - t0) * speedup, (ts - held_at) * speedup, math.hypot(xs - x0, ys - y0), still)
