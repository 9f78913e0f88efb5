"""``mtusp status``: a live view of a running fleet, read from Zenoh.

Every vehicle that publishes ``mtusp/fleet/<vehicle>/status`` gets one row: mode, armed,
battery, the mission item it flies to, its progress through the current plan, and when it
was last heard; its liveliness token says whether its bridge is up. Works against
``mtusp demo``, ``mtusp run`` and ``mtusp replay`` (they all publish the same keys). In a
terminal the table refreshes in place; ``--once`` prints one table and exits (for scripts).
"""

from __future__ import annotations

import json
import logging
import sys
import threading
import time
from dataclasses import dataclass, field


log = logging.getLogger(__name__)


def register(sub) -> None:
    from fleet.zconfig import add_zenoh_arguments

    p = sub.add_parser("status", help="live view of a running fleet (mode, battery, progress, last heard)",
                       description="Show every vehicle of a running fleet on Zenoh: mode, armed, battery, "
                                   "mission item, progress through its plan, last heard. Connects to "
                                   "tcp/127.0.0.1:37447 (where `mtusp run` listens) unless told otherwise; "
                                   "`mtusp demo` prints the endpoint to use.")
    p.add_argument("--once", action="store_true",
                   help="wait --wait seconds for status, print one table and exit (1 if no vehicle was heard)")
    p.add_argument("--wait", type=float, default=3.0, metavar="S",
                   help="with --once: how long to listen before printing (default 3)")
    p.add_argument("--interval", type=float, default=0.5, metavar="S", help="refresh period (default 0.5)")
    p.add_argument("--stale-after", type=float, default=2.0, metavar="S",
                   help="a vehicle not heard for this long is shown as stale (default 2)")
    add_zenoh_arguments(p)
    p.set_defaults(func=run)


@dataclass
class _Row:
    status: dict
    heard_s: float
    alive: bool | None = None


@dataclass
class FleetView:
    """What the viewer has heard so far (updated from Zenoh callbacks under a lock)."""

    rows: dict[str, _Row] = field(default_factory=dict)
    alive: dict[str, bool] = field(default_factory=dict)
    plan_lengths: dict[str, int] = field(default_factory=dict)
    plan_version: int | None = None
    last_event: str = ""
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_status(self, payload: bytes) -> None:
        try:
            data = json.loads(payload)
            vid = str(data["vehicle"])
        except (ValueError, KeyError, TypeError):
            return
        with self.lock:
            self.rows[vid] = _Row(data, time.monotonic())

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
        with self.lock:
            self.last_event = f"{kind} {detail}".strip()

    def on_alive(self, vehicle: str, present: bool) -> None:
        with self.lock:
            self.alive[vehicle] = present

    def table(self, stale_after_s: float, now: float | None = None) -> list[str]:
        now = time.monotonic() if now is None else now
        head = ("vehicle", "mode", "armed", "battery", "item", "progress", "plan", "x, y (m)", "speed",
                "heard", "link")
        lines = [head]
        with self.lock:
            for vid in sorted(set(self.rows) | set(self.alive)):
                row = self.rows.get(vid)
                alive = self.alive.get(vid)
                link = "up" if alive else ("lost" if alive is False else "?")
                if row is None:
                    lines.append((vid, "-", "-", "-", "-", "-", "-", "-", "-", "never", link))
                    continue
                s = row.status
                total = self.plan_lengths.get(vid)
                reached = int(s.get("waypoint_reached", -1))
                progress = (f"{reached + 1}/{total}" if total else "-") + (" done" if s.get("mission_finished") else "")
                batt = s.get("battery_remaining_pct")
                pos = (f"{s['x_m']:.1f}, {s['y_m']:.1f}" if s.get("x_m") is not None and s.get("y_m") is not None
                       else "-")
                speed = s.get("ground_speed_m_s")
                age = now - row.heard_s
                heard = f"{age:.1f} s ago" + (" STALE" if age > stale_after_s else "")
                lines.append((vid, str(s.get("mode") or "?"), "yes" if s.get("armed") else "no",
                              "-" if batt is None else f"{batt:.0f} %", str(s.get("mission_seq_current", -1)),
                              progress, str(s.get("plan_version", "-")), pos,
                              "-" if speed is None else f"{speed:.1f} m/s", heard, link))
            footer = []
            if self.plan_version is not None:
                footer.append(f"plan v{self.plan_version}")
            if self.last_event:
                footer.append(f"last event: {self.last_event}")
        widths = [max(len(str(r[i])) for r in lines) for i in range(len(head))]
        out = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in lines]
        if len(lines) == 1:
            out.append("(no vehicle heard yet)")
        if footer:
            out.append("; ".join(footer))
        return out


def subscribe(session, view: FleetView) -> list:
    """Subscribers that keep ``view`` up to date; close them (or the session) to stop."""
    import zenoh

    from fleet import keys

    def alive_sample(sample) -> None:
        try:
            vid = keys.vehicle_of(str(sample.key_expr))
        except ValueError:
            return
        view.on_alive(vid, sample.kind == zenoh.SampleKind.PUT)

    subs = [session.declare_subscriber(keys.ALL_STATUS, lambda s: view.on_status(s.payload.to_bytes())),
            session.declare_subscriber(keys.PLAN, lambda s: view.on_plan(s.payload.to_bytes())),
            session.declare_subscriber(keys.EVENTS, lambda s: view.on_event(s.payload.to_bytes())),
            session.liveliness().declare_subscriber(keys.ALL_ALIVE, alive_sample, history=True)]
    fetch_plan(session, view)
    return subs


def fetch_plan(session, view: FleetView, timeout_s: float = 2.0) -> None:
    """The plan in force now, from the coordinator (it answers queries of the plan key), so a
    viewer that joins mid-run shows progress at once; later plans come on the key itself."""
    from fleet import keys

    try:
        for reply in session.get(keys.PLAN, timeout=timeout_s):
            if reply.ok is not None:
                view.on_plan(reply.ok.payload.to_bytes())
    except Exception as exc:  # no coordinator answering is fine
        log.debug("no current plan from a coordinator: %s", exc)


def run(args) -> int:
    from fleet.zconfig import ZenohSettings, open_session, settings_from_args

    for name in ("wait", "interval", "stale_after"):
        value = getattr(args, name)
        if not (value > 0) or value == float("inf"):
            raise ValueError(f"--{name.replace('_', '-')} {value:g} must be a positive number of seconds")
    settings = settings_from_args(args)
    if not settings.connect and not settings.listen and not settings.config_file:
        settings = ZenohSettings(connect=("tcp/127.0.0.1:37447",), lease_ms=settings.lease_ms,
                                 mode=settings.mode, namespace=settings.namespace)
    session = open_session(settings)
    view = FleetView()
    try:
        subscribe(session, view)
        if args.once:
            time.sleep(args.wait)
            print("\n".join(view.table(args.stale_after)))
            return 0 if view.rows else 1
        tty = sys.stdout.isatty()
        while True:
            lines = view.table(args.stale_after)
            if tty:
                sys.stdout.write("\x1b[H\x1b[2J" + "\n".join(lines) + "\n(Ctrl-C to quit)\n")
            else:
                sys.stdout.write("\n".join(lines) + "\n\n")
            sys.stdout.flush()
            time.sleep(args.interval)
    except KeyboardInterrupt:
        return 0
    finally:
        session.close()
