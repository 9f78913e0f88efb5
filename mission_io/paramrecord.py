"""The record of every parameter the product changed on a vehicle, and putting the old values back.

A record (``params-<vehicle>.json``) holds, per parameter, the value it had before the product
first changed it (``old``) and the value it set last (``new``): a later upload that finds the
parameter already as it wants it changes nothing and keeps the first ``old``, so a restore gives
back what the vehicle had before the product touched it. Written beside a plan (``mtusp
upload``) or a run log (``mtusp run``); read by ``mtusp params restore``.

The JSON::

    {"vehicle": "ugv1", "sysid": 1, "url": "udpout:127.0.0.1:20001", "flavour": "ardupilot",
     "changes": [{"name": "WP_SPEED", "old": 2.0, "new": 1.0, "t": "2026-12-22T05:00:00Z"}],
     "uploads": [{"t": "...", "items": 94, "verified": true, "started": false}]}
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from mission_io.errors import MissionFileError
from mission_io.jsonfile import read_json
from mission_io.paramchange import ParamChange

__all__ = ["ParamRecord", "RecordedChange", "record_path", "merge_changes", "restore_params"]

log = logging.getLogger(__name__)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


RecordedChange = ParamChange
"""The name a recorded change had (:class:`mission_io.paramchange.ParamChange`, its time ``t`` set)."""


@dataclass(frozen=True)
class ParamRecord:
    vehicle: str
    sysid: int | None
    url: str
    flavour: str
    changes: tuple[ParamChange, ...] = ()
    uploads: tuple[dict, ...] = field(default=())

    def to_json(self) -> dict:
        return {"vehicle": self.vehicle, "sysid": self.sysid, "url": self.url, "flavour": self.flavour,
                "changes": [c.to_json() for c in self.changes], "uploads": list(self.uploads)}

    @classmethod
    def from_json(cls, data: object, where: str = "record") -> "ParamRecord":
        try:
            changes = tuple(ParamChange(str(c["name"]), float(c["old"]), float(c["new"]), str(c.get("t", "")))
                            for c in data["changes"])
            bad = [c.name for c in changes if not (math.isfinite(c.old) and math.isfinite(c.new))]
            if bad:
                raise ValueError(f"non-finite value for {bad[0]}")
            sysid = data.get("sysid")
            return cls(str(data["vehicle"]), None if sysid is None else int(sysid), str(data.get("url", "")),
                       str(data.get("flavour", "")), changes, tuple(data.get("uploads", ())))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise MissionFileError(f"{where} is not a parameter record ({exc})") from None

    def write(self, path: str | Path) -> Path:
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        try:
            tmp.write_text(json.dumps(self.to_json(), indent=1) + "\n")
            tmp.replace(path)
        except OSError as exc:
            raise MissionFileError(f"cannot write {path}: {exc.strerror}") from None
        return path

    @classmethod
    def read(cls, path: str | Path) -> "ParamRecord":
        return cls.from_json(read_json(path), str(path))


def record_path(directory: str | Path, vehicle: str) -> Path:
    return Path(directory) / f"params-{vehicle}.json"


def merge_changes(record: ParamRecord, changes, *, upload: dict | None = None) -> ParamRecord:
    """``record`` with ``changes`` (objects with ``name``, ``old``, ``new``) added: a parameter
    already recorded keeps its first ``old`` and takes the new ``new``."""
    by_name = {c.name: c for c in record.changes}
    t = _now()
    for c in changes:
        prior = by_name.get(c.name)
        by_name[c.name] = ParamChange(c.name, prior.old if prior else float(c.old), float(c.new), t)
    uploads = record.uploads + ((dict(upload, t=t),) if upload is not None else ())
    return replace(record, changes=tuple(by_name.values()), uploads=uploads)


def restore_params(params, record: ParamRecord) -> list[ParamChange]:
    """Set every recorded parameter back to its ``old`` value on ``params`` (a
    :class:`mission_io.params.VehicleParams`), each read back; the changes made (name, the value
    found, the value restored). One already at its old value is left alone."""
    from mission_io.params import same_value

    names = [c.name for c in record.changes]
    now = params.read_many(names, missing_ok=True) if names else {}
    done = []
    for c in record.changes:
        cur = now.get(c.name)
        if cur is None:
            log.warning("%s: no parameter %s any more; not restored", record.vehicle, c.name)
            continue
        if same_value(cur.value, c.old, cur.param_type):
            continue
        echo = params.set(c.name, c.old)
        done.append(ParamChange(c.name, cur.value, echo.value, _now()))
    return done
