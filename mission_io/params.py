"""MAVLink parameters of one vehicle: read by name, set with read-back.

:class:`VehicleParams` is the facade for one vehicle on a :class:`~mission_io.link.MavLink`
(its system id, name, timing and the types the autopilot reported are kept there, not
passed to every call)::

    params = VehicleParams(link, sysid, vehicle="ugv1")
    params.read("WP_RADIUS")                  # ParamValue(name, value, param_type, ...)
    params.read_many(["WP_SPEED", "X"], missing_ok=True)   # {"WP_SPEED": ParamValue}
    params.set("WP_RADIUS", 0.5)              # PARAM_SET, confirmed by the echoed PARAM_VALUE

Protocol (MAVLink parameter protocol, GCS side):

* read: ``PARAM_REQUEST_READ`` by name (index -1), answered by ``PARAM_VALUE`` with that
  ``param_id`` (ArduPilot 4.7 sends index 65535 in that answer). Several names are asked
  for at once and the missing ones asked again after ``timeout_s``, up to ``retries`` times.
  ArduPilot and PX4 do not answer a name they do not have: a vehicle that keeps sending
  heartbeats while it never answers a name has no such parameter
  (:class:`ParamNotFoundError`); one whose heartbeat stopped is a timeout
  (:class:`ParamTimeoutError`).
* set: ``PARAM_SET`` with the type the autopilot reported for that name (read first when
  not yet known), confirmed by the ``PARAM_VALUE`` it echoes. An echo with another value
  (a stale reply, a refused or clamped value) is not yet a confirmation: the set is sent
  again; if the last echo still differs, :class:`ParamRejectedError` says what the vehicle
  kept. Values compare as float32 (what MAVLink carries); integer types exactly.
* value encoding: parameters travel as a float32. ArduPilot converts integer types by
  value ("C cast"); PX4 copies an integer's bytes into the float ("bytewise"). The
  encoding follows the heartbeat's autopilot unless given.
"""

from __future__ import annotations

import logging
import math
import struct
import time
from dataclasses import dataclass
from typing import Any, Iterable

from mission_io.autopilot import autopilot_for
from mission_io.errors import MissionInputError, MissionIOError, NoHeartbeatError
from mission_io.exchanges import Exchange
from mission_io.flavour import flavour_or_default
from mission_io.link import MavLink, mavutil
from mission_io.paramvalue import INTEGER_TYPES, PARAM_TYPES, ParamValue, same_value
from mission_io.paramvalue import f32 as _f32

__all__ = ["ParamValue", "VehicleParams", "ParamError", "ParamNotFoundError", "ParamTimeoutError",
           "ParamRejectedError", "PARAM_TYPES", "INTEGER_TYPES"]

log = logging.getLogger(__name__)
_M = mavutil.mavlink

_INT_RANGE = {1: (0, 255), 2: (-128, 127), 3: (0, 65535), 4: (-32768, 32767), 5: (0, 2 ** 32 - 1),
              6: (-2 ** 31, 2 ** 31 - 1)}
_BYTEWISE_FMT = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
ENCODINGS = ("cast", "bytewise")


class ParamError(MissionIOError):
    """A parameter could not be read or set on one vehicle; names the parameter and the vehicle."""

    def __init__(self, vehicle: str, name: str, message: str) -> None:
        self.vehicle = vehicle
        self.name = name
        super().__init__(f"{vehicle}: parameter {name}: {message}")


class ParamNotFoundError(ParamError, LookupError):
    """The vehicle heartbeats but never answered for this name: it has no such parameter."""


class ParamTimeoutError(ParamError, TimeoutError):
    """No answer and no heartbeat while we asked."""


class ParamRejectedError(ParamError):
    """A set whose echo kept another value (refused, clamped or read-only)."""

    def __init__(self, vehicle: str, name: str, wanted: float, got: float) -> None:
        self.wanted = wanted
        self.got = got
        super().__init__(vehicle, name, f"set to {wanted:g} but the vehicle keeps {got:g}")


def _param_id(msg: Any) -> str:
    pid = msg.param_id
    if isinstance(pid, bytes):
        pid = pid.decode("ascii", "replace")
    return pid.split("\0", 1)[0]


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not name or len(name) > 16 or not name.isascii():
        raise MissionInputError(f"parameter name {name!r} must be 1-16 ASCII characters")
    return name


class _Read(Exchange):
    """PARAM_REQUEST_READ for every name at once; resend for the ones still missing."""

    step = "param read"

    def __init__(self, params: "VehicleParams", compid: int, names: list[str]) -> None:
        super().__init__(params.link, params.sysid, compid, None)
        self.params = params
        self.names = names
        self.got: dict[str, ParamValue] = {}
        self.expect = "PARAM_VALUE " + ", ".join(names)

    def _request(self, names: Iterable[str]) -> None:
        mav = self.link.mav
        for name in names:
            self.link.send(mav.param_request_read_encode(self.sysid, self.compid, name.encode(), -1))

    def start(self) -> None:
        self._request(self.names)

    def resend(self) -> None:
        missing = [n for n in self.names if n not in self.got]
        self.expect = "PARAM_VALUE " + ", ".join(missing)
        self._request(missing)

    def on_msg(self, msg: Any) -> None:
        if msg.get_type() != "PARAM_VALUE":
            return
        name = _param_id(msg)
        if name in self.names and name not in self.got:
            self.got[name] = self.params._decode(name, msg)
            self._advance()
            if len(self.got) == len(self.names):
                self._finish()


class _Set(Exchange):
    """PARAM_SET, done when an echo carries the value; resent while echoes differ."""

    step = "param set"

    def __init__(self, params: "VehicleParams", compid: int, name: str, value: float, param_type: int) -> None:
        super().__init__(params.link, params.sysid, compid, None)
        self.params = params
        self.name = name
        self.value = value
        self.param_type = param_type
        self.echo: ParamValue | None = None
        self.expect = f"PARAM_VALUE {name} = {value:g}"
        self.msg = self.link.mav.param_set_encode(self.sysid, compid, name.encode(),
                                                  params._encode(value, param_type), param_type)

    def start(self) -> None:
        self.link.send(self.msg)

    resend = start

    def on_msg(self, msg: Any) -> None:
        if msg.get_type() != "PARAM_VALUE" or _param_id(msg) != self.name:
            return
        self.echo = self.params._decode(self.name, msg)
        if same_value(self.echo.value, self.value, self.echo.param_type):
            self._finish()


class VehicleParams:
    """Parameter access for one vehicle (system ``sysid`` on ``link``).

    ``timeout_s`` without an answer before asking again, ``retries`` times; the vehicle's
    heartbeat is awaited for ``heartbeat_timeout_s`` first. ``encoding`` ("cast" or
    "bytewise") of integer values; None: PX4 bytewise, others cast. Values read or set
    are remembered (:meth:`known`) so that a set uses the type the autopilot reported.
    """

    def __init__(self, link: MavLink, sysid: int, *, vehicle: str | None = None, timeout_s: float = 0.5,
                 retries: int = 3, heartbeat_timeout_s: float = 3.0, encoding: str | None = None) -> None:
        if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s > 0):
            raise MissionInputError(f"timeout_s={timeout_s!r} must be > 0")
        if not isinstance(retries, int) or retries < 0:
            raise MissionInputError(f"retries={retries!r} must be an integer >= 0")
        if encoding is not None and encoding not in ENCODINGS:
            raise MissionInputError(f"encoding={encoding!r} is not one of {', '.join(ENCODINGS)}")
        self.link = link
        self.sysid = sysid
        self.vehicle = f"{vehicle} (system {sysid})" if vehicle else f"system {sysid}"
        self.timeout_s = float(timeout_s)
        self.retries = retries
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self._encoding = encoding
        self._known: dict[str, ParamValue] = {}

    # -- public ---------------------------------------------------------------------------
    @property
    def flavour(self) -> str | None:
        """The vehicle's :class:`~mission_io.flavour.Flavour` (None: another autopilot), from its heartbeat (waits for it)."""
        return self._heartbeat().flavour

    @property
    def encoding(self) -> str:
        if self._encoding is None:
            self._encoding = autopilot_for(flavour_or_default(self.flavour)).param_encoding
        return self._encoding

    def known(self, name: str) -> ParamValue | None:
        """The last value read or set for ``name`` (no traffic)."""
        return self._known.get(name)

    def read(self, name: str) -> ParamValue:
        """Read one parameter; :class:`ParamNotFoundError` if the vehicle has none of that name."""
        return self.read_many([name])[name]

    def get(self, name: str) -> float:
        """The value of one parameter (read now)."""
        return self.read(name).value

    def read_many(self, names: Iterable[str], *, missing_ok: bool = False) -> dict[str, ParamValue]:
        """Read several parameters at once (all requests out together, missing ones asked again).

        Returns name -> value for the names found. Names not found raise
        :class:`ParamNotFoundError` (the first one) unless ``missing_ok``; a vehicle without a
        heartbeat since the first request raises :class:`ParamTimeoutError` either way.
        """
        wanted = list(dict.fromkeys(_check_name(n) for n in names))
        if not wanted:
            return {}
        with self.link.target_lock(self.sysid):
            compid = self._heartbeat().compid
            _ = self.encoding  # resolved here, not on the reader thread
            ex = _Read(self, compid, wanted)
            t0 = time.monotonic()
            t0_ns = time.monotonic_ns()
            ex.run(self.timeout_s, self.retries)
        got = ex.got
        missing = [n for n in wanted if n not in got]
        log.debug("%s: read %d parameter(s) in %.0f ms, %d missing", self.vehicle, len(got),
                  (time.monotonic() - t0) * 1e3, len(missing))
        if missing:
            if not self._alive_since(t0_ns):
                raise ParamTimeoutError(self.vehicle, missing[0], self._silence(ex))
            if not missing_ok:
                raise ParamNotFoundError(self.vehicle, missing[0],
                                         f"no such parameter (no PARAM_VALUE after {self.retries + 1} requests "
                                         f"of {self.timeout_s:g} s)")
        return {n: got[n] for n in wanted if n in got}

    def set(self, name: str, value: float) -> ParamValue:
        """Set ``name`` to ``value`` and return the vehicle's echo (read back, equal as float32;
        integers must be whole and in range of the parameter's type)."""
        _check_name(name)
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise MissionInputError(f"{self.vehicle}: parameter {name}: value {value!r} is not a finite number")
        with self.link.target_lock(self.sysid):
            current = self._known.get(name) or self.read(name)
            ptype = current.param_type
            if ptype in INTEGER_TYPES:
                if value != round(value):
                    raise MissionInputError(f"{self.vehicle}: parameter {name} is {current.type_name}; "
                                            f"{value!r} is not a whole number")
                lo, hi = _INT_RANGE.get(ptype, (-2 ** 63, 2 ** 64))
                if not lo <= value <= hi:
                    raise MissionInputError(f"{self.vehicle}: parameter {name} is {current.type_name}; "
                                            f"{value!r} is out of its range {lo}..{hi}")
            compid = self._heartbeat().compid
            ex = _Set(self, compid, name, float(value), ptype)
            t0_ns = time.monotonic_ns()
            ended = ex.run(self.timeout_s, self.retries)
        if ended:
            log.info("%s: %s set to %g (was %g)", self.vehicle, name, ex.echo.value, current.value)
            return ex.echo
        if ex.echo is not None:
            raise ParamRejectedError(self.vehicle, name, float(value), ex.echo.value)
        if not self._alive_since(t0_ns):
            raise ParamTimeoutError(self.vehicle, name, self._silence(ex))
        raise ParamTimeoutError(self.vehicle, name, f"no PARAM_VALUE echo to PARAM_SET after "
                                                    f"{self.retries + 1} tries of {self.timeout_s:g} s")

    # -- internals ---------------------------------------------------------------------------
    def _heartbeat(self):
        try:
            return self.link.wait_heartbeat(self.sysid, self.heartbeat_timeout_s)
        except NoHeartbeatError as exc:
            raise ParamTimeoutError(self.vehicle, "(any)", f"no heartbeat: {exc}") from None

    def _alive_since(self, t0_ns: int, wait_s: float = 1.5) -> bool:
        """Whether a heartbeat arrived after ``t0_ns`` (waiting up to ``wait_s`` for one): a vehicle
        that heartbeats but never answered a name does not have it; a silent one is a timeout."""
        deadline = time.monotonic() + wait_s
        while True:
            hb = self.link.heartbeat(self.sysid)
            if hb is not None and hb.t_ns > t0_ns:
                return True
            if time.monotonic() >= deadline or self.link.closed:
                return False
            time.sleep(0.05)

    def _silence(self, ex: Exchange) -> str:
        hint = self.link.silence_hint(self.sysid).strip(" ()")
        text = f"no answer and no heartbeat in {self.retries + 1} tries of {self.timeout_s:g} s"
        return text + (f"; {hint}" if hint else "")

    def _encode(self, value: float, param_type: int) -> float:
        if param_type in INTEGER_TYPES and self.encoding == "bytewise":
            fmt = _BYTEWISE_FMT.get(param_type)
            if fmt is None:
                raise MissionInputError(f"{self.vehicle}: 64-bit integer parameters cannot be sent bytewise")
            raw = struct.pack(fmt, int(round(value))).ljust(4, b"\0")
            return struct.unpack("<f", raw)[0]
        return float(value)

    def _decode(self, name: str, msg: Any) -> ParamValue:
        ptype = int(msg.param_type)
        value = float(msg.param_value)
        if ptype in INTEGER_TYPES:
            if self.encoding == "bytewise" and ptype in _BYTEWISE_FMT:
                raw = struct.pack("<f", value)
                size = struct.calcsize(_BYTEWISE_FMT[ptype])
                value = float(struct.unpack(_BYTEWISE_FMT[ptype], raw[:size])[0])
            elif math.isfinite(value):
                value = float(round(value))
        pv = ParamValue(name, value, ptype, int(msg.param_index), int(msg.param_count))
        self._known[name] = pv
        return pv
