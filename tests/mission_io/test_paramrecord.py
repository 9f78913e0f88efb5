"""mission_io.paramrecord: the record of the parameters the product changed, and putting them back."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.errors import MissionFileError  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.navsettings import ParamChange  # noqa: E402
from mission_io.paramrecord import ParamRecord, merge_changes, record_path, restore_params  # noqa: E402
from mission_io.params import VehicleParams  # noqa: E402


def test_a_parameter_keeps_its_first_old_value_and_the_record_round_trips(tmp_path):
    record = ParamRecord("ugv1", 1, "udpout:127.0.0.1:1", "ardupilot")
    record = merge_changes(record, [ParamChange("WP_SPEED", 2.0, 1.0)], upload={"ok": True})
    record = merge_changes(record, [ParamChange("WP_SPEED", 1.0, 1.5)])
    assert [(c.name, c.old, c.new) for c in record.changes] == [("WP_SPEED", 2.0, 1.5)]
    assert len(record.uploads) == 1 and record.uploads[0]["ok"] and record.uploads[0]["t"]
    path = record.write(record_path(tmp_path, "ugv1"))
    assert path.name == "params-ugv1.json" and ParamRecord.read(path) == record
    path.write_text('{"vehicle": "ugv1", "changes": [{"name": "X", "old": "nan", "new": 1}]}')
    with pytest.raises(MissionFileError, match="is not a parameter record .*non-finite value for X"):
        ParamRecord.read(path)


def test_restore_sets_the_old_values_back_on_the_rover():
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            params = VehicleParams(link, 1, vehicle="ugv1", timeout_s=0.3, retries=3)
            old = params.get("WP_RADIUS")
            params.set("WP_RADIUS", old + 0.5)
            record = merge_changes(ParamRecord("ugv1", 1, "", "ardupilot"), [ParamChange("WP_RADIUS", old, old + 0.5)])
            done = restore_params(params, record)
            assert [(c.name, c.new) for c in done] == [("WP_RADIUS", pytest.approx(old))]
            assert VehicleParams(link, 1, timeout_s=0.3).get("WP_RADIUS") == pytest.approx(old)
            assert restore_params(params, record) == []  # already back: nothing set
