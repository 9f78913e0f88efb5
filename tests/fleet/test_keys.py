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


@pytest.mark.parametrize("vehicle", ["ugv1", "a-b_c", "R2", "0", "UGV_2-b"])
def test_keys_and_log_topics_take_the_same_good_vehicle_ids(vehicle):
    from mission_io.mcaplog import topics

    assert keys.mission(vehicle) == f"mtusp/fleet/{vehicle}/mission"
    assert keys.vehicle_of(keys.status(vehicle)) == vehicle
    assert topics.status(vehicle) == f"/fleet/{vehicle}/status"


@pytest.mark.parametrize("vehicle", ["a/b", "", "x y", "ü", "*", "**", "a$", "ugv1\n", None, 7])
def test_keys_and_log_topics_refuse_the_same_bad_vehicle_ids(vehicle):
    from mission_io.mcaplog import LogError, topics

    with pytest.raises(ValueError, match="vehicle id"):
        keys.mission(vehicle)
    with pytest.raises(LogError, match="vehicle id"):
        topics.status(vehicle)
