"""Keep-out zones: geometry, the plan's keep_out list, keep-out files (ours and GeoJSON)."""

from __future__ import annotations

import numpy as np
import pytest

from mtusp.zones import KeepOut, KeepOutError, Zone, ZoneKind, keep_out_from_json

SQUARE = Zone(ZoneKind.EXCLUSION, ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)))


def test_polygon_and_circle_contain_and_measure():
    assert SQUARE.contains(np.array([2.0, 5.0, -0.1]), np.array([2.0, 2.0, 2.0])).tolist() == [True, False, False]
    assert SQUARE.boundary_distance_m(2.0, 2.0) == pytest.approx(2.0)
    assert SQUARE.boundary_distance_m(7.0, 8.0) == pytest.approx(5.0)       # to the corner (4, 4)
    ring = Zone(ZoneKind.INCLUSION, centre_m=(0.0, 0.0), radius_m=10.0)
    assert ring.contains(3.0, 4.0) and not ring.contains(8.0, 8.0)
    assert ring.boundary_distance_m(6.0, 0.0) == pytest.approx(4.0)


def test_allowed_is_out_of_every_exclusion_inside_every_inclusion_with_margin():
    ko = KeepOut((SQUARE, Zone(ZoneKind.INCLUSION, ((-10.0, -10.0), (10.0, -10.0), (10.0, 10.0), (-10.0, 10.0)))))
    x = np.array([2.0, 5.0, 4.5, 12.0, 9.8])
    y = np.array([2.0, 5.0, 2.0, 0.0, 0.0])
    assert ko.allowed(x, y).tolist() == [False, True, True, False, True]
    assert ko.allowed(x, y, margin_m=1.0).tolist() == [False, True, False, False, False]


def test_plan_json_round_trip_and_closed_rings():
    data = [{"kind": "exclusion", "polygon": [[0, 0], [4, 0], [4, 4], [0, 0]]},
            {"kind": "inclusion", "circle": {"centre": [1, 2], "radius": 30}}]
    ko = KeepOut.from_json(data)
    assert len(ko.zones[0].polygon_m) == 3            # the repeated first vertex is dropped
    assert KeepOut.from_json(ko.to_json()) == ko
    assert [z.kind for z in ko.zones] == [ZoneKind.EXCLUSION, ZoneKind.INCLUSION]


@pytest.mark.parametrize("bad, message", [
    ([{"kind": "exclusion", "polygon": [[0, 0], [1, 1]]}], "at least 3 vertices"),
    ([{"kind": "exclusion", "polygon": [[0, 0], [1, 1], [2, 2]]}], "has no area"),
    ([{"kind": "wall", "polygon": [[0, 0], [1, 0], [1, 1]]}], "kind: 'wall' is not"),
    ([{"kind": "exclusion", "circle": {"centre": [0, 0], "radius": -1}}], "must be > 0"),
    ([{"kind": "exclusion"}], "needs a polygon or a circle"),
    ([{"polygon": [[0, 0], [1, 0], [1, 1]], "colour": "red"}], "unknown key 'colour'"),
])
def test_bad_zones_are_one_line_naming_the_problem(bad, message):
    with pytest.raises(KeepOutError, match=message):
        KeepOut.from_json(bad)


def _to_map(lat: float, lon: float) -> tuple[float, float]:
    return (lon - 8.0) * 1e5, (lat - 47.0) * 1e5          # a stand-in projection, metres per 1e-5 degree


def test_keep_out_files_in_metres_wgs84_and_geojson():
    assert keep_out_from_json([SQUARE.to_json()]) == KeepOut((SQUARE,))
    wgs = {"frame": "wgs84", "zones": [{"polygon": [[47.0, 8.0], [47.0, 8.00004], [47.00004, 8.00004]]}]}
    (zone,) = keep_out_from_json(wgs, _to_map).zones
    assert np.ravel(zone.polygon_m) == pytest.approx([0.0, 0.0, 4.0, 0.0, 4.0, 4.0])
    geo = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"kind": "inclusion"},
         "geometry": {"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.0001, 47.0], [8.0001, 47.0001],
                                                          [8.0, 47.0]]]}},
        {"type": "Feature", "properties": {"radius": 3},
         "geometry": {"type": "Point", "coordinates": [8.00002, 47.00001]}}]}
    inc, circle = keep_out_from_json(geo, _to_map).zones
    assert inc.kind is ZoneKind.INCLUSION and inc.polygon_m[1] == pytest.approx((10.0, 0.0))
    assert circle.kind is ZoneKind.EXCLUSION and circle.centre_m == pytest.approx((2.0, 1.0))
    assert circle.radius_m == 3.0
    with pytest.raises(KeepOutError, match="give the map's --origin"):
        keep_out_from_json(geo)
    holes = {"type": "Polygon", "coordinates": [[[8, 47], [8.1, 47], [8.1, 47.1]], [[8, 47], [8.01, 47], [8, 47.01]]]}
    with pytest.raises(KeepOutError, match="holes is not supported"):
        keep_out_from_json(holes, _to_map)


def test_the_plan_document_keeps_its_zones_and_the_schema_takes_them():
    import jsonschema

    from mtusp.document import Plan, PlanDocumentError, VehiclePlan, plan_schema

    ko = KeepOut((SQUARE, Zone(ZoneKind.INCLUSION, centre_m=(2.0, 2.0), radius_m=50.0)))
    plan = Plan(vehicles=(VehiclePlan(id="ugv1", waypoints=((-1.0, -1.0), (-5.0, -1.0)), surveillance=(1,)),),
                sensor_range_m=10.0, alpha=1.0, keep_out=ko)
    data = plan.to_json()
    jsonschema.Draft7Validator(plan_schema()).validate(data)
    assert Plan.from_json(data).keep_out == ko
    assert "keep_out" not in Plan(vehicles=plan.vehicles, sensor_range_m=10.0, alpha=1.0).to_json()
    data["keep_out"][0]["polygon"] = [[0, 0]]
    with pytest.raises(PlanDocumentError, match="keep_out.*at least 3 vertices"):
        Plan.from_json(data)
