"""The Zenoh key space: built from vehicle ids, read back, bad ids refused."""

import pytest

from fleet import keys


def test_keys_and_vehicle_ids():
    assert keys.status("ugv1") == "mtusp/fleet/ugv1/status"
    assert keys.alive("ugv_2") == "mtusp/fleet/ugv_2/alive"
    assert keys.vehicle_of("mtusp/fleet/rover-7/mission") == "rover-7"
    for bad in ("a/b", "*", "", "x y", None):
        with pytest.raises(ValueError):
            keys.status(bad)
    with pytest.raises(ValueError):
        keys.vehicle_of("mtusp/plan")


def test_keys_take_exactly_the_vehicle_ids_log_topics_take():
    from mission_io.mcaplog import topics

    for v in ("ugv1", "a-b_c", "R2", "a/b", "", "x y", "ü", "*"):
        try:
            keys.mission(v)
            ok = True
        except ValueError:
            ok = False
        assert ok == topics.is_vehicle_id(v), v
