"""Rovers of one mock fleet collide where their bodies touch: both stop and say so."""

from __future__ import annotations

import math

from fleet.mock import MockFleet, RoverSpec

LAT, LON = 47.3977, 8.5456
M_PER_DEG_LAT = 111_319.5
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(LAT))
HOLD = 4


def _east(m: float) -> float:
    return LON + m / M_PER_DEG_LON


def _north(m: float) -> float:
    return LAT + m / M_PER_DEG_LAT


# -- two rovers of one fleet ----------------------------------------------------------------------
def _drive_to(g, sysid: int, lat: float, lon: float) -> None:
    assert g.command(sysid, 400, 1).result == 0                                   # arm
    g.mav.command_int_send(sysid, 1, 0, 192, 0, 0, -1, 1, 0, 0, int(lat * 1e7), int(lon * 1e7), 0)
    assert g.recv("COMMAND_ACK", 3, cond=lambda m: m.command == 192, sysid=sysid).result == 0


def _collision_text(g, sysid: int, timeout: float):
    return g.recv("STATUSTEXT", timeout, sysid=sysid,
                  cond=lambda m: m.severity == 2 and m.text.startswith("Collision"))


def _position(g, sysid: int):
    return g.recv("GLOBAL_POSITION_INT", 3, sysid=sysid)


def test_two_rovers_driven_at_each_other_collide_and_both_stop(gcs):
    specs = [RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=5.0, speed_m_s=2.0),
             RoverSpec(sysid=2, home_lat_deg=LAT, home_lon_deg=_east(12.0), time_scale=5.0, speed_m_s=2.0,
                       robot_radius_m=0.4)]
    with MockFleet.spawn(specs, contact=True) as fleet:
        g1, g2 = gcs(fleet.rovers[0].url), gcs(fleet.rovers[1].url)
        _drive_to(g1, 1, LAT, _east(12.0))
        _drive_to(g2, 2, LAT, LON)
        t1, t2 = _collision_text(g1, 1, 15), _collision_text(g2, 2, 15)
        assert t1 is not None and t2 is not None
        assert t1.text.startswith("Collision with system 2, centres 0.7") and t1.text.endswith("m apart"), t1.text
        assert t2.text.startswith("Collision with system 1, centres 0.7"), t2.text
        for g, sysid in ((g1, 1), (g2, 2)):
            assert g.recv("HEARTBEAT", 3, sysid=sysid, cond=lambda m: m.custom_mode == HOLD) is not None
        g1.drain(), g2.drain()
        p1, p2 = _position(g1, 1), _position(g2, 2)
        gap_m = (p2.lon - p1.lon) * 1e-7 * M_PER_DEG_LON
        assert 0.6 <= gap_m <= 0.75, gap_m            # stopped where they touched (0.3 + 0.4), not through
        assert p1.vx == p1.vy == 0 and p2.vx == p2.vy == 0
        # latched: AUTO/GUIDED refused until disarmed; a disarm clears it
        assert g1.command(1, 176, 1, 15).result == 4                                # FAILED
        assert g1.command(1, 400, 0).result == 0
        assert g1.command(1, 400, 1).result == 0 and g1.command(1, 176, 1, 15).result == 0


def test_two_rovers_passing_at_one_metre_do_not_collide(gcs):
    specs = [RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=5.0, speed_m_s=2.0),
             RoverSpec(sysid=2, home_lat_deg=_north(1.0), home_lon_deg=_east(12.0), time_scale=5.0, speed_m_s=2.0)]
    with MockFleet.spawn(specs, contact=True) as fleet:
        g1, g2 = gcs(fleet.rovers[0].url), gcs(fleet.rovers[1].url)
        _drive_to(g1, 1, LAT, _east(12.0))
        _drive_to(g2, 2, _north(1.0), LON)
        arrived = g1.recv("GLOBAL_POSITION_INT", 15, sysid=1, cond=lambda m: m.lon > int(_east(10.0) * 1e7))
        assert arrived is not None, "rover 1 did not get past rover 2"
        assert g2.recv("GLOBAL_POSITION_INT", 5, sysid=2, cond=lambda m: m.lon < int(_east(2.0) * 1e7)) is not None
        assert _collision_text(g1, 1, 0.5) is None and _collision_text(g2, 2, 0.5) is None


def test_without_contact_rovers_drive_through_each_other(gcs):
    specs = [RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=5.0, speed_m_s=2.0),
             RoverSpec(sysid=2, home_lat_deg=LAT, home_lon_deg=_east(12.0), time_scale=5.0, speed_m_s=2.0)]
    with MockFleet.spawn(specs) as fleet:
        assert fleet.world is None
        g1, g2 = gcs(fleet.rovers[0].url), gcs(fleet.rovers[1].url)
        _drive_to(g1, 1, LAT, _east(12.0))
        _drive_to(g2, 2, LAT, LON)
        assert g1.recv("GLOBAL_POSITION_INT", 15, sysid=1, cond=lambda m: m.lon > int(_east(10.0) * 1e7)) is not None
        assert _collision_text(g1, 1, 0.5) is None


def test_rovers_parked_on_top_of_each_other_drive_apart_without_a_collision(gcs):
    specs = [RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=5.0, speed_m_s=2.0),
             RoverSpec(sysid=2, home_lat_deg=LAT, home_lon_deg=_east(0.2), time_scale=5.0, speed_m_s=2.0)]
    with MockFleet.spawn(specs, contact=True) as fleet:
        g1 = gcs(fleet.rovers[0].url)
        _drive_to(g1, 1, LAT, _east(-8.0))
        assert g1.recv("GLOBAL_POSITION_INT", 15, sysid=1, cond=lambda m: m.lon < int(_east(-6.0) * 1e7)) is not None
        assert _collision_text(g1, 1, 0.5) is None
