"""Why a scenario vehicle has not come up: which side is silent.

The coordinator hears a vehicle through its bridge: statuses on Zenoh, and a liveliness token
the bridge declares only while its autopilot's heartbeat is fresh. A bridge publishes its status
from the start, heartbeat or not, with the systems it hears on its MAVLink link, so a silence is
told apart: no status at all (the bridge is not on Zenoh: not started, crashed, another namespace
or router), statuses without a heartbeat (nothing answers at the MAVLink URL), or a heartbeat from
other systems only (the scenario's ``sysid`` is not the autopilot's), or a heartbeat but no position.
"""

from __future__ import annotations

__all__ = ["why_not_up"]


def why_not_up(vehicle: str, alive: bool, status, url: str | None = None) -> str:
    """One phrase for the vehicle that is not up (``status``: its last ``VehicleStatus`` or None)."""
    at = f" at {url}" if url else ""
    if status is None:
        return ("its bridge is not on Zenoh (no status, no liveliness token: not started, exited, or on "
                "another router or namespace)")
    others = tuple(getattr(status, "heard_sysids", ()) or ())
    if not status.last_heartbeat_ns:
        if others:
            names = ", ".join(str(s) for s in others)
            return (f"no MAVLink heartbeat from system {status.sysid}{at}, but from system {names}: "
                    f"a wrong sysid in the scenario?")
        return f"no MAVLink heartbeat{at} (its bridge is on Zenoh and hears nothing from system {status.sysid})"
    if not status.heartbeat_fresh:
        return f"the autopilot's heartbeat{at} has stopped (its bridge is on Zenoh)"
    if not alive:
        return "its bridge is heard but holds no liveliness token yet"
    return "no position yet (no GPS fix or EKF position)"
