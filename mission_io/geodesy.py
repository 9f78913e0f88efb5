"""The geodetic frame of a map: map metres (x, y) <-> WGS84 (latitude, longitude, altitude).

The map frame is a local tangent plane at the origin: x along the compass bearing
``bearing_deg`` (90 = east, the default), y 90 degrees counter-clockwise from x (north when
x is east), up out of the plane. The conversion to WGS84 is pymap3d's ENU <-> geodetic on
the WGS84 ellipsoid; the only arithmetic of our own is the rotation of the map axes into
east/north.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymap3d

from mission_io.errors import MissionInputError

__all__ = ["GeoFrame", "parse_origin"]


MIN_ALT_M = -500.0
"""The lowest origin altitude accepted (m AMSL): below the Dead Sea's shore (-430 m)."""
MAX_ALT_M = 9000.0
"""The highest (m AMSL): above any road (about 5 800 m)."""


@dataclass(frozen=True)
class GeoFrame:
    """Where the map frame sits on the Earth.

    ``lat_deg``, ``lon_deg``: WGS84 position of the map origin (x = y = 0);
    ``alt_m``: its altitude above mean sea level (AMSL), as MAVLink home positions and
    QGroundControl give it; ``bearing_deg``: compass bearing of the map's x axis, clockwise
    from true north (90 = east). The map plane is the tangent plane at that height; the
    geoid's offset from the ellipsoid (tens of metres, constant over a map) moves no
    waypoint, because every waypoint is at 0 m relative to home.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0
    bearing_deg: float = 90.0

    def __post_init__(self) -> None:
        for name in ("lat_deg", "lon_deg", "alt_m", "bearing_deg"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise MissionInputError(f"GeoFrame {name}={value!r} is not a finite number")
        if not -90.0 < self.lat_deg < 90.0:
            raise MissionInputError(f"GeoFrame lat_deg={self.lat_deg} outside (-90, 90)")
        if not -180.0 <= self.lon_deg <= 180.0:
            raise MissionInputError(f"GeoFrame lon_deg={self.lon_deg} outside [-180, 180]")
        if not MIN_ALT_M <= self.alt_m <= MAX_ALT_M:
            raise MissionInputError(f"GeoFrame alt_m={self.alt_m:g} outside [{MIN_ALT_M:g}, {MAX_ALT_M:g}] m AMSL")
        if not -360.0 <= self.bearing_deg <= 360.0:
            raise MissionInputError(f"GeoFrame bearing_deg={self.bearing_deg:g} outside [-360, 360]")

    # map axes -> east/north -------------------------------------------------
    def _to_enu(self, x_m: Any, y_m: Any) -> tuple[Any, Any]:
        b = math.radians(self.bearing_deg)
        sb, cb = math.sin(b), math.cos(b)
        east = x_m * sb - y_m * cb
        north = x_m * cb + y_m * sb
        return east, north

    def _from_enu(self, east: Any, north: Any) -> tuple[Any, Any]:
        b = math.radians(self.bearing_deg)
        sb, cb = math.sin(b), math.cos(b)
        x_m = east * sb + north * cb
        y_m = -east * cb + north * sb
        return x_m, y_m

    def to_wgs84(self, x_m: Any, y_m: Any, up_m: Any = 0.0) -> tuple[Any, Any, Any]:
        """Map metres -> (latitude_deg, longitude_deg, altitude_m); scalars or arrays."""
        scalar = np.isscalar(x_m) and np.isscalar(y_m)
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise MissionInputError("to_wgs84: x_m/y_m contain a non-finite value")
        east, north = self._to_enu(x, y)
        lat, lon, alt = pymap3d.enu2geodetic(east, north, np.asarray(up_m, dtype=float),
                                             self.lat_deg, self.lon_deg, self.alt_m)
        if scalar:
            return float(lat), float(lon), float(alt)
        return np.asarray(lat), np.asarray(lon), np.asarray(alt)

    def from_wgs84(self, lat_deg: Any, lon_deg: Any, alt_m: Any = None) -> tuple[Any, Any]:
        """WGS84 -> map metres (x_m, y_m); scalars or arrays.

        Without ``alt_m`` the point is taken on the map plane (up = 0), which is what
        :meth:`to_wgs84` produced; the altitude is solved for in two pymap3d steps.
        """
        scalar = np.isscalar(lat_deg) and np.isscalar(lon_deg)
        lat = np.asarray(lat_deg, dtype=float)
        lon = np.asarray(lon_deg, dtype=float)
        if alt_m is None:
            alt = np.full(np.broadcast(lat, lon).shape, self.alt_m)
            for _ in range(2):  # move along the vertical until the point is on the plane
                _, _, up = pymap3d.geodetic2enu(lat, lon, alt, self.lat_deg, self.lon_deg, self.alt_m)
                alt = alt - up
        else:
            alt = np.asarray(alt_m, dtype=float)
        east, north, _ = pymap3d.geodetic2enu(lat, lon, alt, self.lat_deg, self.lon_deg, self.alt_m)
        x, y = self._from_enu(np.asarray(east), np.asarray(north))
        if scalar:
            return float(x), float(y)
        return x, y


def parse_origin(text: str, bearing_deg: float = 90.0) -> GeoFrame:
    """``"LAT,LON[,ALT]"`` -> :class:`GeoFrame`; raises naming the bad text."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (2, 3):
        raise MissionInputError(f"origin {text!r} is not LAT,LON[,ALT]")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise MissionInputError(f"origin {text!r} is not LAT,LON[,ALT] in numbers") from None
    names = ("latitude", "longitude", "altitude")
    for name, v in zip(names, values):
        if not math.isfinite(v):
            raise MissionInputError(f"origin {text!r}: the {name} {v} is not a finite number")
    if not -90.0 <= values[0] <= 90.0:
        raise MissionInputError(f"origin {text!r}: latitude {values[0]:g} is outside [-90, 90]")
    if not -180.0 <= values[1] <= 180.0:
        raise MissionInputError(f"origin {text!r}: longitude {values[1]:g} is outside [-180, 180]")
    if len(values) == 3 and not MIN_ALT_M <= values[2] <= MAX_ALT_M:
        raise MissionInputError(f"origin {text!r}: altitude {values[2]:g} m is outside [{MIN_ALT_M:g}, {MAX_ALT_M:g}] "
                                "m above mean sea level (a ground rover's)")
    if not math.isfinite(float(bearing_deg)):
        raise MissionInputError(f"bearing {bearing_deg} is not a finite number of degrees")
    if not -360.0 <= float(bearing_deg) <= 360.0:
        raise MissionInputError(f"bearing {float(bearing_deg):g} is outside [-360, 360] degrees (a compass bearing "
                                "of the map's x axis: 0-360)")
    return GeoFrame(values[0], values[1], values[2] if len(values) == 3 else 0.0, float(bearing_deg))
