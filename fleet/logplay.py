"""A recorded run played into the live state (:mod:`fleet.livestate`) at a chosen speed, with seeking:
what ``mtusp log play RUN.mcap --web`` shows in the live page.

:class:`LogPlayer` reads the log's map grid (``/map/grid``), statuses, plans and events once into
memory, in log-time order, and feeds them to its :class:`LiveState` as the live run's reader would,
on a thread of its own: log time advances at ``speed`` times the wall clock while playing. Seeking
backwards starts the state again from the log's beginning and feeds it up to the time sought at
once (:meth:`LiveState.reset`: every viewer gets a new snapshot). :meth:`status` and :meth:`control`
are the page's replay bar (:class:`fleet.web.server.LiveWebServer`'s ``replay``).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Callable

from fleet.errors import FleetError
from fleet.livestate import LiveState

__all__ = ["LogPlayer", "PlayError", "SPEEDS"]

log = logging.getLogger(__name__)

SPEEDS = (0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
"""The speeds the page offers (any positive one may be given)."""
_STEP_S = 0.05   # the player's wall-clock step


class PlayError(FleetError, ValueError):
    """A log that cannot be played: unreadable, no map grid, nothing of a run in it."""


@dataclass(frozen=True)
class _Message:
    t_ns: int
    kind: str      # "status", "plan", "event"
    payload: bytes


class LogPlayer:
    """Plays ``path``; ``describe`` as :class:`LiveState`'s (an event's log line)."""

    def __init__(self, path, speed: float = 1.0, describe: Callable | None = None) -> None:
        if not (speed > 0 and math.isfinite(speed)):
            raise PlayError(f"speed {speed!r} must be a positive number")
        self.path = str(path)
        self.area, self.messages = _read(self.path)
        self.t0_ns = self.messages[0].t_ns
        self.span_s = (self.messages[-1].t_ns - self.t0_ns) / 1e9
        self.live = LiveState(self.area, describe=describe)
        self.speed = float(speed)
        self.playing = True
        self._at = 0               # the next message to feed
        self._t_s = 0.0            # log time played, seconds from the first message
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- the page's replay bar ---------------------------------------------------------------------
    def status(self) -> dict:
        with self._lock:
            return {"t_s": round(self._t_s, 3), "span_s": round(self.span_s, 3), "speed": self.speed,
                    "playing": self.playing, "speeds": list(SPEEDS), "log": self.path}

    def control(self, request: dict) -> dict:
        """``{"play": bool, "speed": x, "seek_s": t}`` (any of them); the status after it. ValueError
        naming a bad value."""
        if "speed" in request:
            speed = float(request["speed"])
            if not (speed > 0 and math.isfinite(speed)):
                raise ValueError(f"speed {request['speed']!r} must be a positive number")
            with self._lock:
                self.speed = speed
        if "play" in request:
            with self._lock:
                self.playing = bool(request["play"])
        if "seek_s" in request:
            self.seek(float(request["seek_s"]))
        return self.status()

    def seek(self, t_s: float) -> None:
        """Show the run as it was ``t_s`` seconds after its first message (clamped to the log)."""
        t_s = min(max(0.0, float(t_s)), self.span_s)
        with self._lock:
            if t_s < self._t_s:
                self.live.reset()
                self._at = 0
            self._t_s = t_s
            self._feed()

    # -- the thread --------------------------------------------------------------------------------
    def start(self) -> "LogPlayer":
        self._thread = threading.Thread(target=self._run, name="log-play", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def finished(self) -> bool:
        with self._lock:
            return self._at >= len(self.messages)

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(_STEP_S):
            now = time.monotonic()
            with self._lock:
                if self.playing:
                    self._t_s = min(self.span_s, self._t_s + (now - last) * self.speed)
                    self._feed()
                    if self._t_s >= self.span_s:
                        self.playing = False
            last = now

    def _feed(self) -> None:
        """Every message up to the time played, into the state (under the lock)."""
        until = self.t0_ns + int(self._t_s * 1e9)
        handle = {"status": self.live.on_status, "plan": self.live.on_plan, "event": self.live.on_event}
        while self._at < len(self.messages) and self.messages[self._at].t_ns <= until:
            m = self.messages[self._at]
            handle[m.kind](m.payload)
            self._at += 1


def _read(path: str):
    """(the map's Area, the messages in log-time order); PlayError naming what is missing."""
    from fleet.reproduce import area_from_record
    from mission_io.mcaplog import LogError, iter_records, topics
    from mission_io.mcaplog.export import match_topics

    try:
        wanted = match_topics(path, [topics.MAP_GRID, topics.ALL_STATUS, topics.PLAN, topics.EVENTS])
        area, messages = None, []
        for rec in iter_records(path, wanted):
            if rec.topic == topics.MAP_GRID:
                area = area if area is not None else area_from_record(rec.decoded())
            elif rec.topic == topics.PLAN:
                messages.append(_Message(rec.log_time_ns, "plan", rec.data))
            elif rec.topic == topics.EVENTS:
                messages.append(_Message(rec.log_time_ns, "event", rec.data))
            else:
                messages.append(_Message(rec.log_time_ns, "status", rec.data))
    except (LogError, OSError) as exc:
        raise PlayError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise PlayError(f"{path}: its map grid ({topics.MAP_GRID}) not understood: {exc}") from None
    if area is None:
        raise PlayError(f"{path}: the log holds no map grid ({topics.MAP_GRID}): written before the run logs recorded it")
    if not messages:
        raise PlayError(f"{path}: no status, plan or event to play")
    return area, messages
