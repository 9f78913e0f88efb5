"""mission_io.handover: the flavour check, the hold of a driving rover, the upload and the start, in
that order, on the mock rover over loopback (both flavours)."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.cancel import Cancel  # noqa: E402
from mission_io.errors import MissionError  # noqa: E402
from mission_io.flavour import Flavour  # noqa: E402
from mission_io.handover import Handover, StepTiming, check_flavour, hand_over  # noqa: E402
from mission_io.items import Mission, Waypoint  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.protocol import download_mission, is_driving  # noqa: E402

FAST = StepTiming(timeout_s=0.5, retries=3, heartbeat_timeout_s=5.0)
OTHER = {Flavour.ARDUPILOT: Flavour.PX4, Flavour.PX4: Flavour.ARDUPILOT}


def _mission(flavour, n: int = 4, step_deg: float = 2e-4) -> Mission:
    return Mission.from_waypoints("ugv2", [Waypoint(47.0 + step_deg * i, 8.0) for i in range(n)], flavour)


def _rover(flavour):
    return MockFleet.spawn([RoverSpec(sysid=2, flavour=flavour.value, home_lat_deg=47.0, home_lon_deg=8.0,
                                      speed_m_s=2.0, time_scale=2.0)])


@pytest.mark.parametrize("flavour", list(Flavour))
def test_a_mission_for_another_flavour_is_refused_or_re_encoded(flavour):
    with _rover(flavour) as fleet, MavLink(fleet.rovers[0].url) as link:
        link.wait_heartbeat(2, timeout=5.0)
        before = download_mission(link, 2, timeout_s=0.5).items  # ArduPilot: its home alone
        wrong = _mission(OTHER[flavour])
        with pytest.raises(MissionError, match=f"heartbeat says {flavour}, the mission is encoded for {OTHER[flavour]}"):
            hand_over(link, 2, wrong, vehicle="ugv2", timing=FAST, start=True)
        assert download_mission(link, 2, timeout_s=0.5).items == before and len(before) <= 1  # nothing changed
        matched = check_flavour(link, 2, wrong, vehicle="ugv2", match_flavour=True)
        assert matched.flavour is flavour and matched.waypoints == wrong.waypoints
        done = hand_over(link, 2, wrong, vehicle="ugv2", timing=FAST, match_flavour=True)
        assert done.mission == matched and done.result.verified and not done.started and not done.held


@pytest.mark.parametrize("flavour", list(Flavour))
def test_each_step_runs_in_order_and_a_driving_rover_is_held_then_started_again(flavour, until):
    seen: list[str] = []
    with _rover(flavour) as fleet, MavLink(fleet.rovers[0].url) as link:
        link.wait_heartbeat(2, timeout=5.0)
        first = hand_over(link, 2, _mission(flavour, 6), vehicle="ugv2", timing=FAST, start=True,
                          settings=lambda: seen.append("settings"), fence=lambda: seen.append("fence") or "fenced",
                          on_uploaded=lambda d: seen.append(f"uploaded {d.result.items}"))
        assert seen == ["settings", f"uploaded {len(first.mission.items)}", "fence"]
        assert first.fence == "fenced" and first.started and first.result.verified
        assert until(lambda: is_driving(link, 2))
        done = Handover()
        hand_over(link, 2, _mission(flavour, 5, 1e-4), vehicle="ugv2", timing=FAST, done=done, restart_held=True)
        assert done.held and done.started  # held for the replacement, then driving the new mission
        assert until(lambda: is_driving(link, 2))
        assert len(download_mission(link, 2, timeout_s=0.5).items) == len(done.mission.items)


def test_a_cancel_before_the_hold_changes_nothing_and_one_after_the_upload_stops_the_start():
    with _rover(Flavour.ARDUPILOT) as fleet, MavLink(fleet.rovers[0].url) as link:
        link.wait_heartbeat(2, timeout=5.0)
        before = download_mission(link, 2, timeout_s=0.5).items
        cancel = Cancel()
        cancel.cancel()
        done = Handover()
        with pytest.raises(MissionError, match="interrupted") as refused:
            hand_over(link, 2, _mission(Flavour.ARDUPILOT), vehicle="ugv2", timing=FAST, done=done, cancel=cancel,
                      start=True)
        assert refused.value.mission_state == "unchanged"
        assert done.result is None and download_mission(link, 2, timeout_s=0.5).items == before
        late = Cancel()
        done = hand_over(link, 2, _mission(Flavour.ARDUPILOT), vehicle="ugv2", timing=FAST, start=True, cancel=late,
                         on_uploaded=lambda d: late.cancel(), fence=lambda: "fenced")
        assert done.result.verified and not done.started and done.fence == ""
        assert not link.heartbeat(2).armed
