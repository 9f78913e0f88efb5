"""One simulated rover: commands, modes, driving, telemetry streams.

A :class:`Rover` is driven from outside: ``handle(msg, now_s)`` for every
MAVLink message addressed to it and ``service(now_s)`` on a timer; it returns
the wall-clock time it next needs servicing, so the process sleeps in between.
All output goes through ``mav`` (a pymavlink ``MAVLink`` encoder whose file is
the link), which also signs it when a key is configured.
"""

from __future__ import annotations

import logging
import time

from fleet.mock import messages
from fleet.mock import modes as md
from fleet.mock.fence import FenceServer, breached, clearance_m, closest_rally_or_home
from fleet.mock.dynamics import Driver
from fleet.mock.mission import MissionServer
from fleet.mock.navigator import RUNNING, STOPPED, Kinematics, Navigator
from fleet.mock.params import ParamTable
from fleet.mock.spec import RoverSpec
from fleet.mock.streams import Streams

log = logging.getLogger(__name__)

# MAVLink numbers used here
MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED, MAV_RESULT_FAILED = 0, 2, 3, 4
SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 4, 5, 6

_INITIALISING_MAX_S = 2.5
CONTACT_STEP_S = 0.1   # wall seconds between steps of a moving rover that shares a world


class Rover:
    """The simulated vehicle behind one system id."""

    def __init__(self, spec: RoverSpec, mav, *, start_s: float | None = None) -> None:
        self.spec = spec
        self.mav = mav
        self.personality = spec.personality   # resolved once, by the spec; its parts are handed it
        self.flavour = self.personality.flavour
        self._texts: list = []
        now = time.monotonic() if start_s is None else start_s
        self._start_s = now
        self._last_step_s = now
        self.sim_s = 0.0
        self.home = (round(spec.home_lat_deg * 1e7), round(spec.home_lon_deg * 1e7), spec.home_alt_m)
        self.param_table = ParamTable.for_spec(spec)     # WP_SPEED, WP_RADIUS, SERVOn_FUNCTION ...
        self.kin = Kinematics(lat_e7=float(self.home[0]), lon_e7=float(self.home[1]), alt_m=spec.home_alt_m,
                              heading_deg=spec.heading_deg, speed_m_s=self.param_table.speed_m_s(),
                              driver=Driver(self.param_table.drive), speed_factor=spec.speed_factor)
        self.wp_speed_m_s = self.param_table.speed_m_s()   # WP_SPEED (params.py keeps it); kin.speed_m_s: the mode's
        self.armed = False
        self._now_s = now
        self._ready_at_s = now + spec.ekf_ready_s
        self._init_until_s = now + min(spec.ekf_ready_s, _INITIALISING_MAX_S)
        # Rover boots in INITIALISING, then its INITIAL_MODE (MANUAL); the PX4 flavour holds
        booting = self.personality.boots_initialising and spec.ekf_ready_s > 0
        self.mode = md.INITIALISING if booting else self.personality.boot_mode
        self._restart_texted = False
        self.mission_changed_since_start = False
        self.driven_s = 0.0
        self.battery_empty = False
        self.guided_target: tuple[float, float] | None = None
        self.mission = MissionServer(
            personality=self.personality, max_items=spec.max_items, upload_commit=spec.commit, mav=mav,
            send=self.send, text=self.statustext, home=lambda: self.home, current_nav=self._current_nav,
            on_change=self._mission_changed, ready=lambda: self.ready,
            item_interval_s=spec.upload_item_interval_ms / 1000.0 / spec.time_scale)  # simulated ms, as SITL's
        self.mission.refuse_next_upload = spec.refuse_next_upload
        self.fences = FenceServer(mav, self.send, self.statustext)
        self.fence_breached = False
        self.rtl_target: tuple[float, float] | None = None
        self.nav = Navigator(first_index=self.personality.first_mission_index,
                             acceptance_radius_m=self.param_table.radius_m(),
                             items=lambda: self.mission.items, emit=self._on_nav_event, personality=self.personality,
                             home=lambda: self.home)
        self.streams = Streams(self.personality, now)
        self._last_mission_current: tuple | None = None
        self.follow_up: list[int] = []   # messages to send right after the next COMMAND_ACK
        self.contact = None   # fleet.mock.collision.ContactWatch when the rover shares a world with others

    # ------------------------------------------------------------------ output
    def send(self, msg) -> None:
        self.mav.send(msg)

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT; like ArduPilot's text queue it goes out after the current reply."""
        log.info("sysid %d: %s", self.spec.sysid, text)
        self._texts.append(self.mav.statustext_encode(severity, text.encode("ascii", "replace")[:50]))

    def flush_texts(self) -> None:
        texts, self._texts = self._texts, []
        for msg in texts:
            self.send(msg)

    # ------------------------------------------------------------------- state
    @property
    def ready(self) -> bool:
        """GPS fix and EKF position (after ``spec.ekf_ready_s``)."""
        return self._now_s >= self._ready_at_s

    def time_boot_ms(self) -> int:
        return int(self.sim_s * 1000) & 0xFFFFFFFF

    def battery_fraction(self) -> float:
        return max(0.0, 1.0 - self.driven_s / self.spec.battery_s)

    def _current_nav(self) -> int | None:
        return self.nav.nav_index if self.nav.state in (RUNNING, STOPPED) else None

    def _mission_changed(self) -> None:
        self.mission_changed_since_start = True
        self._restart_texted = False
        self.nav.mission_changed(self.kin, self.mission.uploaded_current)
        if (self.personality.restarts_command_on_change and self.mode == md.AUTO and self.nav.running
                and not self._restart_texted):
            # ModeAuto's mission change detector fires on every stored change while driving: an
            # upload in AUTO gives one "restarted command" per item received (measured on SITL:
            # 41 for a 42-item upload), even where the command it drives to did not change.
            self.statustext(SEV_CRITICAL, "Auto mission changed, restarted command")
        self.send_mission_current()

    @property
    def collided(self) -> bool:
        """A latched collision fault (:mod:`fleet.mock.collision`) holds the rover still."""
        return self.contact is not None and self.contact.fault is not None

    def set_mode(self, mode: str, *, reason: str = "GCS", resume: bool = True) -> bool:
        """Rover::set_mode: the mode it is already in changes nothing; AUTO needs a mission;
        modes that need a position need the EKF ready; none that drives after a collision."""
        if mode == self.mode:
            return True
        if self.collided and mode in md.NEEDS_POSITION:
            self.statustext(SEV_WARNING, "Collision fault: disarm to clear it")
            self._mode_change_failed()
            return False
        if mode == md.AUTO and len(self.mission.items) <= self.nav.first_index:
            self.statustext(SEV_NOTICE, "No Mission. Can't set AUTO.")
            self._mode_change_failed()
            return False
        if mode in md.NEEDS_POSITION and not self.ready:
            self._mode_change_failed()
            return False
        previous = self.mode
        self.mode = mode
        self.kin.speed_m_s = self.wp_speed_m_s   # Mode::enter: the mode's speed starts at WP_SPEED
        if previous == md.AUTO and mode != md.AUTO:
            self.nav.stop()
        if mode == md.AUTO and resume:
            self.nav.resume(self.kin)
        if mode != md.GUIDED:
            self.guided_target = None
        if mode in (md.RTL, md.SMART_RTL):   # ModeRTL::_enter: the closest rally point or home
            self.rtl_target = closest_rally_or_home(self.fences.rally, self.kin.lat_e7, self.kin.lon_e7,
                                                    (float(self.home[0]), float(self.home[1])))
        if mode in (md.HOLD, md.MANUAL, md.ACRO, md.STEERING, md.LOITER):
            self.kin.stop()
        log.info("sysid %d: mode %s -> %s (%s)", self.spec.sysid, previous, mode, reason)
        self.send_mission_current()
        return True

    def _mode_change_failed(self) -> None:
        if self.personality.mode_change_failed_text is not None:
            self.statustext(SEV_WARNING, self.personality.mode_change_failed_text)

    def arm(self, arm: bool, force: bool = False) -> int:
        if arm:
            if self.armed:
                return MAV_RESULT_ACCEPTED      # Rover 4.7: accepted, no text
            if self.battery_empty and not force:
                self.statustext(SEV_CRITICAL, "PreArm: Battery 1 below minimum arming capacity")
                return MAV_RESULT_FAILED
            if not self.ready and not force:
                self.statustext(SEV_CRITICAL, "PreArm: AHRS: waiting for home")
                return MAV_RESULT_FAILED
            if self.mode in (md.RTL, md.SMART_RTL, md.INITIALISING) and not force:
                self.statustext(SEV_CRITICAL, "Arm: Mode not armable")
                return MAV_RESULT_FAILED
            if self._fence_on() and breached(self.fences.fence, self.kin.lat_e7, self.kin.lon_e7) and not force:
                self.statustext(SEV_CRITICAL, "PreArm: Fence: vehicle outside fence")
                return MAV_RESULT_FAILED
            self.armed = True
            if self.personality.home_at_arming:   # AP_Arming_Rover::arm: home is where the rover is armed
                self.home = (int(round(self.kin.lat_e7)), int(round(self.kin.lon_e7)), self.kin.alt_m)
            self.statustext(SEV_INFO, self.personality.armed_text)
        else:
            if self.contact is not None:
                self.contact.clear()
            if not self.armed:
                return MAV_RESULT_ACCEPTED      # Rover 4.7: accepted, no text
            self.armed = False
            self.kin.stop()
            self.statustext(SEV_INFO, self.personality.disarmed_text)
        return MAV_RESULT_ACCEPTED

    # -------------------------------------------------------------- simulation
    def resync(self, now_s: float) -> None:
        """Forget the wall-clock time that passed without simulation (after a drop)."""
        self._last_step_s = now_s

    def step(self, now_s: float) -> None:
        """Advance the simulation to wall time ``now_s`` (a stall is capped at 1 s)."""
        dt_wall = min(max(now_s - self._last_step_s, 0.0), 1.0)
        self._last_step_s = now_s
        self._now_s = max(self._now_s, now_s)
        if self.mode == md.INITIALISING and now_s >= self._init_until_s:
            self.mode = self.personality.boot_mode   # init_ardupilot done: INITIAL_MODE
        stuck = self.spec.stuck_at_s is not None and now_s - self._start_s >= self.spec.stuck_at_s
        left = dt_wall * self.spec.time_scale
        piece = 0.1 if self._fence_on() else 1.0   # Rover checks its fence at 10 Hz
        while left > 1e-9:      # pieces of at most 1 s simulated, so the battery runs out on time
            dt = min(left, piece)
            left -= dt
            self._advance(dt, stuck)
        if self.contact is not None:
            self._check_contact(now_s)

    def _check_contact(self, now_s: float) -> None:
        new = self.contact.step(now_s, (self.kin.lat_e7, self.kin.lon_e7))
        if new is None:
            return
        fault, (self.kin.lat_e7, self.kin.lon_e7) = new
        self.kin.stop()
        self.statustext(SEV_CRITICAL, fault.text())
        if self.mode != md.HOLD:
            self.set_mode(md.HOLD, reason="collision")

    def _advance(self, dt: float, stuck: bool) -> None:
        self.sim_s += dt
        can_move = self.armed and not self.battery_empty and not stuck and not self.collided
        before = (self.kin.lat_e7, self.kin.lon_e7)
        if self.mode == md.AUTO:
            self.nav.step(self.kin, dt, can_move)
        elif self.mode in (md.RTL, md.SMART_RTL):
            self._drive_to(self.rtl_target or (float(self.home[0]), float(self.home[1])), dt, can_move)
        elif self.mode == md.GUIDED and self.guided_target is not None:
            self._drive_to(self.guided_target, dt, can_move)
        else:
            self.kin.stop()
        if (self.kin.lat_e7, self.kin.lon_e7) != before and self._avoid_fence(before):
            self.kin.lat_e7, self.kin.lon_e7 = before
            self.kin.stop()
        if (self.kin.lat_e7, self.kin.lon_e7) != before:
            self._fence_check()
            fast = self.spec.drain_fast_at_s is not None and self._now_s - self._start_s >= self.spec.drain_fast_at_s
            self.driven_s += dt * (self.spec.drain_fast_factor if fast else 1.0)
            if self.battery_fraction() <= 0.0 and not self.battery_empty:
                self._battery_out()

    def _drive_to(self, target: tuple[float, float], dt: float, can_move: bool) -> None:
        if not can_move:
            self.kin.stop()
            return
        _, arrived = self.kin.drive_towards(*target, self.spec.acceptance_radius_m, dt)
        if arrived:
            self.kin.stop()

    def _fence_on(self) -> bool:
        p = self.personality
        return p.has_fence_and_rally and bool(self.fences.fence) and p.fence_on(self.param_table.get)

    def _avoid_fence(self, before: tuple[float, float]) -> bool:
        """AC_Avoid with AVOID_ENABLE's fence bit: True when the step just taken would bring the rover
        closer to a fence than FENCE_MARGIN (it is undone)."""
        if not self.personality.avoids_fence or not self._fence_on() or int(self.param_table.get("AVOID_ENABLE")) & 1 == 0 or self.mode not in (
                md.AUTO, md.GUIDED, md.RTL, md.SMART_RTL, md.LOITER):
            return False
        margin = self.param_table.get("FENCE_MARGIN")
        now = clearance_m(self.fences.fence, self.kin.lat_e7, self.kin.lon_e7)
        return now < margin and now < clearance_m(self.fences.fence, *before)

    def _fence_check(self) -> None:
        """Rover::fence_check: a new breach, while armed, takes the flavour's breach action once
        (ArduPilot FENCE_ACTION, PX4 GF_ACTION: ``Personality.fence_reaction``)."""
        now = self._fence_on() and breached(self.fences.fence, self.kin.lat_e7, self.kin.lon_e7)
        new, self.fence_breached = now and not self.fence_breached, now
        if not new or not self.armed:
            return
        tries = self.personality.fence_reaction(self.param_table.get)
        if tries is None:
            self.arm(False)
            return
        for mode in tries:                  # () : report only
            if mode in self.personality.modes and self.set_mode(mode, reason="fence breached"):
                return

    def _battery_out(self) -> None:
        self.battery_empty = True
        self.statustext(SEV_CRITICAL, "Battery 1 is critical! Disarming")
        self.armed = False
        self.kin.stop()
        if self.mode != md.HOLD:
            self.set_mode(md.HOLD, reason="battery failsafe")

    def _on_nav_event(self, event: str, **f) -> None:
        if event == "start":
            self.mission_changed_since_start = False
        elif event == "nav":
            self.statustext(SEV_INFO, f"Mission: {f['index']} {f['name']}")
            self.send_mission_current()
        elif event == "reached":
            # ModeAuto::verify_nav_wp (waypoints and loiters)
            items = self.mission.items
            if f["index"] is not None and f["index"] < len(items) and items[f["index"]].command in (16, 17, 19):
                hold = f["hold_s"]
                if hold:
                    self.statustext(SEV_INFO, f"Reached waypoint #{f['index']}. Loiter for {int(hold)} seconds")
                else:
                    self.statustext(SEV_INFO, f"Reached waypoint #{f['index']}")
        elif event == "item_done":
            self.send(self.mav.mission_item_reached_encode(f["index"]))
            if f["command"] == 19:
                self.statustext(SEV_WARNING, "Finished active loiter")
        elif event == "delay":
            self.statustext(SEV_INFO, f"Delaying {int(f['seconds'])} sec")
        elif event == "complete":
            self.statustext(SEV_NOTICE, "Mission Complete")
            self.send_mission_current()
        elif event == "speed":
            self.kin.speed_m_s = f["speed_m_s"]
            self.statustext(SEV_INFO, f"speed: {f['speed_m_s']:.1f} m/s")
        elif event == "set_home":
            alt = self.kin.alt_m if f["alt_m"] is None else f["alt_m"]
            self.home = (int(f["lat_e7"]), int(f["lon_e7"]), alt)
        elif event == "restarted":
            self._restart_texted = True
            self.statustext(SEV_CRITICAL, "Auto mission changed, restarted command" if f["ok"]
                            else "Auto mission changed but failed to restart command")

    # --------------------------------------------------------------- telemetry
    def service(self, now_s: float) -> float:
        """Step the simulation, send what is due; returns the next wall time to call again."""
        self.step(now_s)
        next_s = now_s + 1.0
        upload_next = self.mission.update(now_s)
        if upload_next is not None:
            next_s = min(next_s, upload_next)
        fence_next = self.fences.update(now_s)
        if fence_next is not None:
            next_s = min(next_s, fence_next)
        if self.mode == md.INITIALISING:
            next_s = min(next_s, self._init_until_s)
        if not self.ready:
            next_s = min(next_s, self._ready_at_s)
        # GCS_MAVLINK::get_reschedule_interval_ms: streams run 4x slower while items are requested
        slow = 4.0 if self.mission.receiving else 1.0
        send, streams_next = self.streams.due(now_s, slow)
        for msg_id in send:
            self.send_message(msg_id)
        self.flush_texts()
        if self.contact is not None and (self.kin.vn_m_s or self.kin.ve_m_s or self.kin.yaw_rate_deg_s):
            next_s = min(next_s, now_s + CONTACT_STEP_S)   # a moving rover checks its contacts often
        return min(next_s, streams_next)

    def send_message(self, msg_id: int) -> bool:
        """Send message ``msg_id`` now; False if this rover cannot produce it (now)."""
        builder = messages.BUILDERS.get(msg_id)
        if builder is None:
            return False
        msg = builder(self)
        if msg is None:
            return False
        self.send(msg)
        return True

    def can_send(self, msg_id: int) -> bool:
        return msg_id in messages.BUILDERS

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> int:
        if msg_id not in messages.BUILDERS:
            return MAV_RESULT_FAILED
        self.streams.set_interval(msg_id, interval_us, now_s)
        return MAV_RESULT_ACCEPTED

    def send_mission_current(self, force: bool = False) -> None:
        """PX4: MISSION_CURRENT now if it changed (or ``force``). ArduPilot sends it on its stream
        tick only (SITL: up to a stream interval after MISSION_ITEM_REACHED), so this does nothing."""
        if not self.personality.mission_current_on_change and not force:
            return
        msg = messages.mission_current(self)
        key = (msg.seq, msg.total, msg.mission_state)
        if force or key != self._last_mission_current:
            self._last_mission_current = key
            self.send(msg)
