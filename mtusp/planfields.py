"""The plan JSON's fields checked one by one: the error that names a bad field, the vehicle-id rule,
and the readers of JSON numbers, integers, strings and objects the plan document's records use
(:mod:`mtusp.document`).

The vehicle-id rule lives here: a vehicle id is part of the plan, and the Zenoh keys
(:mod:`fleet.keys`) and log topics (:mod:`mission_io.mcaplog.topics`) that carry it call
:func:`check_vehicle_id` (from :mod:`mtusp.document`), naming their own error type where they need
one (``check_vehicle_id(vehicle, LogError)``).
"""

from __future__ import annotations

import copy
import math
import re
from contextlib import contextmanager
from types import MappingProxyType
from typing import Any, Iterator, Mapping

import numpy as np

from mtusp.errors import PlanInputError

VEHICLE_ID_PATTERN = r"^[A-Za-z0-9_\-]+$"
"""A vehicle id: letters, digits, ``_`` or ``-`` (one chunk of a Zenoh key and of a log topic)."""

_VEHICLE_ID = re.compile(VEHICLE_ID_PATTERN)
_VEHICLE_ID_RULE = "letters, digits, '_' or '-'"  # the pattern in words, for every message about a bad id
_EMPTY: Mapping[str, Any] = MappingProxyType({})


class VehicleIdError(PlanInputError):
    """A vehicle id that breaks :data:`VEHICLE_ID_PATTERN`."""


class PlanDocumentError(PlanInputError):
    """A plan document or plan JSON that breaks the format; ``path`` names the bad field."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        where = f"plan JSON field {path}" if path else "plan JSON"
        super().__init__(f"{where}: {problem} (format: docs/plan-format.md)")


def is_vehicle_id(vehicle: object) -> bool:
    """True if ``vehicle`` is a string that matches :data:`VEHICLE_ID_PATTERN`."""
    return isinstance(vehicle, str) and _VEHICLE_ID.fullmatch(vehicle) is not None


def check_vehicle_id(vehicle: str, error: type[Exception] = VehicleIdError) -> str:
    """Return ``vehicle`` if it is a valid vehicle id, else raise ``error`` (by default
    :class:`VehicleIdError`, a ValueError) with one line naming the id and the rule. A caller whose
    errors are its own passes its type (``mission_io.mcaplog.topics``: ``LogError``)."""
    if not is_vehicle_id(vehicle):
        raise error(f"vehicle id {vehicle!r} must be {_VEHICLE_ID_RULE}")
    return vehicle


def check_plan_vehicle_id(vehicle: object) -> None:
    """The vehicle-id rule as a plan document states it: :class:`PlanDocumentError` at field ``id``."""
    if not is_vehicle_id(vehicle):
        raise PlanDocumentError("id", f"{vehicle!r} must be {_VEHICLE_ID_RULE}")


def join_path(prefix: str, path: str) -> str:
    """``path`` below ``prefix``: ``a.b``, or ``a[3]`` for an index."""
    if not prefix:
        return path
    if not path:
        return prefix
    return f"{prefix}{path}" if path.startswith("[") else f"{prefix}.{path}"


@contextmanager
def at(prefix: str) -> Iterator[None]:
    """Errors raised inside name their field below ``prefix``."""
    try:
        yield
    except PlanDocumentError as exc:
        raise PlanDocumentError(join_path(prefix, exc.path), exc.problem) from None
    except PlanInputError as exc:  # e.g. VehicleModel's own checks
        raise PlanDocumentError(prefix, str(exc)) from None


def is_number(value: object) -> bool:
    """A finite int or float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_int(value: object) -> bool:
    """An int (numpy's too), not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def json_object(data: object, path: str) -> dict[str, Any]:
    """``data`` if it is a JSON object, else the error at ``path``."""
    if not isinstance(data, dict):
        raise PlanDocumentError(path, f"must be an object, not {type(data).__name__}")
    return data


def require(data: Mapping[str, Any], keys: tuple[str, ...], path: str) -> None:
    """The first of ``keys`` missing from ``data`` is an error."""
    for key in keys:
        if key not in data:
            raise PlanDocumentError(join_path(path, key), "is missing")


def refuse_unknown(data: Mapping[str, Any], known: tuple[str, ...], path: str) -> None:
    """The first key of ``data`` not in ``known`` is an error naming the known ones."""
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise PlanDocumentError(join_path(path, str(unknown[0])), f"unknown key (known: {', '.join(known)})")


def number(value: object, path: str, *, minimum: float | None = None, positive: bool = False) -> float:
    """``value`` as a finite float (at least ``minimum``, or > 0 if ``positive``), else the error at ``path``."""
    if not is_number(value):
        raise PlanDocumentError(path, f"{value!r} is not a finite number")
    if positive and not value > 0:
        raise PlanDocumentError(path, f"{value!r} must be > 0")
    if minimum is not None and value < minimum:
        raise PlanDocumentError(path, f"{value!r} must be >= {minimum:g}")
    return float(value)


def integer(value: object, path: str, *, minimum: int | None = None) -> int:
    """``value`` as an int (at least ``minimum``), else the error at ``path``."""
    if not is_int(value):
        raise PlanDocumentError(path, f"{value!r} is not an integer")
    if minimum is not None and value < minimum:
        raise PlanDocumentError(path, f"{value!r} must be >= {minimum}")
    return int(value)


def string(value: object, path: str) -> str:
    """``value`` if it is a string, else the error at ``path``."""
    if not isinstance(value, str):
        raise PlanDocumentError(path, f"{value!r} is not a string")
    return value


def frozen_extra(extra: Mapping[str, Any]) -> Mapping[str, Any]:
    """A read-only deep copy of the unknown keys a record keeps."""
    return MappingProxyType(copy.deepcopy(dict(extra))) if extra else _EMPTY
