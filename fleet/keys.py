"""The Zenoh key space of the fleet; nothing else spells a key.

- ``mtusp/fleet/<vehicle>/status``   status records, published by the bridge (>= 2 Hz)
- ``mtusp/fleet/<vehicle>/alive``    liveliness token, held while the autopilot heartbeat is fresh
- ``mtusp/fleet/<vehicle>/mission``  queryable: the coordinator sends an assignment, the bridge
  uploads it and replies with the result
- ``mtusp/fleet/<vehicle>/mavlink``  raw MAVLink frames seen by the bridge, for the log
- ``mtusp/plan``                     the current plan (plan JSON plus version and reason)
- ``mtusp/events``                   coordinator events (lost, replan, assigned, finished ...)
"""

from __future__ import annotations

from mtusp.document import is_vehicle_id

PREFIX = "mtusp/fleet"
PLAN = "mtusp/plan"
EVENTS = "mtusp/events"

ALL_STATUS = f"{PREFIX}/*/status"
ALL_ALIVE = f"{PREFIX}/*/alive"
ALL_MAVLINK = f"{PREFIX}/*/mavlink"


def check_vehicle_id(vehicle: str) -> str:
    """Return ``vehicle`` if it can be one chunk of a key expression, else raise ValueError."""
    if not is_vehicle_id(vehicle):
        raise ValueError(f"vehicle id {vehicle!r} must be letters, digits, '_' or '-'")
    return vehicle


def status(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/status"


def alive(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/alive"


def mission(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/mission"


def mavlink(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/mavlink"


def vehicle_of(key: str) -> str:
    """The vehicle id in a ``mtusp/fleet/<vehicle>/...`` key; raises ValueError otherwise."""
    parts = str(key).split("/")
    if len(parts) != 4 or f"{parts[0]}/{parts[1]}" != PREFIX:
        raise ValueError(f"key {key!r} is not of the form {PREFIX}/<vehicle>/<topic>")
    return parts[2]
