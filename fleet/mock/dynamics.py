"""How the mock rover drives between waypoints, modelled on ArduPilot Rover 4.7's navigation.

The chain is the one Rover runs (``AR_WPNav``, ``AR_PosControl``, ``AR_AttitudeControl``),
re-implemented from its description, not copied:

1. **Path.** Each leg (origin to destination) is a rest-to-rest speed profile limited by the
   waypoint speed, WP_ACCEL (0: ATC_ACCEL_MAX) and a jerk equal to the acceleration (WP_JERK 0).
   When the next waypoint is known and the corner does not call for a pivot, the waypoint is
   "fast": the next leg's profile starts while this one still decelerates, and the two add
   up, so the target slows for the corner and cuts it. The overlap is accepted only while the
   blended corner stays inside the waypoint radius (at least TURN_RADIUS for a car), slower
   than the legs' speed and under twice the lateral acceleration limit; otherwise the next leg
   starts later (a slower, tighter corner). A fast waypoint is reached when the overlap is
   half done; a stop waypoint when the target arrived and the rover is inside WP_RADIUS or
   past the line through the waypoint square to the leg. The target's clock slows when the
   rover falls behind it.
2. **Position controller.** Velocity = PSC_POS_P (default 0.2) x position error + the target's
   velocity, capped at the speed; acceleration = PSC_VEL_P (default 1.0) x velocity error + the
   target's acceleration; its forward part sets the speed (changed at most ATC_ACCEL_MAX per
   second), its lateral part (capped at ATC_TURN_MAX_G) the turn rate, divided by the speed
   but never by less than 1 m/s. A car does not slow below sqrt(0.5 g_max TURN_RADIUS) for a turn.
3. **Vehicle.** Speed and turn rate follow their demands with a short lag; the turn rate is
   capped at ATC_STR_RAT_MAX and changes at most ATC_STR_ACC_MAX per second. Skid steering
   turns at any speed, also in place; a car's turn rate is at most speed / TURN_RADIUS
   (the SITL car: 35 degrees of steering, a 1.8 m circle), so it cannot turn in place, and below
   about 1 m/s it turns less than asked (its steering feed-forward scales with speed).
4. **Reversing** (DO_SET_REVERSE): the rover drives to its waypoints backwards, its heading
   opposite to its motion; the controllers work as forwards on the heading + 180 degrees, and
   the speed demand flips sign at the change (the rover brakes and backs up).
5. **Pivot turns** (skid only): starting a leg from rest with a heading error over
   WP_PIVOT_ANGLE, or after a corner sharper than that, the rover stops and turns in place at
   up to WP_PIVOT_RATE until it faces the waypoint within 5 degrees; the path waits meanwhile.

The path's legs and their speed profiles are :mod:`fleet.mock.legs`; the parameters, Rover's
defaults and the fitted constants (the lags, the car's low-speed steering gain) are
:mod:`fleet.mock.driveparams`. Simulated time is passed in; the model steps in ``STEP_S`` pieces.
"""

from __future__ import annotations

import math

from fleet.mock import geo
from fleet.mock.driveparams import (ACTIVE_S, CAR_STEER_GAIN_MIN, CAR_STEER_GAIN_S_M, PIVOT_ACCURACY_DEG,
                                    STEER_ACCEL_MAX_DEG_S2, STEER_ANGLE_P, STEER_RATE_MAX_DEG_S,
                                    STEER_SPEED_MIN_M_S, STEP_S, DriveParams)
from fleet.mock.legs import Leg


def _wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _toward(value: float, goal: float, step: float) -> float:
    if goal > value:
        return min(goal, value + step)
    return max(goal, value - step)


class Driver:
    """Drives a :class:`~fleet.mock.navigator.Kinematics` along waypoints; ``params()`` is read
    every step, so a changed parameter applies from the next step; a new speed
    (``kin.speed_m_s``: WP_SPEED, DO_CHANGE_SPEED) from the next leg not yet begun."""

    def __init__(self, params) -> None:
        self._params = params           # callable returning DriveParams
        self._anchor: tuple[float, float] | None = None
        self._t = 0.0
        self._last_update = -1e9
        self._prev: Leg | None = None
        self._this: Leg | None = None
        self._next: Leg | None = None
        self._next_started = False
        self._fast = False
        self._reached = True
        self._pivot = False
        self._pivot_at_next = False
        self._scaler = 1.0
        self._desired_speed = 0.0
        self._target_vel = (0.0, 0.0)
        self._dest_e7: tuple[float, float] | None = None
        self._done_e7: tuple[float, float] | None = None
        self._sign = 1.0                # -1: driving backwards (DO_SET_REVERSE 1)

    # ------------------------------------------------------------- frames
    def _local(self, lat_e7: float, lon_e7: float) -> tuple[float, float]:
        if self._anchor is None:
            self._anchor = (lat_e7, lon_e7)
        return geo.offset_ne_m(self._anchor[0], self._anchor[1], lat_e7, lon_e7)

    def _write(self, kin, north: float, east: float) -> None:
        kin.lat_e7, kin.lon_e7 = geo.move_e7(self._anchor[0], self._anchor[1], north, east)

    def set_reverse(self, kin, backwards: bool) -> None:
        """Drive backwards (or forwards again) from now on, like Rover's ``set_reversed``."""
        sign = -1.0 if backwards else 1.0
        if sign != self._sign:
            self._sign = sign
            self._desired_speed = -self._desired_speed   # the speed demand is along the motion

    @property
    def reversed(self) -> bool:
        return self._sign < 0

    def _heading(self, kin) -> float:
        """The direction of motion the controllers steer (radians): the heading, or its opposite backwards."""
        return math.radians(kin.heading_deg) + (math.pi if self._sign < 0 else 0.0)

    @property
    def pivoting(self) -> bool:
        return self._pivot

    @property
    def destination_e7(self) -> tuple[float, float] | None:
        return self._dest_e7

    # ------------------------------------------------------------ commands
    def set_destination(self, kin, dest_e7: tuple[float, float], next_e7: tuple[float, float] | None) -> None:
        """Drive to ``dest_e7``; ``next_e7`` (the waypoint after it, if the rover need not stop
        there) allows a fast waypoint. Like ``AR_WPNav::set_desired_location``."""
        p = self._params()
        pos = self._local(kin.lat_e7, kin.lon_e7)
        dest = self._local(*dest_e7)
        active = self._t - self._last_update <= ACTIVE_S
        if not active or not self._reached or self._this is None:
            heading = self._heading(kin)
            fwd = self._sign * kin.fwd_m_s
            stop = fwd ** 2 / (2.0 * p.speed_accel_m_s2) if p.speed_accel_m_s2 > 0 else 0.0
            stop = math.copysign(stop, fwd)
            origin = (pos[0] + stop * math.cos(heading), pos[1] + stop * math.sin(heading))
            self._prev = self._this = self._next = None
            self._next_started = False
            self._fast = False
            self._scaler = 1.0
            self._desired_speed = fwd
        else:
            origin = self._this.dest
            self._prev = self._this if not self._this.finished else None
        self._dest_e7 = dest_e7
        self._done_e7 = None
        self._reached = False
        if not self._fast:
            bearing = math.atan2(dest[1] - pos[1], dest[0] - pos[0])
            error = abs(math.degrees(_wrap_pi(bearing - self._heading(kin))))
            self._pivot = self._pivot_possible(p) and (error > p.pivot_angle_deg or self._pivot_at_next)
        planned = self._next
        same = planned is not None and math.hypot(planned.dest[0] - dest[0], planned.dest[1] - dest[1]) < 1e-3
        if self._fast and same:
            self._this = planned                  # the leg blended in at the corner goes on
        else:
            self._this = Leg(origin, dest, p.accel_m_s2, kin.cruise_m_s)
        self._next = None
        self._next_started = False
        self._fast = False
        self._pivot_at_next = False
        if next_e7 is not None and self._this.length_m > 1e-6:
            nxt = self._local(*next_e7)
            corner = math.degrees(_wrap_pi(math.atan2(nxt[1] - dest[1], nxt[0] - dest[0])
                                           - math.atan2(self._this.unit[1], self._this.unit[0])))
            self._pivot_at_next = self._pivot_possible(p) and abs(corner) > p.pivot_angle_deg
            if not self._pivot_at_next:
                self._next = Leg(dest, nxt, p.accel_m_s2, kin.cruise_m_s)
                self._fast = self._next.length_m > 1e-6
                if not self._fast:
                    self._next = None

    @staticmethod
    def _pivot_possible(p: DriveParams) -> bool:
        return p.skid and p.pivot_angle_deg > PIVOT_ACCURACY_DEG

    def advance(self, kin, dt_s: float) -> tuple[float, bool]:
        """Drive for up to ``dt_s``; (time used, destination reached). Stops at the arrival."""
        if self._this is None:
            return 0.0, True
        used = 0.0
        while used < dt_s - 1e-9:
            h = min(STEP_S, dt_s - used)
            self._step(kin, h)
            used += h
            if self._reached:
                self._done_e7 = self._dest_e7
                return used, True
        return used, False

    def drive_to(self, kin, dest_e7: tuple[float, float], dt_s: float) -> tuple[float, bool]:
        """Guided / RTL: drive to one point (a new point starts a new leg); (used, arrived)."""
        if self._done_e7 == dest_e7:
            self.brake(kin, dt_s)
            return dt_s, True
        if self._dest_e7 != dest_e7 or self._this is None:
            self.set_destination(kin, dest_e7, None)
        return self.advance(kin, dt_s)

    def brake(self, kin, dt_s: float) -> None:
        """Slow to a stop in a straight line (holding, mission complete)."""
        p = self._params()
        left = dt_s
        while left > 1e-9 and (abs(kin.fwd_m_s) > 1e-4 or abs(kin.yaw_rate_deg_s) > 1e-3):
            h = min(STEP_S, left)
            self._desired_speed = _toward(self._desired_speed, 0.0, p.speed_accel_m_s2 * h)
            self._move(kin, p, h, 0.0)
            left -= h
        if abs(kin.fwd_m_s) <= 1e-4:
            kin.fwd_m_s = 0.0
            kin.yaw_rate_deg_s = 0.0
            kin.vn_m_s = kin.ve_m_s = 0.0
        self._t += dt_s

    def forget(self) -> None:
        """The rover was stopped from outside (mode change, disarm): the next leg starts afresh."""
        self._desired_speed = 0.0
        self._last_update = -1e9
        self._dest_e7 = None

    # ---------------------------------------------------------------- model
    def _target(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        leg = self._this
        s, v, a = leg.state()
        pn = leg.origin[0] + s * leg.unit[0]
        pe = leg.origin[1] + s * leg.unit[1]
        vn, ve = v * leg.unit[0], v * leg.unit[1]
        an, ae = a * leg.unit[0], a * leg.unit[1]
        for other, offset in ((self._prev, True), (self._next if self._next_started else None, False)):
            if other is None:
                continue
            s2, v2, a2 = other.state()
            if offset:
                s2 -= other.length_m
            pn += s2 * other.unit[0]
            pe += s2 * other.unit[1]
            vn += v2 * other.unit[0]
            ve += v2 * other.unit[1]
            an += a2 * other.unit[0]
            ae += a2 * other.unit[1]
        return (pn, pe), (vn, ve), (an, ae)

    def _maybe_start_next(self, p: DriveParams) -> None:
        """Start the next leg while this one decelerates, if the blended corner is acceptable."""
        leg, nxt = self._this, self._next
        if not self._fast or nxt is None or self._next_started:
            return
        if leg.remaining_s > leg.profile.ramp_s + nxt.profile.ramp_s:
            return
        if leg.state()[0] < 0.5 * leg.length_m:
            return
        remaining = leg.remaining_s
        if remaining >= nxt.profile.duration_s * 0.5:
            return
        half = remaining * 0.5
        s1, v1, a1 = leg.state(leg.elapsed_s + half)
        s2, v2, a2 = nxt.state(half)
        turn_n = (s1 - leg.length_m) * leg.unit[0] + s2 * nxt.unit[0]
        turn_e = (s1 - leg.length_m) * leg.unit[1] + s2 * nxt.unit[1]
        vel = math.hypot(v1 * leg.unit[0] + v2 * nxt.unit[0], v1 * leg.unit[1] + v2 * nxt.unit[1])
        acc = math.hypot(a1 * leg.unit[0] + a2 * nxt.unit[0], a1 * leg.unit[1] + a2 * nxt.unit[1])
        radius = max(p.radius_m, 0.0 if p.skid else p.turn_radius_m)
        if (math.hypot(turn_n, turn_e) < radius and vel < min(leg.speed_m_s, nxt.speed_m_s)
                and acc < 2.0 * p.lat_accel_m_s2):
            self._next_started = True

    def _step(self, kin, dt: float) -> None:
        p = self._params()
        self._t += dt
        self._last_update = self._t
        pos = self._local(kin.lat_e7, kin.lon_e7)
        heading = self._heading(kin)
        fwd = self._sign * kin.fwd_m_s
        if self._pivot:
            self._pivot_step(kin, p, dt, pos, heading, fwd)
            return
        self._advance_target(kin, p, dt, pos, heading, fwd)
        tp, tv, ta = self._target()
        self._target_vel = tv
        self._control(kin, p, dt, pos, heading, fwd, (tp, tv, ta))
        self._check_arrival(kin, p)

    def _pivot_step(self, kin, p: DriveParams, dt: float, pos: tuple[float, float], heading: float,
                    fwd: float) -> None:
        """Stop, then turn in place toward the destination until it lies within PIVOT_ACCURACY_DEG."""
        dest = self._this.dest
        bearing = math.atan2(dest[1] - pos[1], dest[0] - pos[0])
        err = _wrap_pi(bearing - heading)
        self._desired_speed = _toward(self._desired_speed, 0.0, p.speed_accel_m_s2 * dt)
        rate = 0.0
        if abs(self._desired_speed) < 1e-6 and abs(fwd) < 0.05:
            rate = math.copysign(min(math.radians(p.pivot_rate_deg_s),
                                     _sqrt_rate(abs(err), STEER_ANGLE_P,
                                                math.radians(STEER_ACCEL_MAX_DEG_S2))), err)
            if abs(math.degrees(err)) < PIVOT_ACCURACY_DEG:
                self._pivot = False
        self._move(kin, p, dt, math.degrees(rate), pivot=True)

    def _advance_target(self, kin, p: DriveParams, dt: float, pos: tuple[float, float], heading: float,
                        fwd: float) -> None:
        """Advance the path target, slowed when the rover lags behind it; start the next leg when due."""
        tv = self._target_vel
        tv_len = math.hypot(*tv)
        target_scaler = 1.0
        if tv_len > 1e-6:
            tp, _, _ = self._target()
            dn, de = tv[0] / tv_len, tv[1] / tv_len
            track_err = (tp[0] - pos[0]) * dn + (tp[1] - pos[1]) * de
            track_vel = fwd * (math.cos(heading) * dn + math.sin(heading) * de)
            target_scaler = min(max(0.05 + (track_vel - p.pos_p * track_err) / tv_len, 0.0), 1.0)
        self._scaler += (target_scaler - self._scaler) * min(dt / 1.0, 1.0)
        tdt = self._scaler * dt
        for leg in (self._prev, self._this, self._next if self._next_started else None):
            if leg is not None:
                leg.elapsed_s += tdt
        if self._prev is not None and self._prev.finished:
            self._prev = None
        nxt = self._next
        if nxt is not None and not self._next_started and nxt.speed_m_s != kin.cruise_m_s:
            self._next = Leg(nxt.origin, nxt.dest, p.accel_m_s2, kin.cruise_m_s)  # a new speed: the next leg uses it
        self._maybe_start_next(p)

    def _control(self, kin, p: DriveParams, dt: float, pos: tuple[float, float], heading: float, fwd: float,
                 target) -> None:
        """The position controller: speed and turn-rate demands toward the target, then the vehicle's response."""
        tp, tv, ta = target
        vn = p.pos_p * (tp[0] - pos[0]) + tv[0]
        ve = p.pos_p * (tp[1] - pos[1]) + tv[1]
        vlen = math.hypot(vn, ve)
        speed_max = max(kin.cruise_m_s, 0.05)
        if vlen > speed_max:
            vn, ve, vlen = vn * speed_max / vlen, ve * speed_max / vlen, speed_max
        ch, sh = math.cos(heading), math.sin(heading)
        an = p.vel_p * (vn - fwd * ch) + ta[0]
        ae = p.vel_p * (ve - fwd * sh) + ta[1]
        lat = -an * sh + ae * ch
        turn_speed_min = 0.0 if p.skid else math.sqrt(p.lat_accel_m_s2 * 0.5 * p.turn_radius_m)
        desired = max(min(vlen, turn_speed_min), vn * ch + ve * sh)
        self._desired_speed = _toward(self._desired_speed, desired, p.speed_accel_m_s2 * dt)
        lat = min(max(lat, -p.lat_accel_m_s2), p.lat_accel_m_s2)
        rate = lat / max(abs(self._desired_speed), STEER_SPEED_MIN_M_S)
        self._move(kin, p, dt, math.degrees(rate))

    def _check_arrival(self, kin, p: DriveParams) -> None:
        """A fast waypoint is reached when its leg is done; a stop waypoint also needs the rover near or past it."""
        leg = self._this
        finished = leg.finished or (self._next_started and self._next.elapsed_s >= leg.remaining_s)
        if finished and not self._reached:
            if self._fast:
                self._reached = True
            else:
                pos = self._local(kin.lat_e7, kin.lon_e7)
                near = math.hypot(pos[0] - leg.dest[0], pos[1] - leg.dest[1]) <= p.radius_m
                past = leg.length_m > 1e-6 and ((pos[0] - leg.dest[0]) * leg.unit[0]
                                                + (pos[1] - leg.dest[1]) * leg.unit[1]) >= 0.0
                self._reached = near or past

    def _move(self, kin, p: DriveParams, dt: float, rate_deg_s: float, pivot: bool = False) -> None:
        """The vehicle's response to the speed and turn-rate demands (along the motion), then one integration
        step; backwards, the rover's own speed is the opposite of the demand."""
        kin.fwd_m_s += (self._sign * self._desired_speed - kin.fwd_m_s) * min(dt / p.speed_lag_s, 1.0)
        rate_cap = STEER_RATE_MAX_DEG_S
        if not p.skid:
            rate_cap = min(rate_cap, math.degrees(abs(kin.fwd_m_s) / max(p.turn_radius_m, 0.05)))
            # a slow car turns less than asked: its steering feed-forward (SITL: ATC_STR_RAT_FF
            # 0.75 x the full-lock rate v / 0.9 m) gives about v rad/s of turn per rad/s asked
            rate_deg_s *= min(max(CAR_STEER_GAIN_S_M * abs(kin.fwd_m_s), CAR_STEER_GAIN_MIN), 1.0)
        rate_deg_s = min(max(rate_deg_s, -rate_cap), rate_cap)
        goal = kin.yaw_rate_deg_s + (rate_deg_s - kin.yaw_rate_deg_s) * min(dt / p.turn_lag_s, 1.0)
        kin.yaw_rate_deg_s = _toward(kin.yaw_rate_deg_s, goal, STEER_ACCEL_MAX_DEG_S2 * dt)
        kin.yaw_rate_deg_s = min(max(kin.yaw_rate_deg_s, -rate_cap), rate_cap)
        kin.heading_deg = (kin.heading_deg + kin.yaw_rate_deg_s * dt) % 360.0
        heading = math.radians(kin.heading_deg)
        north, east = self._local(kin.lat_e7, kin.lon_e7)
        north += kin.fwd_m_s * math.cos(heading) * dt
        east += kin.fwd_m_s * math.sin(heading) * dt
        self._write(kin, north, east)
        kin.vn_m_s = kin.fwd_m_s * math.cos(heading)
        kin.ve_m_s = kin.fwd_m_s * math.sin(heading)


def _sqrt_rate(error: float, p_gain: float, accel_max: float) -> float:
    """A square-root controller: proportional near zero, limited by a deceleration further out."""
    linear = accel_max / (p_gain * p_gain)
    if error <= linear:
        return p_gain * error
    return math.sqrt(2.0 * accel_max * (error - linear / 2.0))
