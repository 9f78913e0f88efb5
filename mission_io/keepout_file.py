"""Reading a keep-out file (:func:`mtusp.zones.keep_out_from_json`): map metres as they are,
latitude/longitude (``frame: wgs84`` or GeoJSON) placed on the map by a :class:`GeoFrame`."""

from __future__ import annotations

from pathlib import Path

from mission_io.errors import MissionFileError
from mission_io.geodesy import GeoFrame
from mission_io.jsonfile import read_json
from mtusp.zones import KeepOut, KeepOutError, keep_out_from_json

__all__ = ["read_keep_out"]


def read_keep_out(path: str | Path, frame: GeoFrame | None = None) -> KeepOut:
    """The zones of the file at ``path`` in map metres; one clear error naming the file otherwise."""
    data = read_json(path, "keep-out file")
    to_map = None if frame is None else (lambda lat, lon: frame.from_wgs84(lat, lon))
    try:
        return keep_out_from_json(data, to_map)
    except KeepOutError as exc:
        raise MissionFileError(f"keep-out file {path}: {exc}") from None
