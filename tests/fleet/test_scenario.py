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
    ('[[vehicles]]\nid = "command"\nbridge = "remote"\n', "vehicles\\[0\\].id: vehicle id 'command' is reserved"),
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


VEHICLE = '[[vehicles]]\nid = "ugv1"\nbridge = "remote"\n'


@pytest.mark.parametrize("text, message", [
    (BASE.replace("sensor_range_m", "sensor_rang_m") + VEHICLE, r"unknown key planner.sensor_rang_m \(did you mean 'sensor_range_m'\?\)"),
    (BASE + VEHICLE + "sysd = 2\n", r"unknown key vehicles\[0\].sysd \(did you mean 'sysid'\?\)"),
    ("colour = 3\n" + BASE + VEHICLE, r"unknown key colour"),
    (BASE + "[vehicle]\nsteering = 'car'\n" + VEHICLE, r"\[vehicle\]: a car-steered vehicle needs turn_radius_m"),
    (BASE + "[vehicle]\nsteering = 'tank'\n" + VEHICLE, r"steering 'tank'"),
    (BASE + "[vehicle]\nspeed_m_s = -1\n" + VEHICLE, r"speed_m_s"),
    (BASE + "[vehicle]\nseparation_m = -0.5\n" + VEHICLE, r"vehicle.separation_m = -0.5 must be a finite number >= 0"),
])
def test_unknown_keys_and_bad_vehicle_blocks_are_errors(tmp_path, text, message):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(p)


def test_vehicle_block_and_cell_size_reach_the_planned_area(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE.replace('map = "empty-32-32"', 'map = "turtlebot3_world"')
                 + "cell_m = 0.2\n[vehicle]\nsteering = 'car'\nturn_radius_m = 0.9\nspeed_m_s = 0.5\n"
                 + "robot_radius_m = 0.1\n" + VEHICLE)
    sc = load_scenario(p)
    assert sc.resolution_m is None  # a ROS map carries its own
    assert sc.vehicle_model.steering == "car" and sc.vehicle_model.turn_radius_m == 0.9
    area = sc.load_area()
    assert area.resolution == pytest.approx(0.2)
    import mtusp
    fine = mtusp.load_map("turtlebot3_world")
    assert fine.resolution == pytest.approx(0.05)
    # coarser cells, and the inflated obstacles leave fewer free cells than the plain coarsening
    plain = mtusp.coarsen(fine, 0.2)
    assert area.shape == plain.shape and area.free.sum() < plain.free.sum()


def test_the_separation_reaches_the_coordinator_and_defaults_to_0_3_m(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE + VEHICLE)
    assert load_scenario(p).coordinator_config().separation_m == 0.3
    p.write_text(BASE + "[vehicle]\nrobot_radius_m = 0.3\nseparation_m = 0.5\n" + VEHICLE)
    sc = load_scenario(p)
    assert sc.separation_m == 0.5 and sc.coordinator_config().separation_m == 0.5
    assert sc.coordinator_config().separation.separation_m == 0.5   # the live separation keeps the same gap


def test_explicit_default_lease_is_not_overridden(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE + "[zenoh]\nlease_ms = 3000\n" + VEHICLE)
    sc = load_scenario(p)
    assert sc.zenoh_settings().lease_ms == 3000
    assert sc.zenoh_settings(lease_ms=1000).lease_ms == 1000  # an explicit 1000 on the command line wins


def _with_vehicle(tmp_path, vehicle: str) -> Path:
    """A scenario file of BASE and one ``[[vehicles]]`` entry ``ugv1`` with the fields ``vehicle``."""
    p = tmp_path / "s.toml"
    p.write_text(BASE + '[[vehicles]]\nid = "ugv1"\n' + vehicle)
    return p


def test_a_bad_vehicle_url_is_refused_when_the_scenario_is_read(tmp_path):
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.url: MAVLink URL 'foo:bar'"):
        load_scenario(_with_vehicle(tmp_path, 'url = "foo:bar"\n'))
    url = load_scenario(_with_vehicle(tmp_path, 'url = "udpin://0.0.0.0:14550"\n')).vehicles[0].url
    assert url == "udpin:0.0.0.0:14550"  # MAVSDK's spelling, normalised


@pytest.mark.parametrize("url, normal", [("/dev/ttyUSB0", "serial:/dev/ttyUSB0:57600"),
                                         ("serial:/dev/ttyACM0:115200", "serial:/dev/ttyACM0:115200"),
                                         ("serial:///dev/ttyUSB1:57600", "serial:/dev/ttyUSB1:57600")])
def test_serial_vehicle_urls_are_accepted_and_normalised(tmp_path, url, normal):
    assert load_scenario(_with_vehicle(tmp_path, f'url = "{url}"\n')).vehicles[0].url == normal
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.url: serial link .*baud rate 1234"):
        load_scenario(_with_vehicle(tmp_path, 'url = "serial:/dev/ttyUSB0:1234"\n'))


def test_a_vehicle_flavour_is_checked_when_the_scenario_is_read(tmp_path):
    udp = 'url = "udpin:0.0.0.0:14550"\n'
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.flavour 'px5' is not one of ardupilot, px4"):
        load_scenario(_with_vehicle(tmp_path, udp + 'flavour = "px5"\n'))
    assert load_scenario(_with_vehicle(tmp_path, udp + 'flavour = "px4"\n')).vehicles[0].flavour == "px4"
    # mission_io.flavour.DEFAULT_FLAVOUR
    assert load_scenario(_with_vehicle(tmp_path, udp)).vehicles[0].flavour == "ardupilot"
