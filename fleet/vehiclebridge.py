"""The vehicle bridge: one per rover, MAVLink on one side, Zenoh on the other.

It owns the MAVLink link to the rover's autopilot (``mission_io.MavLink``),
publishes a :class:`~fleet.records.VehicleStatus` on
``mtusp/fleet/<v>/status`` at ``status_hz``, holds the liveliness token
``mtusp/fleet/<v>/alive`` while the autopilot's heartbeat is fresh, forwards
raw MAVLink frames on ``mtusp/fleet/<v>/mavlink`` (for the log, :mod:`fleet.mavframe`), serves
mission assignments on ``mtusp/fleet/<v>/mission`` (:mod:`fleet.bridgemissions`) and the
coordinator's commands on ``mtusp/fleet/<v>/command`` (:mod:`fleet.bridgecommands`). The process
around it is ``python -m fleet.bridge`` (:mod:`fleet.bridge`).
"""

from __future__ import annotations

import logging
import queue
import threading
import time

from fleet import keys
from fleet.bridgecommands import CommandDesk
from fleet.bridgeconfig import BridgeConfig
from fleet.bridgemissions import AssignmentDesk
from fleet.mavframe import pack_mavlink
from fleet.records import AssignmentReply, VehicleStatus
from fleet.connectivity import open_when_reachable

__all__ = ["VehicleBridge", "SILENT_SAY_S", "HEARTBEAT_SPAN"]

log = logging.getLogger("fleet.bridge")  # the bridge process's log, as before the split
SILENT_SAY_S = 5.0  # how often a bridge with no heartbeat yet says so in its log

MISSION_STATE_ACTIVE, MISSION_STATE_COMPLETE = 3, 5  # MISSION_CURRENT.mission_state (MAV_MISSION_STATE)

HEARTBEAT_SPAN = 8.0
"""On a lossy link an autopilot whose other messages still come within the heartbeat timeout
stays fresh until its last HEARTBEAT is this many timeouts old (12 s at the default). At 1 Hz and
20 % loss one heartbeat in five is lost: a 1.5 s timeout alone would drop the rover every few
seconds, and three timeouts (4.5 s, four heartbeats in a row) about once in 600 heartbeats, a
rover in every other run of three for a minute; eleven in a row, once in 50 million. An autopilot
that goes silent is still judged within the timeout, by its other messages stopping too."""


class _State:
    """The latest telemetry, updated from MAVLink callbacks under a lock."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.fields: dict = {}
        self.last_heartbeat_ns = 0          # wall clock
        self.last_heartbeat_mono = None     # monotonic seconds
        self.last_heard_mono = None         # any message from the autopilot, monotonic seconds
        self.last_position_mono = None      # monotonic seconds of the last GLOBAL_POSITION_INT
        self.plan_version = 0
        self.waypoint_of_seq: dict[int, int] = {}
        self.last_seq = -1
        self.waypoint_reached = -1
        self.finished = False
        self.mission_items = 0              # items of plan_version the rover holds (fewer while the rest goes up)
        self.held = None                    # mission_io.pause.HoldMethod while the coordinator holds it
        self.active_seen = False            # a MISSION_CURRENT said "active" since plan_version went up
        self.assigning = 0                  # the plan version being handed over now (0: none)
        self.window_end_seq = -1            # while the rest of a mission goes up (and the rover is started again
                                            # if it stopped): the seq of the last item it had before


class VehicleBridge(AssignmentDesk, CommandDesk):
    """Runs one rover's bridge until :meth:`stop` (or a fatal error)."""

    def __init__(self, config: BridgeConfig) -> None:
        from mission_io.geodesy import GeoFrame

        self.config = config
        self.frame = GeoFrame(config.origin_lat_deg, config.origin_lon_deg, config.origin_alt_m,
                              config.bearing_deg)
        self._state = _State()
        self._stop = threading.Event()
        self._jobs: queue.Queue = queue.Queue()
        self._token = None
        self._session = None
        self._link = None
        self.uploads = 0
        self._held: tuple[bytes, AssignmentReply] | None = None  # the assignment held now, as sent, and its reply
        self._nav_key = None  # (model, waypoint radius) last applied: a replan does not read them again
        self.nav_reports: list = []  # mission_io.navsettings.NavReport, one per application
        self._pause_command = True  # try MAV_CMD_DO_PAUSE_CONTINUE until the autopilot refuses it
        from fleet.fencing import FenceKeeper

        self._fences = FenceKeeper()  # the run's fence and rally point on the autopilot (fleet.fencing)
        self._unreported: list = []  # parameter changes not yet told to the coordinator (name, old, new)

    # -- life cycle ---------------------------------------------------------------------
    def stop(self) -> None:
        self._stop.set()

    def run(self, ready: threading.Event | None = None) -> None:
        """Open the link and the session, then serve until stopped."""
        from mission_io import MavLink

        cfg = self.config
        self._link = MavLink(cfg.url)
        try:
            self._link.subscribe(cfg.sysid, self._on_message)
            # a router not up yet is waited for; the rover is left as it is meanwhile
            self._session = open_when_reachable(cfg.zenoh, self._stop, who=f"bridge {cfg.vehicle}")
            if self._session is None:
                return
            try:
                self._serve(ready)
            finally:
                self._release_token()
                self._session.close()
        finally:
            self._link.close()

    def _serve(self, ready) -> None:
        cfg = self.config
        s = self._session
        status_pub = s.declare_publisher(keys.status(cfg.vehicle))
        if cfg.forward_mavlink:
            import zenoh

            mav_pub = s.declare_publisher(keys.mavlink(cfg.vehicle),
                                          congestion_control=zenoh.CongestionControl.DROP)
            self._link.add_tap(lambda direction, sysid, raw, t_ns:
                               self._forward(mav_pub, sysid, direction, raw, t_ns))
        queryable = s.declare_queryable(keys.mission(cfg.vehicle), self._jobs.put)
        commands = s.declare_queryable(keys.command(cfg.vehicle), lambda q: threading.Thread(
            target=self._command, args=(q,), name=f"bridge-{cfg.vehicle}-command", daemon=True).start())
        from fleet.onend import EndWatch
        from fleet.zconfig import effective

        self._end = EndWatch(s, self._on_end, grace_s=cfg.on_end_grace_s, upstream=effective(cfg.zenoh).upstream)
        worker = threading.Thread(target=self._work, name=f"bridge-{cfg.vehicle}-missions", daemon=True)
        worker.start()
        log.info("bridge %s up: %s sysid %d", cfg.vehicle, cfg.url, cfg.sysid)
        if ready is not None:
            ready.set()
        period = 1.0 / cfg.status_hz
        next_t = time.monotonic()
        stale_reported = False
        silent_said = time.monotonic()
        try:
            while not self._stop.is_set():
                fresh = self._heartbeat_fresh()
                if self._state.last_heartbeat_mono is None and time.monotonic() - silent_said >= SILENT_SAY_S:
                    silent_said = time.monotonic()
                    log.warning("%s", self._silence())
                if fresh and self._token is None:
                    self._token = s.liveliness().declare_token(keys.alive(cfg.vehicle))
                    log.info("%s heartbeat fresh: liveliness token declared", cfg.vehicle)
                elif not fresh and self._token is not None and stale_reported:
                    # One status has said "heartbeat lost" first: the coordinator names the autopilot
                    # as the cause, not the bridge.
                    heard = self._state.last_heard_mono
                    log.warning("%s heartbeat lost (last HEARTBEAT %s s ago, last message %s s ago): liveliness token "
                                "released", cfg.vehicle, self._heartbeat_age_s(),
                                None if heard is None else round(time.monotonic() - heard, 3))
                    self._release_token()
                stale_reported = not fresh
                status_pub.put(self.status().to_json())
                now = time.monotonic()
                next_t = max(next_t + period, now)  # no burst after a stall (SIGSTOP/SIGCONT)
                self._stop.wait(max(0.0, next_t - now))
        finally:
            self._jobs.put(None)
            worker.join(timeout=10 * cfg.upload_timeout_s + 1.0)
            self._end.fire("bridge stopping", wait=True)
            self._end.close()
            queryable.undeclare()
            commands.undeclare()

    def parent_gone(self) -> None:
        """The process that started this bridge is gone (its coordinator killed?): stop at once if the
        rover holds no mission, else once the run has ended for it (:meth:`fleet.onend.EndWatch.run_over`)."""
        end = getattr(self, "_end", None)
        cfg = self.config
        if end is not None and end.in_run():
            log.warning("bridge %s: the process that started it is gone; the rover drives on until the run ends "
                        "(a coordinator back within %.1f s takes it back, else: %s)", cfg.vehicle,
                        cfg.on_end_grace_s, cfg.on_end)
            end.run_over(self._stop)
        log.warning("bridge %s: the process that started it is gone; stopping", cfg.vehicle)
        self.stop()

    def _on_end(self, why: str) -> None:
        """The run is over for this rover: ``on_end`` (hold, rtl or disarm), acknowledged."""
        from mission_io.endings import end_vehicle

        cfg = self.config
        if not self._heartbeat_fresh():
            log.warning("%s: run ended (%s) but the autopilot is not heard: %s not sent", cfg.vehicle, why, cfg.on_end)
            return
        end_vehicle(self._link, cfg.sysid, cfg.on_end, timeout_s=cfg.upload_timeout_s, retries=3,
                    vehicle=cfg.vehicle, flavour=cfg.flavour)
        with self._state.lock:
            self._state.held = None
        log.warning("%s: run ended (%s): %s", cfg.vehicle, why, cfg.on_end)

    def _silence(self) -> str:
        """Why no liveliness token yet: no heartbeat from our system, and who is heard instead."""
        cfg = self.config
        others = self._other_systems()
        text = f"{cfg.vehicle}: no MAVLink heartbeat from system {cfg.sysid} on {cfg.url} yet"
        if others:
            return text + f"; heard system(s) {', '.join(map(str, others))} instead: a wrong --sysid?"
        return text + " (nothing heard: is the autopilot there, the URL right, the link up?)"

    def _release_token(self) -> None:
        if self._token is not None:
            try:
                self._token.undeclare()
            except Exception:  # the session may already be closing
                pass
            self._token = None

    def _forward(self, pub, sysid, direction, raw, t_ns) -> None:
        if sysid in (self.config.sysid, 0, None):
            try:
                pub.put(pack_mavlink(direction, raw, t_ns))
            except Exception as exc:  # never let logging break the link
                log.debug("mavlink forward failed: %s", exc)

    # -- telemetry ----------------------------------------------------------------------
    def _heartbeat_fresh(self) -> bool:
        """A HEARTBEAT within ``heartbeat_timeout_s``; on a lossy link (one or two heartbeats lost)
        within ``HEARTBEAT_SPAN`` times that while the autopilot's other messages still come."""
        age = self._heartbeat_age_s()
        t = self.config.heartbeat_timeout_s
        if age is None or age > HEARTBEAT_SPAN * t:
            return False
        heard = self._state.last_heard_mono
        return age <= t or (heard is not None and time.monotonic() - heard <= t)

    def _heartbeat_age_s(self) -> float | None:
        """Seconds since the autopilot's last heartbeat (None: none yet)."""
        t = self._state.last_heartbeat_mono
        return None if t is None else round(time.monotonic() - t, 3)

    def _on_message(self, msg) -> None:
        from fleet.telemetry import update_fields

        st = self._state
        kind = msg.get_type()
        with st.lock:
            if kind != "HEARTBEAT" or getattr(msg, "autopilot", 0) != 8:  # not a GCS's heartbeat
                st.last_heard_mono = time.monotonic()
            if kind == "HEARTBEAT":
                if getattr(msg, "autopilot", 0) == 8:  # MAV_AUTOPILOT_INVALID: a GCS, not the rover
                    return
                back = st.last_heartbeat_mono is None or (
                    time.monotonic() - st.last_heartbeat_mono > self.config.heartbeat_timeout_s)
                st.last_heartbeat_ns = time.time_ns()
                st.last_heartbeat_mono = time.monotonic()
                if back and self._link is not None:  # ArduPilot streams positions at 1 Hz unless asked
                    from mission_io.streams import MSG_GLOBAL_POSITION_INT, request_rates
                    request_rates(self._link, self.config.sysid, {MSG_GLOBAL_POSITION_INT: self.config.status_hz})
            elif kind == "MISSION_ITEM_REACHED":
                seq = int(msg.seq)
                st.fields["mission_item_reached"] = seq
                wp = st.waypoint_of_seq.get(seq)
                if wp is not None and wp > st.waypoint_reached:
                    st.waypoint_reached = wp
                if seq >= st.last_seq >= 0:
                    st.finished = True
                return
            if kind == "GLOBAL_POSITION_INT":
                st.last_position_mono = time.monotonic()
            elif kind == "MISSION_CURRENT":
                self._mission_state(msg)
            update_fields(st.fields, msg, self.frame)

    def _mission_state(self, msg) -> None:
        """MISSION_CURRENT (streamed, so a lost one is followed by the next): "complete" on the last
        waypoint, after "active" was seen for this mission, is its end even when the one
        MISSION_ITEM_REACHED of that waypoint was lost on the way (20 % loss: one run in five).
        Called under the state's lock."""
        st = self._state
        state = getattr(msg, "mission_state", 0)
        if state == MISSION_STATE_ACTIVE:
            st.active_seen = True
        elif state == MISSION_STATE_COMPLETE and st.active_seen and st.waypoint_of_seq and not st.finished:
            last = max(st.waypoint_of_seq)
            if int(msg.seq) >= last:
                st.finished = True
                st.waypoint_reached = max(st.waypoint_reached, st.waypoint_of_seq[last])
                log.info("%s: mission complete (MISSION_CURRENT; its last MISSION_ITEM_REACHED was not heard)",
                         self.config.vehicle)

    def status(self) -> VehicleStatus:
        """The rover's status now."""
        st = self._state
        with st.lock:
            return VehicleStatus(
                vehicle=self.config.vehicle, sysid=self.config.sysid, time_ns=time.time_ns(),
                plan_version=st.plan_version, waypoint_reached=st.waypoint_reached,
                mission_finished=st.finished, mission_items=st.mission_items, last_heartbeat_ns=st.last_heartbeat_ns,
                heartbeat_fresh=self._heartbeat_fresh(), heartbeat_age_s=self._heartbeat_age_s(),
                position_age_s=None if st.last_position_mono is None else round(time.monotonic() - st.last_position_mono, 3),
                held=st.held is not None, heard_sysids=self._other_systems(),
                assigning=st.assigning, awaiting_mission=st.fields.get("mission_item_reached", -1) >= st.window_end_seq >= 0,
                **st.fields,
            )

    def _other_systems(self) -> tuple[int, ...]:
        link = self._link
        return tuple(s for s in link.systems() if s != self.config.sysid) if link is not None else ()
