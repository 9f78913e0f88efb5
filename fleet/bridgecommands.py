"""The vehicle bridge's commands from the coordinator (``mtusp/fleet/<v>/command``): skip to a
waypoint, hold and resume, send home. :class:`CommandDesk` is the part of
:class:`fleet.vehiclebridge.VehicleBridge` that answers them (its state and link are the bridge's).
"""

from __future__ import annotations

import contextlib
import logging
import time

from fleet.bridgemissions import NOT_STARTED, STEP_RETRIES
from fleet.errors import FleetError

__all__ = ["CommandDesk"]

log = logging.getLogger("fleet.bridge")


class CommandDesk:
    """Serves ``mtusp/fleet/<v>/command`` for :class:`~fleet.vehiclebridge.VehicleBridge`."""

    def _command(self, query) -> None:
        """A :class:`fleet.commands.SkipCommand` (make the mission item of its waypoint current) or a
        :class:`fleet.commands.HoldCommand` (hold the rover / let it drive on)."""
        from fleet.commands import CommandReply, command_from_json, wait_of

        cfg = self.config
        t0 = time.monotonic()
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            cmd = command_from_json(payload)
            if cmd.vehicle != cfg.vehicle:
                raise FleetError(f"command for {cmd.vehicle!r} sent to bridge {cfg.vehicle!r}")
            wait = wait_of(payload)
            with self._link_in_time(None if wait is None else t0 + wait, cmd):
                reply = self._do(cmd)
        except Exception as exc:  # any failure goes back to the coordinator, named
            reply = CommandReply(vehicle=cfg.vehicle, ok=False, error=f"{type(exc).__name__}: {exc}")
        self._reply(query, reply)

    @contextlib.contextmanager
    def _link_in_time(self, deadline: float | None, cmd):
        """The rover's link for one command, taken only if the command can still be done before its
        sender stops waiting (``deadline``, monotonic; None: whenever): an upload may hold the link for
        seconds on a slow link, and a hold or resume done after the coordinator gave up on it would
        leave the rover other than the coordinator believes."""
        lock = self._link.target_lock(self.config.sysid)
        if deadline is None:
            got = lock.acquire()
        else:  # leave the command itself a few round trips
            need_s = 3.0 * self._link.round_trip(self.config.sysid).wait_s(self.config.upload_timeout_s)
            got = lock.acquire(timeout=max(0.0, deadline - time.monotonic() - need_s))
        if not got:
            raise FleetError(f"{self.config.vehicle}: the link is busy (a mission upload): "
                             f"{type(cmd).__name__} not done, its sender has stopped waiting")
        try:
            yield
        finally:
            lock.release()

    def _do(self, cmd):
        """Carry out one command (the link is ours); the reply."""
        from fleet.commands import CommandReply, HoldCommand, HomeCommand
        from mission_io.protocol import set_current_item

        cfg = self.config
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
        return reply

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
