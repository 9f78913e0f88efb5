"""The Zenoh key space of the fleet; nothing else spells a key.

- ``mtusp/fleet/<vehicle>/status``   status records, published by the bridge (>= 2 Hz)
- ``mtusp/fleet/<vehicle>/alive``    liveliness token, held while the autopilot heartbeat is fresh
- ``mtusp/fleet/<vehicle>/mission``  queryable: the coordinator sends an assignment, the bridge
  uploads it and replies with the result
- ``mtusp/fleet/<vehicle>/command``  queryable: a command for the rover now (skip to a waypoint: a
  stalled rover's recovery; hold / resume: live separation); the bridge replies with the result
- ``mtusp/fleet/<vehicle>/mavlink``  raw MAVLink frames seen by the bridge, for the log
- ``mtusp/plan``                     the current plan (plan JSON plus version and reason)
- ``mtusp/events``                   coordinator events (lost, replan, assigned, finished ...)
- ``mtusp/coordinator``              liveliness token, held while a coordinator runs a survey
  (the bridges apply their ``--on-end`` when it goes: :mod:`fleet.onend`)
- ``mtusp/fleet/command``            queryable: an operator's fleet command (pause, resume, home,
  abort), answered by the coordinator (:mod:`fleet.operator`). It sits under the vehicles' prefix,
  so ``command`` is no vehicle id here (:data:`RESERVED_IDS`; :func:`check_vehicle_id` refuses it)
- ``mtusp/roster``                   queryable: every vehicle the coordinator heard, its last status
  and, for a lost one, since when and why (:mod:`fleet.roster`)

Several fleets on one router: each opens its sessions with a namespace (``[zenoh] namespace``
in the scenario, ``--namespace`` on the bridge, ``mtusp status`` and ``mtusp replay``). Zenoh
then carries every key above as ``<namespace>/<key>`` (:func:`on_wire`) and strips it again on
receipt, so the code spells keys as here and two fleets with the same vehicle ids never see
each other's keys. The namespace is set in one place, :func:`fleet.zconfig.build_config`.
"""

from __future__ import annotations

from mtusp.document import VehicleIdError
from mtusp.document import check_vehicle_id as _check_plan_vehicle_id

PREFIX = "mtusp/fleet"
PLAN = "mtusp/plan"
EVENTS = "mtusp/events"
ROSTER = "mtusp/roster"
COORDINATOR = "mtusp/coordinator"
FLEET_COMMAND = f"{PREFIX}/command"

ALL_STATUS = f"{PREFIX}/*/status"
ALL_ALIVE = f"{PREFIX}/*/alive"
ALL_MAVLINK = f"{PREFIX}/*/mavlink"

RESERVED_IDS = frozenset({FLEET_COMMAND.rsplit("/", 1)[1]})
"""Ids that are keys of their own under :data:`PREFIX` (the operator's ``mtusp/fleet/command``)."""


def check_vehicle_id(vehicle: str) -> str:
    """``vehicle`` if it may name a rover on Zenoh: the plan document's rule (letters, digits, '_', '-')
    and none of :data:`RESERVED_IDS`; else :class:`mtusp.planfields.VehicleIdError` (a ValueError),
    one line. Every key below and fleet's callers (scenario, bridge, coordinator, operator) use it."""
    _check_plan_vehicle_id(vehicle)
    if vehicle in RESERVED_IDS:
        raise VehicleIdError(f"vehicle id {vehicle!r} is reserved: {FLEET_COMMAND} is the operator's fleet-command "
                             f"key; name the rover otherwise")
    return vehicle


def check_namespace(namespace: str) -> str:
    """Return ``namespace`` if it is a valid key prefix (chunks of letters, digits, '_', '-', '.'
    joined by '/'), else raise ValueError."""
    chunks = str(namespace).split("/")
    if not namespace or any(not c or not all(ch.isalnum() or ch in "_-." for ch in c) for c in chunks):
        raise ValueError(f"namespace {namespace!r} must be '/'-separated chunks of letters, digits, '_', '-' or '.'")
    return namespace


def on_wire(key: str, namespace: str | None = None) -> str:
    """The key as it travels through routers: ``<namespace>/<key>`` (``key`` itself without one)."""
    return f"{check_namespace(namespace)}/{key}" if namespace else key


def status(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/status"


def alive(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/alive"


def mission(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/mission"


def command(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/command"


def mavlink(vehicle: str) -> str:
    return f"{PREFIX}/{check_vehicle_id(vehicle)}/mavlink"


def vehicle_of(key: str) -> str:
    """The vehicle id in a ``mtusp/fleet/<vehicle>/...`` key; raises ValueError otherwise."""
    parts = str(key).split("/")
    if len(parts) != 4 or f"{parts[0]}/{parts[1]}" != PREFIX:
        raise ValueError(f"key {key!r} is not of the form {PREFIX}/<vehicle>/<topic>")
    return parts[2]
