"""MockFleet: rovers spawned, reachable at their URLs, found by system id, every process stopped on exit."""

from __future__ import annotations

import pytest

from fleet.mock import MockFleet, MockSpecError, RoverSpec

HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456)


def test_spawned_rovers_answer_at_their_urls_and_are_gone_after_close(gcs):
    with MockFleet.spawn([RoverSpec(sysid=4, **HOME), RoverSpec(sysid=5, **HOME)]) as fleet:
        four, five = fleet.rover(4), fleet.rover(5)
        assert four.url != five.url and four.pid != five.pid and four.alive() and five.alive()
        assert four.url.startswith("udpout:127.0.0.1:") and five.mavsdk_url.startswith("udpout://127.0.0.1:")
        assert gcs(four.url).recv("HEARTBEAT", 3, sysid=4) is not None
        with pytest.raises(LookupError, match="sysid 6"):
            fleet.rover(6)
    assert not four.alive() and not five.alive()


def test_rovers_sharing_a_port_share_one_process(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME), RoverSpec(sysid=2, **HOME)], shared_port=True,
                         transport="tcp") as fleet:
        one, two = fleet.rovers
        assert one.url == two.url and one.pid == two.pid
        g = gcs(one.url)
        assert {g.recv("HEARTBEAT", 3, sysid=s).get_srcSystem() for s in (1, 2)} == {1, 2}


def test_what_cannot_be_spawned_is_refused_before_anything_starts():
    with pytest.raises(MockSpecError, match="at least one"):
        MockFleet.spawn([])
    with pytest.raises(MockSpecError, match="transport='ftp'"):
        MockFleet.spawn([RoverSpec(sysid=1, **HOME)], transport="ftp")
    with pytest.raises(MockSpecError, match="sysids must differ"):
        MockFleet.spawn([RoverSpec(sysid=1, **HOME), RoverSpec(sysid=1, **HOME)])
    with pytest.raises(MockSpecError, match="32 bytes"):
        MockFleet.spawn([RoverSpec(sysid=1, **HOME)], signing_key=b"short")
