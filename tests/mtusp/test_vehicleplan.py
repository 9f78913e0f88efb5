"""mtusp.vehicleplan: one vehicle's path, checked when built and when read, the same through JSON."""

import numpy as np
import pytest

from mtusp.planfields import PlanDocumentError
from mtusp.vehicleplan import VehiclePlan

WPS = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]])


def test_length_finish_and_json_round_trip():
    vp = VehiclePlan(id="r1", waypoints=WPS, surveillance=(1, 2), times_s=(0.0, 5.0, 9.0),
                     holds_s=(0.0, 1.0, 2.0), reverse=(2,))
    assert vp.length_m == pytest.approx(9.0)
    assert vp.finish_s == 11.0
    assert not vp.waypoints.flags.writeable
    back = VehiclePlan.from_json(vp.to_json())
    assert back == vp and back.to_json() == vp.to_json()
    assert VehiclePlan(id="r1", waypoints=WPS[:1]).finish_s is None


@pytest.mark.parametrize("kw, field", [
    ({"waypoints": np.zeros((0, 2))}, "waypoints"),
    ({"waypoints": np.array([[0.0, np.nan]])}, "waypoints[0]"),
    ({"surveillance": (3,)}, "surveillance[0]"),
    ({"reverse": (0,)}, "reverse[0]"),
    ({"reverse": (2, 1)}, "reverse[1]"),
    ({"times_s": (0.0, 1.0)}, "times_s"),
    ({"times_s": (1.0, 2.0, 3.0)}, "times_s[0]"),
    ({"times_s": (0.0, 2.0, 1.0)}, "times_s[2]"),
    ({"holds_s": (0.0, 0.0, 0.0)}, "holds_s"),
    ({"times_s": (0.0, 1.0, 2.0), "holds_s": (0.0, 5.0, 0.0)}, "times_s[2]"),
    ({"id": "a b"}, "id"),
])
def test_a_bad_path_names_its_field(kw, field):
    args = {"id": "r1", "waypoints": WPS, **kw}
    with pytest.raises(PlanDocumentError) as exc:
        VehiclePlan(**args)
    assert exc.value.path == field


def test_reading_refuses_unknown_keys_and_bad_lists():
    with pytest.raises(PlanDocumentError) as exc:
        VehiclePlan.from_json({"id": "r1", "waypoints": [[0, 0]], "survey": []})
    assert exc.value.path == "survey"
    with pytest.raises(PlanDocumentError) as exc:
        VehiclePlan.from_json({"id": "r1", "waypoints": [[0, 0], [1]]})
    assert exc.value.path == "waypoints[1]"
    with pytest.raises(PlanDocumentError) as exc:
        VehiclePlan.from_json({"id": "r1", "waypoints": [[0, 0]], "times_s": 0})
    assert exc.value.path == "times_s"
