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


def test_the_operator_keys_name_is_no_vehicle_id():
    """``mtusp/fleet/command`` is the operator's key under the vehicles' prefix: a rover called
    ``command`` would share it, so every key and fleet's callers refuse that id in one line (the plan
    document and the log topics, which have no such key, still take it)."""
    from mission_io.mcaplog import topics
    from mtusp.document import check_vehicle_id

    assert keys.FLEET_COMMAND == f"{keys.PREFIX}/command" and "command" in keys.RESERVED_IDS
    for build in (keys.status, keys.alive, keys.mission, keys.command, keys.mavlink, keys.check_vehicle_id):
        with pytest.raises(ValueError, match="^vehicle id 'command' is reserved: mtusp/fleet/command is the "
                                             "operator's fleet-command key; name the rover otherwise$"):
            build("command")
    assert keys.status("Command") == "mtusp/fleet/Command/status" and keys.status("commands")
    assert check_vehicle_id("command") == "command" and topics.status("command") == "/fleet/command/status"
