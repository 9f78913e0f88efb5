"""The floor the rovers of several processes share: slots round-trip, hits reported and taken once."""

from __future__ import annotations

import pytest

from fleet.mock.world import World


def test_world_slots_round_trip_and_hits():
    world = World.create()
    try:
        other = World(world.path)          # what a second process maps
        for k in range(20):
            world.publish(3, 0.4, float(k), 1.0e8 + k, 2.0e7)
        track = other.track(3)
        assert track.radius_m == 0.4 and len(track.samples) == 16
        assert [s[0] for s in track.samples] == [float(k) for k in range(4, 20)]
        assert other.others(5) == [track] and other.others(3) == []
        other.report_hit(3, 5, 0.61, (1.5e8, 2.5e7))
        assert world.take_hit(3) == (5, pytest.approx(0.61), (1.5e8, 2.5e7)) and world.take_hit(3) is None
        world.leave(3)
        assert other.track(3) is None
        other.close()
    finally:
        world.remove()
