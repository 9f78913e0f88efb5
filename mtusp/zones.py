"""Keep-out zones and the inclusion boundary, in map-frame metres: part of the plan document.

A :class:`KeepOut` is a tuple of :class:`Zone`: exclusion zones (polygons or circles the rovers
must stay out of) and inclusion zones (a boundary they must stay inside; with several, inside
all of them, as ArduPilot's fence reads them). The planner burns them into its grid
(:mod:`mtusp.keepout`); the upload sends them to the autopilot as its fence
(:mod:`mission_io.fence`). In the plan JSON they are the ``keep_out`` list::

    "keep_out": [{"kind": "exclusion", "polygon": [[x, y], ...]},
                 {"kind": "inclusion", "circle": {"centre": [x, y], "radius": r}}]

:func:`keep_out_from_json` reads a keep-out file: that list (or ``{"frame": "map"|"wgs84",
"zones": [...]}``, wgs84 points as ``[lat, lon]``), or GeoJSON (``Polygon`` / ``MultiPolygon``
features, ``[lon, lat]``; a ``Point`` with a ``radius`` property is a circle; the property
``kind`` says ``exclusion`` (default) or ``inclusion``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, Callable

import numpy as np

from mtusp.errors import PlanInputError

__all__ = ["ZoneKind", "Zone", "KeepOut", "KeepOutError", "keep_out_from_json"]

ToMap = Callable[[float, float], tuple[float, float]]   # (lat_deg, lon_deg) -> (x_m, y_m)


class KeepOutError(PlanInputError):
    """A keep-out zone or file that cannot be used, naming what is wrong."""


class ZoneKind(str, Enum):
    EXCLUSION = "exclusion"
    INCLUSION = "inclusion"


def _point(value: object, where: str) -> tuple[float, float]:
    if (not isinstance(value, (list, tuple)) or len(value) < 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value[:2])):
        raise KeepOutError(f"{where}: {value!r} is not a point [a, b]")
    a, b = float(value[0]), float(value[1])
    if not (np.isfinite(a) and np.isfinite(b)):
        raise KeepOutError(f"{where}: {value!r} is not finite")
    return a, b


@dataclass(frozen=True)
class Zone:
    """One zone: a polygon (``polygon_m``, >= 3 vertices, not closed) or a circle (``centre_m``, ``radius_m``)."""

    kind: ZoneKind
    polygon_m: tuple[tuple[float, float], ...] = ()
    centre_m: tuple[float, float] | None = None
    radius_m: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", ZoneKind(self.kind))
        poly = tuple((float(x), float(y)) for x, y in self.polygon_m)
        if len(poly) >= 2 and poly[0] == poly[-1]:
            poly = poly[:-1]        # GeoJSON rings repeat the first vertex
        object.__setattr__(self, "polygon_m", poly)
        if poly:
            if self.centre_m is not None or self.radius_m is not None:
                raise KeepOutError("a zone is a polygon or a circle, not both")
            if len(poly) < 3:
                raise KeepOutError(f"a polygon zone needs at least 3 vertices, got {len(poly)}")
            if abs(_signed_area(poly)) < 1e-9:
                raise KeepOutError(f"polygon zone {list(poly)} has no area")
        else:
            if self.centre_m is None or self.radius_m is None:
                raise KeepOutError("a zone needs a polygon or a circle (centre and radius)")
            object.__setattr__(self, "centre_m", (float(self.centre_m[0]), float(self.centre_m[1])))
            if not (np.isfinite(self.radius_m) and self.radius_m > 0):
                raise KeepOutError(f"circle radius {self.radius_m!r} must be > 0 m")
            object.__setattr__(self, "radius_m", float(self.radius_m))

    @property
    def is_circle(self) -> bool:
        return not self.polygon_m

    def contains(self, x: Any, y: Any) -> np.ndarray:
        """Whether each point (arrays or scalars, map metres) is inside the zone."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if self.is_circle:
            cx, cy = self.centre_m
            return np.hypot(x - cx, y - cy) < self.radius_m
        inside = np.zeros(np.broadcast(x, y).shape, dtype=bool)
        poly = self.polygon_m
        for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1]):
            crosses = (y0 > y) != (y1 > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                xs = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            inside ^= crosses & (x < xs)
        return inside

    def boundary_distance_m(self, x: Any, y: Any) -> np.ndarray:
        """Distance of each point to the zone's boundary (inside or out)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if self.is_circle:
            cx, cy = self.centre_m
            return np.abs(np.hypot(x - cx, y - cy) - self.radius_m)
        best = np.full(np.broadcast(x, y).shape, np.inf)
        poly = self.polygon_m
        for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1]):
            dx, dy = x1 - x0, y1 - y0
            t = np.clip(((x - x0) * dx + (y - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
            best = np.minimum(best, np.hypot(x - (x0 + t * dx), y - (y0 + t * dy)))
        return best

    def to_json(self) -> dict[str, Any]:
        if self.is_circle:
            return {"kind": self.kind.value, "circle": {"centre": [round(c, 6) for c in self.centre_m],
                                                        "radius": round(self.radius_m, 6)}}
        return {"kind": self.kind.value, "polygon": [[round(x, 6), round(y, 6)] for x, y in self.polygon_m]}

    @staticmethod
    def from_json(data: object, where: str = "zone", to_map: ToMap | None = None) -> "Zone":
        """One zone of the plan's ``keep_out`` list; with ``to_map`` its points are [lat, lon]."""
        if not isinstance(data, dict):
            raise KeepOutError(f"{where}: is not an object")
        unknown = sorted(set(data) - {"kind", "polygon", "circle", "id"})
        if unknown:
            raise KeepOutError(f"{where}: unknown key {unknown[0]!r}")
        try:
            kind = ZoneKind(data.get("kind", "exclusion"))
        except ValueError:
            raise KeepOutError(f"{where}.kind: {data.get('kind')!r} is not 'exclusion' or 'inclusion'") from None
        conv = (lambda p: to_map(*p)) if to_map is not None else (lambda p: p)
        if "polygon" in data:
            pts = data["polygon"]
            if not isinstance(pts, list):
                raise KeepOutError(f"{where}.polygon: is not a list of points")
            return Zone(kind, tuple(conv(_point(p, f"{where}.polygon[{i}]")) for i, p in enumerate(pts)))
        circle = data.get("circle")
        if not isinstance(circle, dict) or "centre" not in circle or "radius" not in circle:
            raise KeepOutError(f"{where}: needs a polygon or a circle {{centre, radius}}")
        radius = circle["radius"]
        if not isinstance(radius, (int, float)) or isinstance(radius, bool):
            raise KeepOutError(f"{where}.circle.radius: {radius!r} is not a number of metres")
        return Zone(kind, centre_m=conv(_point(circle["centre"], f"{where}.circle.centre")), radius_m=radius)


def _signed_area(poly: tuple[tuple[float, float], ...]) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1]))


@dataclass(frozen=True)
class KeepOut:
    """The zones of a plan; empty when there are none."""

    zones: tuple[Zone, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "zones", tuple(self.zones))

    def __bool__(self) -> bool:
        return bool(self.zones)

    def allowed(self, x: Any, y: Any, margin_m: float = 0.0) -> np.ndarray:
        """Whether each point is out of every exclusion zone and inside every inclusion zone,
        at least ``margin_m`` from each zone's boundary."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        ok = np.ones(np.broadcast(x, y).shape, dtype=bool)
        for z in self.zones:
            inside = z.contains(x, y)
            ok &= ~inside if z.kind is ZoneKind.EXCLUSION else inside
            if margin_m > 0:
                ok &= z.boundary_distance_m(x, y) >= margin_m
        return ok

    def to_json(self) -> list[dict[str, Any]]:
        return [z.to_json() for z in self.zones]

    @staticmethod
    def from_json(data: object, to_map: ToMap | None = None) -> "KeepOut":
        if not isinstance(data, list):
            raise KeepOutError("keep_out: is not a list of zones")
        return KeepOut(tuple(Zone.from_json(z, f"keep_out[{i}]", to_map) for i, z in enumerate(data)))


def keep_out_from_json(data: object, to_map: ToMap | None = None) -> KeepOut:
    """A keep-out file (parsed JSON, see the module text) -> :class:`KeepOut` in map metres.

    ``to_map(lat_deg, lon_deg)`` converts WGS84 points; without it a file in lat/lon is refused.
    """
    def need_geo() -> ToMap:
        if to_map is None:
            raise KeepOutError("the keep-out file is in latitude/longitude: give the map's --origin LAT,LON")
        return to_map

    if isinstance(data, list):
        return KeepOut.from_json(data)
    if not isinstance(data, dict):
        raise KeepOutError("a keep-out file is a list of zones, {frame, zones} or GeoJSON")
    if "type" in data:
        conv = need_geo()
        return _from_geojson(data, lambda lon, lat: conv(lat, lon))
    frame = data.get("frame", "map")
    if frame not in ("map", "wgs84"):
        raise KeepOutError(f"frame {frame!r} is not 'map' or 'wgs84'")
    return KeepOut.from_json(data.get("zones"), need_geo() if frame == "wgs84" else None)


def _from_geojson(data: dict, lonlat: Callable[[float, float], tuple[float, float]]) -> KeepOut:
    kind = data.get("type")
    if kind == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list):
            raise KeepOutError("GeoJSON FeatureCollection without a features list")
    elif kind == "Feature":
        feats = [data]
    else:
        feats = [{"type": "Feature", "geometry": data, "properties": {}}]
    zones: list[Zone] = []
    for i, feat in enumerate(feats):
        geom, props = feat.get("geometry") or {}, feat.get("properties") or {}
        where = f"GeoJSON feature {i}"
        try:
            zkind = ZoneKind(props.get("kind", "exclusion"))
        except ValueError:
            raise KeepOutError(f"{where}: kind {props.get('kind')!r} is not 'exclusion' or 'inclusion'") from None
        gtype, coords = geom.get("type"), geom.get("coordinates")
        polys = [coords] if gtype == "Polygon" else coords if gtype == "MultiPolygon" else None
        if polys is not None:
            for rings in polys:
                if not isinstance(rings, list) or len(rings) != 1:
                    raise KeepOutError(f"{where}: a polygon with holes is not supported (give each hole's "
                                       "complement as its own zone)")
                zones.append(Zone(zkind, tuple(lonlat(*_point(p, where)) for p in rings[0])))
        elif gtype == "Point" and "radius" in props:
            zones.append(Zone(zkind, centre_m=lonlat(*_point(coords, where)), radius_m=props["radius"]))
        else:
            raise KeepOutError(f"{where}: geometry {gtype!r} is not a Polygon, MultiPolygon or a Point with "
                               "a radius property")
    return KeepOut(tuple(zones))
