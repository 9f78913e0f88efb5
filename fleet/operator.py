"""The operator's fleet commands, answered by the coordinator: pause, resume, home, abort, close, open.

An :class:`OperatorCommand` travels as a Zenoh query on ``mtusp/fleet/command``
(:data:`fleet.keys.FLEET_COMMAND`); the coordinator's :class:`OperatorDesk` answers it with an
:class:`OperatorReply` (one line for the operator: what was done, or why not). Usable from Python
with :func:`send_operator_command`; ``mtusp fleet pause|resume|home|abort [VEHICLE...]`` is the
command line (:mod:`mtusp.app.operator`).

- ``pause``: each rover named (none: every rover in the run) is held where it stands through its
  bridge (:class:`fleet.commands.HoldCommand`, :mod:`mission_io.pause`); a held rover is neither
  stalled nor lost (its bridge reports it ``held``, the progress monitor stops its clock) and
  live separation does not let it go; a replan's new mission (which its bridge starts) is
  followed at once by a hold again (:meth:`OperatorDesk.on_event`).
- ``resume``: the paused rovers named drive on with their missions; one that live separation
  holds stays held until the way is clear.
- ``home``: RTL (:class:`fleet.commands.HomeCommand`); the rover leaves the run (a loss with
  cause ``home``, never re-admitted) and what it had still to see is replanned for the others.
- ``abort``: every rover is held, then the run ends with outcome ``aborted`` (the bridges then do
  their ``--on-end``).
- ``close`` / ``open``: an area (a polygon, map metres) is closed to the rovers, or a closed one
  opened again; the loop replans on the area so changed (:mod:`fleet.closures`).

The desk replies from its own thread, never the Zenoh callback's. The deadline of the run is
extended by the time the whole fleet was paused (:meth:`OperatorDesk.paused_ns`).
"""

from __future__ import annotations

import enum
import json
import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from fleet import keys
from fleet.commands import CommandReply, HoldAction, HoldCommand, HomeCommand
from fleet.errors import RecordError
from fleet.variants import Cause, Signal
from fleet.zconfig import undeclare_all

log = logging.getLogger(__name__)


class OperatorAction(enum.StrEnum):
    PAUSE = "pause"
    RESUME = "resume"
    HOME = "home"
    ABORT = "abort"
    CLOSE = "close"
    OPEN = "open"


@dataclass(frozen=True)
class OperatorCommand:
    action: OperatorAction
    vehicles: tuple[str, ...] = ()
    """The rovers meant; empty: every rover in the run (``abort`` always means every rover)."""
    polygon_m: tuple[tuple[float, float], ...] = ()
    """``close``: the area closed, map metres."""
    area_id: str = ""
    """``open``: the closed area to open again."""

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "action", OperatorAction(self.action))
        except ValueError:
            raise RecordError(f"fleet command {self.action!r} is not one of "
                              f"{', '.join(a.value for a in OperatorAction)}") from None
        object.__setattr__(self, "vehicles", tuple(keys.check_vehicle_id(v) for v in self.vehicles))
        object.__setattr__(self, "polygon_m", tuple((float(x), float(y)) for x, y in self.polygon_m))

    def to_json(self) -> bytes:
        return json.dumps({"action": self.action.value, "vehicles": list(self.vehicles),
                           "polygon_m": [list(p) for p in self.polygon_m], "area_id": self.area_id}).encode()

    @classmethod
    def from_json(cls, payload: bytes) -> "OperatorCommand":
        try:
            data = json.loads(payload)
            return cls(OperatorAction(data["action"]) if data.get("action") in {a.value for a in OperatorAction}
                       else data.get("action"), tuple(data.get("vehicles", ())),
                       tuple(tuple(p) for p in data.get("polygon_m", ())), str(data.get("area_id", "")))
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            raise RecordError(f"fleet command payload: {exc}") from None


@dataclass(frozen=True)
class OperatorReply:
    ok: bool
    message: str
    vehicles: tuple[str, ...] = ()
    time_ns: int = field(default_factory=time.time_ns)

    def to_json(self) -> bytes:
        return json.dumps({"ok": self.ok, "message": self.message, "vehicles": list(self.vehicles),
                           "time_ns": self.time_ns}).encode()

    @classmethod
    def from_json(cls, payload: bytes) -> "OperatorReply":
        data = json.loads(payload)
        return cls(bool(data["ok"]), str(data["message"]), tuple(data.get("vehicles", ())), int(data["time_ns"]))


def send_operator_command(session, command: OperatorCommand, *, timeout_s: float = 10.0) -> OperatorReply:
    """Ask the coordinator; no coordinator answering is a failed reply saying so."""
    try:
        for r in session.get(keys.FLEET_COMMAND, payload=command.to_json(), timeout=timeout_s):
            if r.ok is not None:
                return OperatorReply.from_json(r.ok.payload.to_bytes())
            return OperatorReply(False, r.err.payload.to_string())
    except Exception as exc:  # the session may be closing
        return OperatorReply(False, f"{type(exc).__name__}: {exc}")
    return OperatorReply(False, f"no run: no coordinator answered on {keys.FLEET_COMMAND} within {timeout_s:g} s")


class OperatorDesk:
    """The coordinator's side. ``fleet() -> (vehicle ids, alive ids)``; ``send(command) -> CommandReply``
    (a bridge command); ``separation_held(v)``: live separation holds it; ``signal(cause, v, t_ns)``:
    into the coordinator's queue (a rover sent home); ``emit(event)``."""

    def __init__(self, *, fleet: Callable[[], tuple[tuple[str, ...], set[str]]], send: Callable,
                 separation_held: Callable[[str], bool], signal: Callable, emit: Callable) -> None:
        self._fleet, self._send, self._sep_held = fleet, send, separation_held
        self._signal, self._emit = signal, emit
        self._lock = threading.Lock()
        self._busy = threading.Lock()                 # one command at a time
        self.paused: dict[str, int] = {}              # vehicle -> paused since (monotonic ns)
        self.homed: set[str] = set()
        self.closed: dict[str, object] = {}           # area id -> mtusp.zones.Zone (fleet.closures)
        self._closed_count = 0
        self.aborted = threading.Event()
        self.outcome = ""                             # the run's, once it has ended
        self._all_paused_since: int | None = None
        self._all_paused_ns = 0
        self._subs: list = []

    # -- Zenoh --------------------------------------------------------------------------------
    def open(self, session) -> None:
        """Answer on ``mtusp/fleet/command`` and hold ``mtusp/coordinator`` (once, however often called)."""
        if self._subs:
            return
        self._subs = [session.declare_queryable(keys.FLEET_COMMAND, self._query),
                      session.liveliness().declare_token(keys.COORDINATOR)]

    def finish(self, outcome: str) -> None:
        """The run ended: commands are refused from now on, saying so."""
        self.outcome = outcome

    def close(self) -> None:
        undeclare_all(self._subs)
        self._subs = []

    def _query(self, query) -> None:
        threading.Thread(target=self._answer, args=(query,), name="operator-command", daemon=True).start()

    def _answer(self, query) -> None:
        try:
            cmd = OperatorCommand.from_json(query.payload.to_bytes() if query.payload is not None else b"")
            reply = self.handle(cmd)
        except (RecordError, ValueError) as exc:
            reply = OperatorReply(False, str(exc))
        try:
            query.reply(keys.FLEET_COMMAND, reply.to_json())
        except Exception as exc:  # the asker gave up
            log.debug("operator reply not sent: %s", exc)

    # -- what the coordinator asks -------------------------------------------------------------
    def is_paused(self, vehicle: str) -> bool:
        with self._lock:
            return vehicle in self.paused

    def paused_ns(self, now_ns: int) -> int:
        """How long every rover of the run was paused at once, in total (the run's clock stops)."""
        with self._lock:
            extra = now_ns - self._all_paused_since if self._all_paused_since is not None else 0
            return self._all_paused_ns + extra

    def on_event(self, event) -> None:
        """A paused rover that a replan gave a new mission (its bridge started it) is held again."""
        if getattr(event, "kind", "") == "assigned" and self.is_paused(event.vehicle):
            v = event.vehicle
            threading.Thread(target=lambda: self._send(HoldCommand(vehicle=v, action=HoldAction.HOLD, reason="still paused")),
                             name=f"operator-rehold-{v}", daemon=True).start()
            log.info("%s: new mission while paused: held again", v)

    def guard_resume(self, send: Callable) -> Callable:
        """Live separation's ``send``, but a resume of a rover the operator paused is not sent."""
        def guarded(vehicle: str, action: str, why: str) -> CommandReply:
            if action == HoldAction.RESUME and self.is_paused(vehicle):
                return CommandReply(vehicle=vehicle, ok=True, method="")
            return send(vehicle, action, why)
        return guarded

    # -- the commands ---------------------------------------------------------------------------
    def handle(self, cmd: OperatorCommand) -> OperatorReply:
        from fleet.events import OperatorCommanded

        t0 = time.monotonic_ns()
        reply = self._handle(cmd)
        self._emit(OperatorCommanded(action=cmd.action.value, vehicles=reply.vehicles or cmd.vehicles, ok=reply.ok,
                                     message=reply.message, latency_s=round((time.monotonic_ns() - t0) / 1e9, 3)))
        log.info("fleet %s %s: %s", cmd.action.value, " ".join(cmd.vehicles) or "(all)", reply.message)
        return reply

    def _handle(self, cmd: OperatorCommand) -> OperatorReply:
        with self._busy:
            if self.outcome:
                return OperatorReply(False, f"no run: the run has ended ({self.outcome})")
            ids, alive = self._fleet()
            unknown = [v for v in cmd.vehicles if v not in ids]
            if unknown:
                return OperatorReply(False, f"unknown vehicle {', '.join(unknown)} (the run has {', '.join(ids)})")
            if self.aborted.is_set():
                return OperatorReply(False, "the run is being aborted")
            named = cmd.vehicles or tuple(v for v in ids if v in alive and v not in self.homed)
            gone = [v for v in named if v not in alive or v in self.homed]
            if cmd.action in (OperatorAction.CLOSE, OperatorAction.OPEN):
                return self._area(cmd)
            if cmd.action is OperatorAction.ABORT:
                return self._abort(tuple(v for v in ids if v in alive and v not in self.homed))
            if gone:
                return OperatorReply(False, f"{', '.join(gone)} {'is' if len(gone) == 1 else 'are'} no longer in "
                                            "the run (lost or sent home)")
            if not named:
                return OperatorReply(False, "no rover left in the run")
            t0 = time.monotonic_ns()
            if cmd.action is OperatorAction.PAUSE:
                return self._pause(named, t0, alive)
            if cmd.action is OperatorAction.RESUME:
                return self._resume(named, t0, alive)
            return self._home(named, t0)

    def _pause(self, named, t0: int, alive: set[str]) -> OperatorReply:
        done, failed = self._each(named, lambda v: HoldCommand(vehicle=v, action=HoldAction.HOLD, reason="operator pause"))
        with self._lock:
            for v in done:
                self.paused.setdefault(v, t0)
            self._update_all_paused(alive, time.monotonic_ns())
        return self._reply("paused", done, failed, t0)

    def _resume(self, named, t0: int, alive: set[str]) -> OperatorReply:
        not_paused = [v for v in named if not self.is_paused(v)]
        if not_paused and len(not_paused) == len(named):
            return OperatorReply(False, f"{', '.join(not_paused)} {'is' if len(not_paused) == 1 else 'are'} "
                                        "not paused")
        todo = [v for v in named if self.is_paused(v)]
        kept = [v for v in todo if self._sep_held(v)]
        with self._lock:
            for v in todo:
                self.paused.pop(v, None)
            self._update_all_paused(alive, time.monotonic_ns())
        done, failed = self._each([v for v in todo if v not in kept],
                                  lambda v: HoldCommand(vehicle=v, action=HoldAction.RESUME, reason="operator resume"))
        reply = self._reply("resumed", done, failed, t0)
        if kept:
            reply = OperatorReply(reply.ok, reply.message + f"; {', '.join(kept)} still held for separation",
                                  reply.vehicles)
        return reply

    def _home(self, named, t0: int) -> OperatorReply:
        done, failed = self._each(named, lambda v: HomeCommand(vehicle=v, reason="operator home"))
        now = time.monotonic_ns()
        with self._lock:
            for v in done:
                self.paused.pop(v, None)
                self.homed.add(v)
        for v in done:
            self._signal((Cause.HOME, v, now))
        return self._reply("sent home (RTL)", done, failed, t0)

    def _area(self, cmd: OperatorCommand) -> OperatorReply:
        """Close an area (an obstacle for planning from now on) or open one again; the loop replans."""
        from mtusp.zones import KeepOutError, Zone, ZoneKind

        with self._lock:
            if cmd.action is OperatorAction.OPEN:
                if cmd.area_id not in self.closed:
                    return OperatorReply(False, f"no closed area {cmd.area_id!r} (closed: "
                                                f"{', '.join(self.closed) or 'none'})")
                del self.closed[cmd.area_id]
                text = f"opened {cmd.area_id}"
            else:
                try:
                    zone = Zone(ZoneKind.EXCLUSION, cmd.polygon_m)
                except KeepOutError as exc:
                    return OperatorReply(False, f"cannot close that area: {exc}")
                self._closed_count += 1
                area_id = f"area{self._closed_count}"
                self.closed[area_id] = zone
                text = f"closed {area_id}"
        self._signal((Signal.AREAS, cmd.area_id or text.split()[-1], time.monotonic_ns()))
        return OperatorReply(True, f"{text}: the unseen work is replanned for every rover")

    def closed_zones(self) -> tuple:
        with self._lock:
            return tuple(self.closed.values())

    def send_home(self, vehicle: str, cause: Cause, why: str) -> None:
        """The coordinator sends a rover home by itself (``cause`` battery): RTL, then out of the run."""
        from fleet.events import OperatorCommanded

        def go() -> None:
            reply = self._send(HomeCommand(vehicle=vehicle, reason=why))
            with self._lock:
                self.paused.pop(vehicle, None)
                self.homed.add(vehicle)
            self._signal((cause, vehicle, time.monotonic_ns()))
            self._emit(OperatorCommanded(action="home", vehicles=(vehicle,), ok=reply.ok,
                                         message=f"{cause}: {why}" + ("" if reply.ok else f"; RTL failed: {reply.error}")))
        threading.Thread(target=go, name=f"home-{vehicle}", daemon=True).start()

    def _abort(self, named) -> OperatorReply:
        t0 = time.monotonic_ns()
        done, failed = self._each(named, lambda v: HoldCommand(vehicle=v, action=HoldAction.HOLD, reason="operator abort"))
        self.aborted.set()
        self._signal((Signal.ABORT, "", time.monotonic_ns()))
        reply = self._reply("aborted the run; held", done, failed, t0)
        return OperatorReply(True, reply.message, reply.vehicles)

    def _each(self, named, make) -> tuple[list[str], list[str]]:
        """Send ``make(v)`` to every rover at once; (done, failed with why)."""
        replies: dict[str, CommandReply] = {}
        threads = [threading.Thread(target=lambda v=v: replies.__setitem__(v, self._send(make(v)))) for v in named]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        done = [v for v in named if replies[v].ok]
        failed = [f"{v} ({replies[v].error})" for v in named if not replies[v].ok]
        return done, failed

    def _update_all_paused(self, alive: set[str], now: int) -> None:
        in_run = {v for v in alive if v not in self.homed}
        all_paused = bool(in_run) and in_run <= set(self.paused)
        if all_paused and self._all_paused_since is None:
            self._all_paused_since = now
        elif not all_paused and self._all_paused_since is not None:
            self._all_paused_ns += now - self._all_paused_since
            self._all_paused_since = None

    @staticmethod
    def _reply(verb: str, done: list[str], failed: list[str], t0: int) -> OperatorReply:
        ms = (time.monotonic_ns() - t0) / 1e6
        parts = [f"{verb} {', '.join(done)} in {ms:.0f} ms"] if done else []
        if failed:
            parts.append(f"failed: {', '.join(failed)}")
        return OperatorReply(not failed, "; ".join(parts), tuple(done))
