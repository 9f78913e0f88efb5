"""mission_io.protocol: upload, download, clear, re-upload and faults against the loopback mock rover (fleet.mock)."""

from __future__ import annotations

import time

import pytest

from mission_io.errors import MissionError, MissionTimeoutError
from mission_io.items import Mission, RawItem, Waypoint
from mission_io.link import MavLink
from mission_io.protocol import clear_mission, compare_missions, download_mission, start_mission, upload_mission

from fleet.mock import MockFleet, RoverSpec  # noqa: E402

HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
FAST = dict(timeout_s=0.3, retries=3)


def _mission(n: int, flavour: str, vid: str = "ugv1", shift: float = 0.0) -> Mission:
    wps = [Waypoint(47.0 + 1e-5 * i + shift, 8.0 + 2e-5 * i, 0.0, 2.0 if i == 0 else None, 5.0 if i % 4 == 0 else 0.0)
           for i in range(n)]
    return Mission.from_waypoints(vid, wps, flavour)


def _home_only(flavour: str, items) -> bool:
    """What a cleared vehicle reads back: nothing (PX4) or just its home (ArduPilot)."""
    return len(items) == 0 if flavour == "px4" else len(items) <= 1


@pytest.fixture(scope="module", params=["ardupilot", "px4"])
def rover(request):
    with MockFleet.spawn([RoverSpec(sysid=1, flavour=request.param, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            yield request.param, link


def test_upload_download_identical_clear_reupload(rover):
    flavour, link = rover
    first = _mission(30, flavour)
    result = upload_mission(link, 1, first, **FAST)
    assert result.verified and result.items == len(first.items)
    if flavour == "ardupilot":  # ArduPilot asks with the deprecated float MISSION_REQUEST
        assert result.float_requests == len(first.items)
    back = download_mission(link, 1, **FAST)
    assert back.flavour == flavour
    assert compare_missions(first, list(back.items), skip_home=flavour == "ardupilot") == ""
    assert [w.latitude_deg for w in back.waypoints] == pytest.approx([w.latitude_deg for w in first.waypoints])
    clear_mission(link, 1, **FAST)
    assert _home_only(flavour, download_mission(link, 1, **FAST).items)
    second = _mission(12, flavour, shift=1e-3)
    upload_mission(link, 1, second, **FAST)
    back = download_mission(link, 1, **FAST)
    assert len(back.items) == len(second.items)
    assert compare_missions(second, list(back.items), skip_home=flavour == "ardupilot") == ""


def test_refused_upload_is_named_and_cleared():
    with MockFleet.spawn([RoverSpec(sysid=1, refuse_next_upload=True, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 5.0)
            with pytest.raises(MissionError) as info:
                upload_mission(link, 1, _mission(10, "ardupilot"), **FAST)
            err = info.value
            assert (err.vehicle, err.step, err.result) == ("ugv1 (system 1)", "upload", "MAV_MISSION_DENIED")
            assert err.mission_state == "cleared" and "cleared" in str(err)
            assert _home_only("ardupilot", download_mission(link, 1, **FAST).items)


def test_rejected_item_leaves_ardupilot_half_written_and_we_say_so():
    """ArduPilot does not roll back: the items before the bad one are already replaced."""
    with MockFleet.spawn([RoverSpec(sysid=1, upload_commit="in_place", **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 5.0)
            old = _mission(10, "ardupilot")
            upload_mission(link, 1, old, **FAST)
            new = _mission(10, "ardupilot", shift=1e-3)
            items = list(new.items)
            items[6] = RawItem(6, 2, 31999)  # a command no autopilot knows
            with pytest.raises(MissionError) as info:
                upload_mission(link, 1, Mission("ugv1", "ardupilot", tuple(items)), on_failure="leave", **FAST)
            assert info.value.result == "MAV_MISSION_UNSUPPORTED" and info.value.mission_state == "unknown"
            assert "on item 6" in str(info.value) and "unknown" in str(info.value)
            back = download_mission(link, 1, **FAST).items
            # neither mission: new items before 6, old after
            assert back[2].x == new.items[2].x and back[8].x == old.items[8].x


def test_a_rover_that_never_answers_times_out_naming_the_step():
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)]) as fleet:
        rover = fleet.rovers[0]
        with MavLink(rover.url) as link:
            link.wait_heartbeat(1, 5.0)
            rover.hang()
            try:
                with pytest.raises(MissionTimeoutError) as info:
                    upload_mission(link, 1, _mission(10, "ardupilot"), timeout_s=0.1, retries=2)
            finally:
                rover.resume()
            err = info.value
            assert err.result == "timeout waiting for MISSION_REQUEST 0" and "3 tries in 0.45 s" in str(err)
            assert err.mission_state == "unknown"


def test_twenty_percent_packet_loss_still_uploads_verified():
    with MockFleet.spawn([RoverSpec(sysid=1, loss=0.2, loss_seed=3, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 10.0)
            mission = _mission(40, "ardupilot")
            result = upload_mission(link, 1, mission, timeout_s=0.05, retries=12)
            assert result.verified and result.resends > 0
            back = download_mission(link, 1, timeout_s=0.05, retries=12)
            assert compare_missions(mission, list(back.items), skip_home=True) == ""


def test_a_slow_link_waits_for_its_answers_instead_of_resending_each_item():
    """300 ms each way (a 600 ms round trip, over the 0.5 s step timeout the bridge uses): the wait
    follows the slowest answer seen, so only each exchange's first step is resent (issue 26)."""
    with MockFleet.spawn([RoverSpec(sysid=1, latency_ms=300, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 10.0)
            mission = _mission(12, "ardupilot")
            result = upload_mission(link, 1, mission, timeout_s=0.5, retries=3)
            assert result.verified and result.items == len(mission.items)
            assert result.resends <= 4, result.resends  # not one (or more) per item


def test_over_a_slow_link_commands_are_not_resent_and_a_read_back_takes_a_few_round_trips():
    """300 ms each way: once the round trip is measured, the start's five commands go once each, and
    reading 40 items back (ArduPilot: four requests outstanding) takes about 11 round trips, not 41."""
    with MockFleet.spawn([RoverSpec(sysid=1, latency_ms=300, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 10.0)
            mission = _mission(39, "ardupilot")  # 40 items with the home
            upload_mission(link, 1, mission, timeout_s=0.5, retries=3, verify=False)
            sent = []
            link.add_tap(lambda direction, sysid, raw, t_ns: direction == "tx" and sent.append(int.from_bytes(raw[7:10], "little")))
            t0 = time.monotonic()
            back = download_mission(link, 1, timeout_s=0.5, retries=3)
            read_s = time.monotonic() - t0
            assert compare_missions(mission, list(back.items), skip_home=True) == ""
            assert read_s < 20 * 0.6, read_s  # one item per round trip would be 41 x 0.6 s
            sent.clear()
            start_mission(link, 1, timeout_s=0.5, retries=3)
            assert sent.count(76) == 5, sent  # COMMAND_LONG: HOLD, current item, arm, AUTO, MISSION_START




def test_concurrent_calls_on_one_target_are_serialised(rover):
    import threading

    flavour, link = rover
    missions = [_mission(15, flavour, shift=k * 1e-3) for k in range(3)]
    results, errors = [], []

    def go(m):
        try:
            results.append(upload_mission(link, 1, m, **FAST))
        except Exception as exc:  # collected and asserted below
            errors.append(exc)

    threads = [threading.Thread(target=go, args=(m,)) for m in missions]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=20)
    assert not errors and len(results) == 3 and all(r.verified for r in results)


class _DropFirstAck:
    """A UDP relay between us and a rover that loses the rover's first MISSION_ACK."""

    def __init__(self, rover_port: int) -> None:
        import socket
        import threading

        from mission_io.link import mavutil

        self._parser = mavutil.mavlink.MAVLink(None)
        self.client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.client.bind(("127.0.0.1", 0))
        self.port = self.client.getsockname()[1]
        self.rover = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rover.connect(("127.0.0.1", rover_port))
        self.peer = None
        self.dropped = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import select

        while not self._stop.is_set():
            ready, _, _ = select.select([self.client, self.rover], [], [], 0.05)
            for sock in ready:
                data, addr = sock.recvfrom(65536)
                if sock is self.client:
                    self.peer = addr
                    self.rover.send(data)
                    continue
                msgs = self._parser.parse_buffer(data) or []
                if not self.dropped and any(m.get_type() == "MISSION_ACK" for m in msgs):
                    self.dropped += 1
                    continue
                if self.peer:
                    self.client.sendto(data, self.peer)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.client.close()
        self.rover.close()


def test_a_lost_final_ack_is_settled_by_reading_the_mission_back():
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)]) as fleet:
        relay = _DropFirstAck(fleet.rovers[0].port)
        try:
            with MavLink(f"udpout:127.0.0.1:{relay.port}") as link:
                link.wait_heartbeat(1, 5.0)
                result = upload_mission(link, 1, _mission(10, "ardupilot"), verify=False, timeout_s=0.1, retries=2)
            assert relay.dropped == 1
            assert result.ack_lost and result.verified  # read back although verify=False: it had to be
        finally:
            relay.close()


def test_start_arms_sets_auto_and_the_rover_drives_the_mission():
    import time

    from mission_io.protocol import start_mission

    with MockFleet.spawn([RoverSpec(sysid=1, time_scale=20.0, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 5.0)
            upload_mission(link, 1, _mission(4, "ardupilot"), **FAST)
            seqs = []
            link.subscribe(1, lambda m: seqs.append(m.seq) if m.get_type() == "MISSION_CURRENT" else None)
            start_mission(link, 1, vehicle="ugv1", **FAST)
            deadline = time.monotonic() + 4.0
            hb = link.heartbeat(1)
            while not (hb.armed and hb.custom_mode == 10 and seqs and max(seqs) >= 3) and time.monotonic() < deadline:
                time.sleep(0.05)
                hb = link.heartbeat(1)
            assert hb.armed and hb.custom_mode == 10  # ArduPilot Rover AUTO
            assert max(seqs) >= 3  # past the home, speed and first waypoints


def test_a_lossy_upload_that_gives_up_leaves_no_partial_mission():
    """20 % loss both ways and a GCS that gives up early (the patient one completes: see the test
    above): the upload fails saying the mission was cleared, and the rover holds nothing, not a
    mix of old and new items (ArduPilot writes an upload in place; the clear, asked again until
    the rover's side of the upload has timed out, is what makes it so)."""
    old, new = _mission(12, "ardupilot"), _mission(30, "ardupilot")
    with MockFleet.spawn([RoverSpec(sysid=1, loss=0.2, loss_seed=1, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 10.0)
            assert upload_mission(link, 1, old, timeout_s=0.3, retries=20).verified
            with pytest.raises(MissionError) as info:
                upload_mission(link, 1, new, timeout_s=0.03, retries=1)
            back = download_mission(link, 1, timeout_s=0.3, retries=20)
    assert info.value.mission_state == "cleared" and "cleared" in str(info.value), str(info.value)
    assert len(back.items) <= 1  # nothing but (on ArduPilot) the home
