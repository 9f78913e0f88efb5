"""The vehicle bridge: one per rover, MAVLink on one side, Zenoh on the other.

It owns the MAVLink link to the rover's autopilot (``mission_io.MavLink``),
publishes a :class:`~fleet.records.VehicleStatus` on
``mtusp/fleet/<v>/status`` at ``status_hz``, holds the liveliness token
``mtusp/fleet/<v>/alive`` while the autopilot's heartbeat is fresh, forwards
raw MAVLink frames on ``mtusp/fleet/<v>/mavlink`` (for the log), and serves
mission assignments on ``mtusp/fleet/<v>/mission``: upload through
``mission_io`` (verified), optionally start, then reply with an
:class:`~fleet.records.AssignmentReply`. A long mission for a skid-steered or car-like
ArduPilot rover goes up as a first window, the rover starts on it, and the
whole mission follows while it drives (:mod:`fleet.window`).
"""

from __future__ import annotations

import logging
import queue
import struct
import threading
import time
from dataclasses import dataclass, replace
from typing import Callable

from fleet import keys
from fleet.errors import FleetError, RecordError
from fleet.records import Assignment, AssignmentReply, VehicleStatus
from fleet.window import first_items
from fleet.zconfig import ZenohSettings, open_session
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour

log = logging.getLogger(__name__)
SILENT_SAY_S = 5.0  # how often a bridge with no heartbeat yet says so in its log

STEP_RETRIES = 8
"""Resends of one mission-protocol step before an upload, command or parameter exchange gives up:
at 20 % loss each way a step fails 36 % of the time, and with 3 resends about half the uploads of
20 items (verified) gave up on some step; with 8, one step in 10 000 does."""

HEARTBEAT_SPAN = 3.0
"""On a lossy link an autopilot whose other messages still come within the heartbeat timeout
stays fresh until its last HEARTBEAT is this many timeouts old (at 1 Hz and 20 % loss, one
heartbeat in five is lost: a 1.5 s timeout alone would drop the rover every few seconds)."""

MAVLINK_HEADER = struct.Struct("<cq")  # direction b"I"/b"O", t_ns; then the raw frame
NOT_STARTED = "not_started"  # the hold of a rover whose mission went up without a start (Assignment.held)


def pack_mavlink(direction: str, raw: bytes, t_ns: int) -> bytes:
    """Frame one raw MAVLink message for ``mtusp/fleet/<v>/mavlink``.

    ``direction`` is as seen by the bridge: "out"/"tx" towards the autopilot, else "in".
    """
    d = b"O" if str(direction).lower() in ("out", "tx", "o", "send", "sent") else b"I"
    return MAVLINK_HEADER.pack(d, int(t_ns)) + bytes(raw)


def unpack_mavlink(payload: bytes) -> tuple[str, int, bytes]:
    """(direction "rx"/"tx" as the run log names it, t_ns, raw) from a ``mtusp/fleet/<v>/mavlink`` payload."""
    if len(payload) < MAVLINK_HEADER.size:
        raise RecordError(f"mavlink payload of {len(payload)} bytes is too short")
    d, t_ns = MAVLINK_HEADER.unpack_from(payload)
    return ("tx" if d == b"O" else "rx"), t_ns, bytes(payload[MAVLINK_HEADER.size:])


@dataclass(frozen=True)
class BridgeConfig:
    """Everything one bridge needs. ``url`` is a pymavlink connection string."""

    vehicle: str
    url: str
    sysid: int
    origin_lat_deg: float
    origin_lon_deg: float
    origin_alt_m: float = 0.0
    bearing_deg: float = 90.0
    flavour: Flavour = DEFAULT_FLAVOUR
    status_hz: float = 5.0
    heartbeat_timeout_s: float = 1.5
    upload_timeout_s: float = 0.5  # per protocol step (mission_io resends up to 3 times)
    forward_mavlink: bool = True
    zenoh: ZenohSettings = ZenohSettings()
    vehicle_model: object | None = None
    """The plans' :class:`mtusp.vehicle.VehicleModel`: before an upload the rover's navigation parameters
    are set as it needs (``mission_io.navsettings``); None leaves them alone."""
    keep_params: bool = False
    """With a vehicle model: change no parameter, log a warning for each one that differs."""
    on_end: str = "hold"
    """What the rover does when its run ends (:mod:`fleet.onend`, :class:`mission_io.endings.OnEnd`)."""
    on_end_grace_s: float = 5.0
    """How long the coordinator's liveliness token may be gone before the run counts as ended."""
    first_window: bool = True
    """A long mission of an ArduPilot rover (skid or car) goes up as a first window and the rest while it
    drives (:mod:`fleet.window`); False: every mission goes up whole before the start."""

    def __post_init__(self) -> None:
        keys.check_vehicle_id(self.vehicle)
        object.__setattr__(self, "flavour", Flavour(self.flavour))
        if not 1 <= int(self.sysid) <= 255:
            raise ValueError(f"sysid {self.sysid} must be 1..255")
        if not 0.5 <= self.status_hz <= 100:
            raise ValueError(f"status_hz {self.status_hz} must be between 0.5 and 100")
        if not self.heartbeat_timeout_s > 0:
            raise ValueError(f"heartbeat_timeout_s {self.heartbeat_timeout_s} must be > 0")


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


class VehicleBridge:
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
            self._session = open_session(cfg.zenoh)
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

        self._end = EndWatch(s, self._on_end, grace_s=cfg.on_end_grace_s)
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
                    log.warning("%s heartbeat lost: liveliness token released", cfg.vehicle)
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
            update_fields(st.fields, msg, self.frame)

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
                held=st.held is not None, heard_sysids=self._other_systems(), **st.fields,
            )

    def _other_systems(self) -> tuple[int, ...]:
        link = self._link
        return tuple(s for s in link.systems() if s != self.config.sysid) if link is not None else ()

    # -- missions -----------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            query = self._jobs.get()
            if query is None:
                return
            # A newer assignment queued behind this one supersedes it.
            while not self._jobs.empty():
                nxt = self._jobs.get()
                if nxt is None:
                    self._jobs.put(None)
                    break
                self._reply(query, AssignmentReply(self.config.vehicle, -1, False, error="superseded"))
                query = nxt
            rest = None
            try:
                reply, rest = self._assign(query)
            except Exception as exc:  # any failure goes back to the coordinator, named
                log.exception("assignment failed")
                reply = AssignmentReply(self.config.vehicle, -1, False, error=f"{type(exc).__name__}: {exc}")
            if self._unreported:  # what was set on the rover goes with the answer, failed or not
                reply = replace(reply, params_changed=tuple(self._unreported))
                self._unreported = []
            self._reply(query, reply)
            if rest is not None:
                try:
                    rest()
                except Exception:  # the worker goes on serving; the rover drives what it holds
                    log.exception("%s: uploading the rest of the mission failed", self.config.vehicle)

    def _reply(self, query, reply: AssignmentReply) -> None:
        try:
            query.reply(query.key_expr, reply.to_json())
        except Exception as exc:
            log.warning("cannot reply to assignment: %s", exc)
        finally:
            query.drop()

    def _assign(self, query) -> tuple[AssignmentReply, Callable[[], None] | None]:
        """Upload (verified) and start the assignment's mission, or its first window of it
        (:mod:`fleet.window`), by :func:`mission_io.handover.hand_over`; the reply, and what uploads
        the rest while the rover drives."""
        from mission_io.handover import hand_over

        cfg = self.config
        payload = query.payload.to_bytes() if query.payload is not None else b""
        a = Assignment.from_json(payload)
        if a.vehicle != cfg.vehicle:
            raise RecordError(f"assignment for {a.vehicle!r} sent to bridge {cfg.vehicle!r}")
        held = self._held
        if held is not None and held[0] == payload:  # sent again: our answer was lost on the way
            log.info("%s: plan v%d sent again: already held, not uploaded again", cfg.vehicle, a.plan_version)
            return replace(held[1], upload_ns=0), None
        self._held = None
        self._end.rearm()        # a mission for a run: its end acts on the rover
        t0 = time.monotonic_ns()
        mission, head, wmap, last = self._missions(a)
        with self._state.lock:  # until the new mission is in, reached items map to nothing
            self._state.waypoint_of_seq = {}
            self._state.last_seq = -1
            self._state.mission_items = 0
        done = hand_over(self._link, cfg.sysid, head, vehicle=cfg.vehicle, timing=self._timing(),
                         settings=lambda: self._apply_nav(a), start=a.start, restart_held=True,
                         on_uploaded=lambda d: self._installed(a, wmap, last, len(head.items), d.held),
                         fence=lambda: self._fences.ensure(self._link, cfg.sysid, a, self.frame, vehicle=cfg.vehicle,
                                                           timeout_s=cfg.upload_timeout_s))
        self.uploads += 1
        dt = time.monotonic_ns() - t0
        if head is mission:
            log.info("%s: plan v%d uploaded (%d items) in %.0f ms", cfg.vehicle, a.plan_version,
                     len(mission.items), dt / 1e6)
        else:
            log.info("%s: plan v%d: first %d of %d items uploaded in %.0f ms; the rest goes up while it drives",
                     cfg.vehicle, a.plan_version, len(head.items), len(mission.items), dt / 1e6)
        reply = AssignmentReply(cfg.vehicle, a.plan_version, True, items=len(mission.items), started=done.started,
                                upload_ns=dt, first_items=len(head.items))
        self._held = (payload, reply)
        rest = None if head is mission else (
            lambda: self._extend(mission, a.plan_version, len(head.items), done.started))
        return reply, rest

    def _timing(self):
        """Every protocol step of a mission hand-over: ``upload_timeout_s``, :data:`STEP_RETRIES` resends."""
        from mission_io.handover import StepTiming

        return StepTiming(self.config.upload_timeout_s, STEP_RETRIES, 3.0)

    def _missions(self, a: Assignment):
        """The assignment's whole mission, what goes up before the start (all of it, or its first
        window: :func:`fleet.window.first_items`), item seq -> plan waypoint, and its last seq."""
        from mission_io import plan_to_missions
        from mission_io.items import Mission

        cfg = self.config
        mission = plan_to_missions(a.plan(), self.frame, cfg.flavour)[cfg.vehicle]
        wmap, last = waypoint_map(mission, len(a.waypoints_xy))
        model = cfg.vehicle_model
        first = len(mission.items) if not cfg.first_window else first_items(
            len(mission.items), wmap, a.waypoints_xy, flavour=cfg.flavour,
            steering=getattr(model, "steering", None), speed_m_s=getattr(model, "speed_m_s", None))
        head = mission if first == len(mission.items) else Mission(
            mission.vehicle_id, mission.flavour, mission.items[:first], mission.home, home_alt_m=mission.home_alt_m)
        return mission, head, wmap, last

    def _installed(self, a: Assignment, wmap: dict[int, int], last: int, items: int, held: bool) -> None:
        """The assignment's mission (its first ``items``) is on the rover: reached items map to its waypoints."""
        with self._state.lock:
            st = self._state
            st.plan_version = a.plan_version
            st.waypoint_of_seq = wmap   # of the whole mission: "finished" is its last item, not the window's
            st.last_seq = last
            st.waypoint_reached = -1
            st.finished = False
            st.mission_items = items
            st.fields.pop("mission_item_reached", None)
            if a.start or held:
                st.held = None  # started: no longer held
            elif a.held:
                st.held = NOT_STARTED  # held before its start: a resume starts it

    def _extend(self, mission, version: int, first: int, started: bool) -> None:
        """Upload the whole of ``mission`` (verified) over its first ``first`` items while the rover
        drives them. A newer assignment waiting drops it (that one holds the rover and replaces
        the mission). A rover that reached the window's end before the rest was in stops there
        ("Mission Complete"): it is started again from the first item it lacked."""
        from mission_io import start_mission, upload_mission

        cfg = self.config
        t0 = time.monotonic_ns()
        self._until_under_way(version, started)
        for attempt in (1, 2, 3):
            if not self._jobs.empty() or self._stop.is_set():
                log.info("%s: plan v%d: the rest of the mission is not uploaded: a newer assignment waits",
                         cfg.vehicle, version)
                return
            try:
                upload_mission(self._link, cfg.sysid, mission, timeout_s=cfg.upload_timeout_s, retries=STEP_RETRIES,
                               verify=True, vehicle=cfg.vehicle, on_failure="leave")
                break
            except Exception as exc:  # the rover drives what it has; the stall monitor sees it stop
                level = logging.ERROR if attempt == 3 else logging.WARNING
                log.log(level, "%s: plan v%d: uploading the rest of the mission failed (attempt %d of 3): %s",
                        cfg.vehicle, version, attempt, exc)
                if attempt == 3:
                    return
        with self._state.lock:
            if self._state.plan_version != version:
                return
            self._state.mission_items = len(mission.items)
            reached = self._state.fields.get("mission_item_reached", -1)
            current = self._state.fields.get("mission_seq_current", -1)
        stopped = reached >= first - 1 and current <= first - 1
        log.info("%s: plan v%d: all %d items in after %.0f ms of driving%s", cfg.vehicle, version,
                 len(mission.items), (time.monotonic_ns() - t0) / 1e6,
                 "; it had stopped at the end of the first items: started again" if stopped and started else "")
        if stopped and started:
            start_mission(self._link, cfg.sysid, timeout_s=cfg.upload_timeout_s, vehicle=cfg.vehicle,
                          flavour=cfg.flavour, first_item=first)

    def _until_under_way(self, version: int, started: bool) -> None:
        """A car's rest waits until it has reached its waypoint :data:`fleet.window.CAR_UNDER_WAY`
        (:func:`fleet.window.rest_after`; at most a minute): items received while it is still slow,
        turning onto its first legs, restart its command and loop it off its track."""
        from fleet.window import rest_after

        wait = rest_after(getattr(self.config.vehicle_model, "steering", None)) if started else -1
        deadline = time.monotonic() + 60.0
        while wait > 0 and time.monotonic() < deadline and self._jobs.empty() and not self._stop.is_set():
            with self._state.lock:
                if self._state.plan_version != version or self._state.waypoint_reached >= wait:
                    return
            self._stop.wait(0.02)

    def _command(self, query) -> None:
        """A :class:`fleet.commands.SkipCommand` (make the mission item of its waypoint current) or a
        :class:`fleet.commands.HoldCommand` (hold the rover / let it drive on)."""
        from fleet.commands import CommandReply, HoldCommand, HomeCommand, command_from_json
        from mission_io.protocol import set_current_item

        cfg = self.config
        try:
            cmd = command_from_json(query.payload.to_bytes() if query.payload is not None else b"")
            if cmd.vehicle != cfg.vehicle:
                raise FleetError(f"command for {cmd.vehicle!r} sent to bridge {cfg.vehicle!r}")
            if isinstance(cmd, HoldCommand):
                reply = CommandReply(vehicle=cfg.vehicle, ok=True, method=self._hold(cmd))
            elif isinstance(cmd, HomeCommand):
                from mission_io.endings import return_home

                return_home(self._link, cfg.sysid, timeout_s=cfg.upload_timeout_s, vehicle=cfg.vehicle,
                            flavour=cfg.flavour)
                with self._state.lock:
                    self._state.held = None
                self._end.skip("sent home")
                reply = CommandReply(vehicle=cfg.vehicle, ok=True, method="rtl")
            else:
                with self._state.lock:
                    version = self._state.plan_version
                    seq = next((s for s, k in self._state.waypoint_of_seq.items() if k == cmd.to_waypoint), None)
                if cmd.plan_version != version or seq is None:
                    raise FleetError(f"cannot skip {cfg.vehicle} to waypoint {cmd.to_waypoint} of plan "
                                     f"v{cmd.plan_version} (the rover holds plan v{version})")
                set_current_item(self._link, cfg.sysid, seq, timeout_s=cfg.upload_timeout_s, retries=STEP_RETRIES,
                                 vehicle=cfg.vehicle)
                log.info("%s: skipped to waypoint %d (item %d)", cfg.vehicle, cmd.to_waypoint, seq)
                reply = CommandReply(vehicle=cfg.vehicle, ok=True, seq=seq)
        except Exception as exc:  # any failure goes back to the coordinator, named
            reply = CommandReply(vehicle=cfg.vehicle, ok=False, error=f"{type(exc).__name__}: {exc}")
        self._reply(query, reply)

    def _hold(self, cmd) -> str:
        """Hold or resume (:mod:`mission_io.pause`); how it was done. A rover that refused the pause
        command once is held by its mode from then on; a resume of a rover held before its start
        starts its mission; a resume of a rover not held does nothing."""
        from fleet.commands import HoldAction
        from mission_io.pause import HoldMethod, pause_vehicle, resume_vehicle

        cfg = self.config
        step = dict(timeout_s=cfg.upload_timeout_s, retries=STEP_RETRIES, vehicle=cfg.vehicle, flavour=cfg.flavour)
        with self._state.lock:
            held = self._state.held
        if cmd.action == HoldAction.HOLD:
            method = held or pause_vehicle(self._link, cfg.sysid, try_pause_command=self._pause_command, **step)
            if method != NOT_STARTED:
                self._pause_command = method == HoldMethod.PAUSE_COMMAND
            log.info("%s: held (%s) %s", cfg.vehicle, getattr(method, "value", method), cmd.reason)
        elif held is None:
            return ""
        elif held == NOT_STARTED:
            from mission_io import start_mission

            start_mission(self._link, cfg.sysid, timeout_s=cfg.upload_timeout_s, vehicle=cfg.vehicle,
                          flavour=cfg.flavour)
            log.info("%s: started (it was held before its start)", cfg.vehicle)
            method = held
        else:
            method = resume_vehicle(self._link, cfg.sysid, held, **step)
            log.info("%s: resumed (%s)", cfg.vehicle, method.value)
        with self._state.lock:
            self._state.held = method if cmd.action == HoldAction.HOLD else None
        return str(getattr(method, "value", method))

    def _apply_nav(self, a: Assignment) -> None:
        """Set the rover's navigation parameters for the plans' vehicle model (once per model and
        waypoint radius); a rover that cannot drive the plan raises SteeringMismatchError."""
        from mission_io.navsettings import apply_nav_settings, shortest_leg_m, waypoint_radius_m
        from mission_io.params import VehicleParams

        cfg = self.config
        if cfg.vehicle_model is None:
            return
        min_leg = shortest_leg_m(a.waypoints_xy)
        key = (cfg.vehicle_model, waypoint_radius_m(cfg.vehicle_model, min_leg))
        if key == self._nav_key:
            return
        params = VehicleParams(self._link, cfg.sysid, vehicle=cfg.vehicle, timeout_s=cfg.upload_timeout_s, retries=STEP_RETRIES,
                               heartbeat_timeout_s=max(cfg.heartbeat_timeout_s, 3.0))
        report = apply_nav_settings(params, cfg.vehicle_model, vehicle=cfg.vehicle, min_leg_m=min_leg,
                                    keep_params=cfg.keep_params)
        self.nav_reports.append(report)
        self._unreported += [(c.name, float(c.old), float(c.new)) for c in report.changed]
        self._nav_key = key


def waypoint_map(mission, n_waypoints: int) -> tuple[dict[int, int], int]:
    """Mission item seq -> index of the plan waypoint it flies to, and the last item's seq.

    The navigation items (``MAV_CMD_NAV_WAYPOINT``, global frame) follow the plan's
    waypoints in order; ArduPilot's seq 0 is the home and maps to nothing.
    """
    from mission_io.autopilot import autopilot_for
    from mission_io.items import MAV_CMD_NAV_WAYPOINT, is_global

    out: dict[int, int] = {}
    k = 0
    home = autopilot_for(mission.flavour).home_at_seq0
    for item in mission.items:
        if home and item.seq == 0:
            continue
        if item.command == MAV_CMD_NAV_WAYPOINT and is_global(item.frame):
            out[item.seq] = k
            k += 1
    if k != n_waypoints:
        raise FleetError(f"mission {mission.vehicle_id} has {k} waypoints, the assignment {n_waypoints}")
    return out, (mission.items[-1].seq if mission.items else -1)


# -- the bridge process: ``python -m fleet.bridge`` -------------------------------------------

def add_arguments(parser) -> None:
    """The bridge's command-line flags (``python -m fleet.bridge`` and ``mtusp bridge``)."""
    from fleet.zconfig import add_zenoh_arguments

    parser.add_argument("--vehicle", required=True, metavar="ID", help="vehicle id, e.g. ugv1")
    parser.add_argument("--url", required=True,
                        help="MAVLink URL: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial link "
                             "(/dev/ttyUSB0, serial:/dev/ttyUSB0:57600, serial:///dev/ttyUSB0:57600)")
    parser.add_argument("--sysid", type=int, default=1, metavar="ID", help="the autopilot's MAVLink system id (default 1)")
    parser.add_argument("--origin", required=True, metavar="LAT,LON[,ALT]", help="WGS84 of the map origin")
    parser.add_argument("--bearing", type=float, default=90.0, metavar="DEG",
                        help="compass bearing of the map x axis (default 90)")
    parser.add_argument("--flavour", default=DEFAULT_FLAVOUR.value, choices=[f.value for f in Flavour])
    parser.add_argument("--status-hz", type=float, default=5.0, metavar="HZ", help="status rate (default 5)")
    parser.add_argument("--heartbeat-timeout", type=float, default=1.5, metavar="S",
                        help="heartbeat older than this counts as lost (default 1.5)")
    parser.add_argument("--upload-timeout", type=float, default=0.5, metavar="S",
                        help="timeout of one mission-protocol step, resent up to 8 times (default 0.5)")
    parser.add_argument("--no-forward-mavlink", action="store_true",
                        help="do not forward raw frames for the log")
    parser.add_argument("--vehicle-model", metavar="JSON", default=None,
                        help="the plans' vehicle block as JSON (steering, robot_radius_m, clearance_m, turn_radius_m, "
                             "speed_m_s): the rover's navigation parameters are set for it before each upload")
    parser.add_argument("--keep-params", action="store_true",
                        help="with --vehicle-model: change no parameter, warn where they differ")
    parser.add_argument("--on-end", choices=("hold", "rtl", "disarm"), default="hold",
                        help="what the rover does when its run ends (finished, aborted, Ctrl-C, the coordinator gone "
                             "for --on-end-grace): hold where it is (default), RTL, or disarm")
    parser.add_argument("--on-end-grace", type=float, default=5.0, metavar="S",
                        help="how long the coordinator may be gone before the run counts as ended (default 5)")
    parser.add_argument("--whole-missions", action="store_true",
                        help="upload every mission whole before the start (default: a long mission of an "
                             "ArduPilot rover, skid or car, starts on its first items and the rest follows while it drives)")
    add_zenoh_arguments(parser)


def config_from_args(args) -> BridgeConfig:
    from fleet.zconfig import settings_from_args
    from mission_io.geodesy import parse_origin

    frame = parse_origin(args.origin, args.bearing)
    return BridgeConfig(vehicle=args.vehicle, url=args.url, sysid=args.sysid, origin_lat_deg=frame.lat_deg,
                        origin_lon_deg=frame.lon_deg, origin_alt_m=frame.alt_m, bearing_deg=frame.bearing_deg,
                        flavour=args.flavour, status_hz=args.status_hz,
                        heartbeat_timeout_s=args.heartbeat_timeout, upload_timeout_s=args.upload_timeout,
                        forward_mavlink=not args.no_forward_mavlink, zenoh=settings_from_args(args),
                        vehicle_model=_vehicle_model_arg(args.vehicle_model), keep_params=args.keep_params,
                        first_window=not args.whole_missions, on_end=args.on_end, on_end_grace_s=args.on_end_grace)


def _vehicle_model_arg(text: str | None):
    if text is None:
        return None
    import json

    from mission_io.navsettings import model_from_plan

    try:
        return model_from_plan({"vehicle": json.loads(text)})
    except json.JSONDecodeError as exc:
        raise ValueError(f"--vehicle-model is not JSON ({exc.msg})") from None


def command_line(cfg: BridgeConfig) -> list[str]:
    """The flags that start a bridge process for ``cfg`` (the inverse of :func:`config_from_args`)."""
    args = ["--vehicle", cfg.vehicle, "--url", cfg.url, "--sysid", str(cfg.sysid),
            f"--origin={cfg.origin_lat_deg!r},{cfg.origin_lon_deg!r},{cfg.origin_alt_m!r}",  # "=": a negative latitude is not an option
            "--bearing", repr(cfg.bearing_deg), "--flavour", cfg.flavour,
            "--status-hz", repr(cfg.status_hz), "--heartbeat-timeout", repr(cfg.heartbeat_timeout_s),
            "--upload-timeout", repr(cfg.upload_timeout_s)]
    if not cfg.forward_mavlink:
        args.append("--no-forward-mavlink")
    if cfg.vehicle_model is not None:
        import json

        args += ["--vehicle-model", json.dumps(cfg.vehicle_model.to_json(), separators=(",", ":"))]
    if not cfg.first_window:
        args.append("--whole-missions")
    if cfg.keep_params:
        args.append("--keep-params")
    if cfg.on_end != "hold" or cfg.on_end_grace_s != 5.0:
        args += ["--on-end", cfg.on_end, "--on-end-grace", repr(cfg.on_end_grace_s)]
    return args + cfg.zenoh.to_args()


def serve(cfg: BridgeConfig, announce=lambda line: None, exit_with_parent: bool = False) -> None:
    """Run one bridge until SIGTERM/SIGINT; ``announce`` gets one line when it is up and when it stops.

    With ``exit_with_parent`` the bridge also stops when the process that started it is gone,
    whatever ended it (SIGKILL and the OOM killer included): a bridge never outlives its run.
    """
    import os
    import signal

    bridge = VehicleBridge(cfg)
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, lambda *_: bridge.stop())
    if exit_with_parent:
        parent = os.getppid()

        def watch_parent() -> None:
            while os.getppid() == parent:
                time.sleep(0.25)
            log.warning("bridge %s: the process that started it is gone; stopping", cfg.vehicle)
            bridge.stop()

        threading.Thread(target=watch_parent, name="parent-watch", daemon=True).start()
    ready = threading.Event()
    threading.Thread(target=lambda: ready.wait() and announce(f"bridge {cfg.vehicle} up ({cfg.url})"),
                     daemon=True).start()
    bridge.run(ready)
    announce(f"bridge {cfg.vehicle} stopped")


def main(argv: list[str] | None = None) -> int:
    """``python -m fleet.bridge``: one vehicle bridge; bad input is one line and exit 2."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="python -m fleet.bridge",
                                     description="One vehicle bridge: MAVLink to one autopilot <-> Zenoh.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output on stderr")
    parser.add_argument("--exit-with-parent", action="store_true",
                        help="stop when the process that started this bridge is gone (used by mtusp run/demo)")
    add_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2),
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        serve(config_from_args(args), announce=lambda line: print(line, flush=True),
              exit_with_parent=args.exit_with_parent)
    except (ValueError, OSError, LookupError, RuntimeError, TimeoutError) as exc:
        print(f"fleet.bridge: error: {' '.join(str(exc).split()) or type(exc).__name__}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
