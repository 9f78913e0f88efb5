"""What ``mtusp status`` has heard of a fleet, and its table: one row a vehicle.

Two ages are kept apart: the bridge's (when its last status came) and the autopilot's (how old
the autopilot's last HEARTBEAT was, as the bridge measured it, plus the time since that status
came). A bridge that still publishes while its autopilot is frozen shows ``STALE autopilot``, not
``ok``. A rover held by live separation shows ``HELD for ugv1`` (a wait, not a fault), one that
makes no progress ``STALLED``. A rover whose liveliness token went, or that the coordinator declared lost, stays in the
table as ``LOST`` with since when; a late viewer learns of those from the coordinator's roster
(:mod:`fleet.roster`).
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime

from fleet.roster import LostMark
from fleet.telemetry import fix_name

HEAD = ("vehicle", "state", "mode", "armed", "autopilot", "gps", "battery", "item", "progress", "plan",
        "x, y (m)", "speed", "bridge", "link")


# event kind -> the wait it announces ("" ends it)
_WAIT_OF = {"hold": "HELD", "release": "", "stalled": "STALLED", "recovered": "", "assigned": ""}


@dataclass
class _Row:
    status: dict
    heard_s: float  # monotonic time the status came (or would have, for one from the roster)


@dataclass
class FleetView:
    """What the viewer has heard so far (updated from Zenoh callbacks under a lock)."""

    rows: dict[str, _Row] = field(default_factory=dict)
    alive: dict[str, bool] = field(default_factory=dict)
    lost: dict[str, LostMark] = field(default_factory=dict)
    plan_lengths: dict[str, int] = field(default_factory=dict)
    plan_version: int | None = None
    last_event: str = ""
    waits: dict[str, str] = field(default_factory=dict)
    """Per vehicle, what the coordinator's events say it waits in: ``HELD for ugv1`` (live separation:
    a wait), ``STALLED`` (no progress); cleared by its release, recovery or next assignment."""
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_status(self, payload: bytes, heard_s: float | None = None) -> None:
        try:
            data = json.loads(payload) if not isinstance(payload, dict) else payload
            vid = str(data["vehicle"])
        except (ValueError, KeyError, TypeError):
            return
        with self.lock:
            self.rows[vid] = _Row(data, time.monotonic() if heard_s is None else heard_s)

    def on_plan(self, payload: bytes) -> None:
        try:
            data = json.loads(payload)
            vehicles = data["plan"]["vehicles"]
            lengths = {str(v["id"]): len(v["waypoints"]) for v in vehicles}
        except (ValueError, KeyError, TypeError):
            return
        with self.lock:
            self.plan_version = data.get("version")
            self.plan_lengths = lengths

    def on_event(self, payload: bytes) -> None:
        try:
            data = json.loads(payload)
        except ValueError:
            return
        if not isinstance(data, dict):
            return
        kind = str(data.get("kind", "event"))
        fields = data.get("fields") if isinstance(data.get("fields"), dict) else data
        detail = fields.get("vehicle") or fields.get("outcome") or ""
        vehicle = fields.get("vehicle")
        with self.lock:
            self.last_event = f"{kind} {detail}".strip()
            if kind == "lost" and isinstance(vehicle, str) and isinstance(data.get("time_ns"), int):
                self.lost[vehicle] = LostMark(data["time_ns"], str(fields.get("cause", "")),
                                              str(fields.get("detail", "")))
            elif kind == "readmitted" and isinstance(vehicle, str):
                self.lost.pop(vehicle, None)
            if kind in _WAIT_OF and isinstance(vehicle, str):
                blocker = fields.get("blocker") if kind == "hold" else None
                self.waits[vehicle] = f"{_WAIT_OF[kind]} for {blocker}" if blocker else _WAIT_OF[kind]

    def on_alive(self, vehicle: str, present: bool) -> None:
        with self.lock:
            self.alive[vehicle] = present
            if not present and vehicle not in self.lost:
                self.lost[vehicle] = LostMark(time.time_ns(), "liveliness", "liveliness token gone")
            elif present:
                self.lost.pop(vehicle, None)

    def on_roster(self, payload: bytes) -> None:
        """The coordinator's roster (:mod:`fleet.roster`): rovers heard before this viewer joined,
        the lost ones with since when; what this viewer heard itself is kept."""
        try:
            vehicles = json.loads(payload)["vehicles"]
            items = list(vehicles.items())
        except (ValueError, KeyError, TypeError, AttributeError):
            return
        now_s, now_ns = time.monotonic(), time.time_ns()
        for vid, entry in items:
            if not isinstance(entry, dict):
                continue
            status = entry.get("status")
            with self.lock:
                known = vid in self.rows
            if isinstance(status, dict) and not known and isinstance(status.get("time_ns"), int):
                self.on_status(status, heard_s=now_s - max(0.0, (now_ns - status["time_ns"]) / 1e9))
            mark = LostMark.from_dict(entry.get("lost"))
            if mark is not None:
                with self.lock:
                    self.lost.setdefault(str(vid), mark)

    def vehicles(self) -> list[str]:
        """Every vehicle heard of, in the table's order (the rows the status keys number)."""
        with self.lock:
            return self._vehicles()

    def _vehicles(self) -> list[str]:
        return sorted(set(self.rows) | set(self.alive) | set(self.lost) | set(self.plan_lengths))

    def table(self, stale_after_s: float, now: float | None = None) -> list[str]:
        now = time.monotonic() if now is None else now
        lines = [HEAD]
        with self.lock:
            for vid in self._vehicles():
                lines.append(self._line(vid, stale_after_s, now))
            footer = []
            if self.plan_version is not None:
                footer.append(f"plan v{self.plan_version}")
            if self.last_event:
                footer.append(f"last event: {self.last_event}")
        widths = [max(len(str(r[i])) for r in lines) for i in range(len(HEAD))]
        out = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in lines]
        if len(lines) == 1:
            out.append("(no vehicle heard yet)")
        if footer:
            out.append("; ".join(footer))
        return out

    def _line(self, vid: str, stale_after_s: float, now: float) -> tuple:
        row = self.rows.get(vid)
        mark = self.lost.get(vid)
        link = (f"lost {_clock(mark.since_ns)}" if mark is not None and self.alive.get(vid) is not True
                else {True: "up", False: "lost"}.get(self.alive.get(vid), "?"))
        if row is None:
            state = "LOST" if mark is not None else "never heard"
            return (vid, state, *("-",) * 10, "never", link)
        s = row.status
        bridge_age = now - row.heard_s
        autopilot_age = _autopilot_age(s, bridge_age)
        state = _state(bridge_age, autopilot_age, bool(s.get("heartbeat_fresh")), stale_after_s, mark)
        if state == "ok":
            state = self.waits.get(vid) or ("HELD" if s.get("held") else "ok")
        total = self.plan_lengths.get(vid)
        reached = int(s.get("waypoint_reached", -1))
        progress = (f"{reached + 1}/{total}" if total else "-") + (" done" if s.get("mission_finished") else "")
        pos = (f"{s['x_m']:.1f}, {s['y_m']:.1f}" if s.get("x_m") is not None and s.get("y_m") is not None
               else "-")
        speed = s.get("ground_speed_m_s")
        return (vid, state, str(s.get("mode") or "?"), "yes" if s.get("armed") else "no",
                "never" if autopilot_age is None else f"{autopilot_age:.1f} s ago", _gps(s), _battery(s),
                str(s.get("mission_seq_current", -1)), progress, str(s.get("plan_version", "-")), pos,
                "-" if speed is None else f"{speed:.1f} m/s", f"{bridge_age:.1f} s ago", link)


def _autopilot_age(s: dict, bridge_age_s: float) -> float | None:
    """Seconds since the autopilot's last heartbeat, now: its age in the status plus the status's own."""
    age = s.get("heartbeat_age_s")
    if isinstance(age, (int, float)):
        return float(age) + bridge_age_s
    last_ns, sent_ns = s.get("last_heartbeat_ns"), s.get("time_ns")  # a bridge that does not say the age
    if isinstance(last_ns, int) and last_ns > 0 and isinstance(sent_ns, int):
        return (sent_ns - last_ns) / 1e9 + bridge_age_s
    return None


def _state(bridge_age_s: float, autopilot_age_s: float | None, fresh: bool, stale_after_s: float,
           mark: LostMark | None) -> str:
    if bridge_age_s > stale_after_s:
        return "LOST" if mark is not None else "STALE bridge"
    if not fresh or (autopilot_age_s is not None and autopilot_age_s > stale_after_s):
        return "STALE autopilot"
    return "LOST" if mark is not None else "ok"


def _gps(s: dict) -> str:
    fix = s.get("gps_fix_type")
    if fix is None:
        return "-"
    sats = s.get("gps_satellites")
    return fix_name(fix) + ("" if sats is None else f" {sats} sat")


def _battery(s: dict) -> str:
    volts, pct = s.get("battery_voltage_v"), s.get("battery_remaining_pct")
    parts = ([] if volts is None else [f"{volts:.1f} V"]) + ([] if pct is None else [f"{pct:.0f} %"])
    return " ".join(parts) or "-"


def _clock(t_ns: int) -> str:
    """HH:MM:SS local time of a wall-clock instant, and how long ago."""
    ago = max(0.0, (time.time_ns() - t_ns) / 1e9)
    return f"{datetime.fromtimestamp(t_ns / 1e9).strftime('%H:%M:%S')} ({ago:.0f} s ago)"
