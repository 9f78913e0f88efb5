from pathlib import Path

import pytest

from fleet.errors import ScenarioError
from fleet.scenario import load_scenario

EXAMPLE = Path(__file__).resolve().parents[2] / "fleet" / "examples" / "three-mock-rovers.toml"


def test_example_scenario_loads_and_its_map_resolves():
    sc = load_scenario(EXAMPLE)
    assert [v.id for v in sc.vehicles] == ["ugv1", "ugv2", "ugv3"]
    assert sc.vehicles[2].sysid == 3 and sc.vehicles[0].url == "udpout:127.0.0.1:20001"
    assert sc.sensor_range_m == 8.0 and sc.origin_alt_m == 488.0
    assert sc.map_path().is_file()


BASE = """
map = "empty-32-32"
[origin]
lat_deg = 47.0
lon_deg = 8.0
[planner]
sensor_range_m = 5
"""


@pytest.mark.parametrize("extra, message", [
    ("", "at least one"),
    ('[[vehicles]]\nid = "a/b"\nurl = "udpin:127.0.0.1:1"\n', "vehicles\\[0\\].id"),
    ('[[vehicles]]\nid = "a"\n', "url is missing"),
    ('[[vehicles]]\nid = "a"\nbridge = "remote"\n[[vehicles]]\nid = "a"\nbridge = "remote"\n', "not distinct"),
    ('[[vehicles]]\nid = "a"\nbridge = "remote"\nsysid = "one"\n', "sysid"),
])
def test_bad_scenarios_name_the_field(tmp_path, extra, message):
    p = tmp_path / "s.toml"
    p.write_text(BASE + extra)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(p)


def test_remote_vehicle_has_no_url_and_int_range_is_accepted(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE + '[[vehicles]]\nid = "r1"\nbridge = "remote"\n')
    sc = load_scenario(p)
    assert sc.vehicles[0].url is None and sc.sensor_range_m == 5.0


def test_missing_origin_and_unreadable_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('map = "x"\n')
    with pytest.raises(ScenarioError, match="origin"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "none.toml")
