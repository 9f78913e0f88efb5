"""Faults on demand: power loss, silence, hang, loss, latency, a refused upload, an empty battery."""

from __future__ import annotations

import time

import pytest

from fleet.mock import MockFleet, RoverSpec

LAT, LON = 47.3977, 8.5456
HOME = dict(home_lat_deg=LAT, home_lon_deg=LON)


def _heartbeats(g, seconds: float, sysid: int = 1) -> int:
    return len(g.collect("HEARTBEAT", seconds, sysid=sysid))


def test_drop_at_a_given_time_then_signal_drop_and_back(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, drop_at_s=4.0, **HOME)]) as fleet:
        started = time.monotonic()
        rover = fleet.rovers[0]
        g = gcs(rover.url)
        assert g.recv("HEARTBEAT", 3.0, sysid=1) is not None
        time.sleep(max(0.0, started + 4.2 - time.monotonic()))   # past drop_at_s (the rover started before `started`)
        g.drain()
        assert _heartbeats(g, 1.5) == 0 and rover.alive()
        assert g.command(1, 400, 1, timeout=0.5) is None       # input ignored too
        rover.undrop()
        g.heartbeat()
        assert g.recv("HEARTBEAT", 2.0, sysid=1) is not None


def test_signal_drop_hang_resume_kill(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)]) as fleet:
        rover = fleet.rovers[0]
        g = gcs(rover.url)
        assert g.recv("HEARTBEAT", 2, sysid=1) is not None
        rover.drop()
        time.sleep(0.2)
        g.drain()
        assert _heartbeats(g, 1.3) == 0 and rover.alive()
        rover.undrop()
        assert g.recv("HEARTBEAT", 2, sysid=1) is not None
        rover.hang()
        time.sleep(0.2)
        g.drain()
        assert _heartbeats(g, 1.3) == 0 and rover.alive()
        rover.resume()
        assert g.recv("HEARTBEAT", 2, sysid=1) is not None
        rover.kill()
        assert not rover.alive() and rover._proc.popen.returncode == -9
        g.drain()
        assert _heartbeats(g, 1.2) == 0


def test_latency_delays_each_direction(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, latency_ms=150, **HOME), RoverSpec(sysid=2, **HOME)]) as fleet:
        slow, fast = (gcs(r.url) for r in fleet.rovers)
        timings = {}
        for name, g, sysid in (("slow", slow, 1), ("fast", fast, 2)):
            g.recv("HEARTBEAT", 2, sysid=sysid)
            t0 = time.monotonic()
            assert g.command(sysid, 512, 148).result == 0
            timings[name] = time.monotonic() - t0
        assert timings["slow"] >= 0.29 and timings["fast"] < timings["slow"], timings  # 150 ms each way, at least


def test_refuse_next_upload_once(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, refuse_next_upload=True, **HOME)]) as fleet:
        g = gcs(fleet.rovers[0].url)
        items = [g.item(1, i, LAT, LON, current=int(i == 0)) for i in range(3)]
        assert g.upload(1, items)[0] == 14       # MAV_MISSION_DENIED
        assert g.upload(1, items)[0] == 0


def test_battery_drains_while_driving_and_runs_out(gcs):
    spec = RoverSpec(sysid=1, battery_s=20.0, time_scale=20.0, speed_m_s=2.0, **HOME)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        far = [g.item(1, 0, LAT, LON, current=1), g.item(1, 1, LAT + 0.01, LON)]   # 1.1 km: beyond the battery
        assert g.upload(1, far)[0] == 0
        full = g.recv("SYS_STATUS", 2, sysid=1)
        assert full.battery_remaining == 100
        assert g.command(1, 400, 1).result == 0
        assert g.command(1, 300).result == 0
        text = g.recv("STATUSTEXT", 4, cond=lambda m: "Battery" in m.text, sysid=1)
        assert text is not None and text.severity <= 2
        empty = g.recv("SYS_STATUS", 2, sysid=1)
        assert empty.battery_remaining == 0 and empty.voltage_battery < full.voltage_battery
        hb = g.recv("HEARTBEAT", 2, sysid=1)
        assert hb.system_status == 5 and not hb.base_mode & 128       # CRITICAL, disarmed
        p1 = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        assert 30 < p1.x < 50                                           # 20 s at 2 m/s, then stopped
        assert g.command(1, 400, 1).result == 4                          # cannot arm again
        time.sleep(0.5)
        g.drain()
        assert g.recv("LOCAL_POSITION_NED", 2, sysid=1).x == pytest.approx(p1.x, abs=1e-3)


def test_twenty_percent_loss_atomic_upload_completes_or_times_out_never_partial(gcs, mavsdk_kit, run_async):
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from mavsdk.plugins.mission_raw import MissionItem, MissionRawError

    def mission(n: int, dlat: float) -> list:
        return [MissionItem(i, 6, 16, int(i == 0), 1, 0.0, 0.0, 0.0, 0.0, int(round((LAT + i * dlat) * 1e7)),
                            int(round(LON * 1e7)), 0.0, 0) for i in range(n)]

    new = mission(100, -1e-5)
    outcomes: list[str] = []

    async def scenario(url):
        async with mavsdk_kit.session(url) as m:
            system = (await mavsdk_kit.systems(m, [1], timeout=15))[1]
            raw = MissionRawAsync(system)
            try:
                await raw.upload_mission(new)
                outcomes.append("completed")
            except MissionRawError as exc:
                assert exc.result.name == "TIMEOUT", exc.result     # a clear timeout, nothing else
                outcomes.append("timeout")

    spec = RoverSpec(sysid=1, loss=0.2, loss_seed=11, upload_commit="atomic", upload_item_interval_ms=0, **HOME)
    with MockFleet.spawn([spec]) as fleet:
        url = fleet.rovers[0].url
        g = gcs(url)
        old = [g.item(1, i, LAT + i * 1e-5, LON, current=int(i == 0)) for i in range(4)]
        assert _patient_upload(g, old), "4-item upload never completed at 20% loss"
        run_async(scenario(fleet.rovers[0].mavsdk_url), timeout=90)
        # read back through the same lossy link, patiently: wait out the vehicle's own 8 s upload timeout
        deadline = time.monotonic() + 20
        back = None
        while back is None and time.monotonic() < deadline:
            back = _patient_download(g)
    assert back is not None, "could not read the mission back"
    lats = [m.x for m in back][1:]
    expect_old = [round((LAT + i * 1e-5) * 1e7) for i in range(1, 4)]
    expect_new = [round((LAT - i * 1e-5) * 1e7) for i in range(1, 100)]
    assert lats in (expect_old, expect_new), f"partial mission after {outcomes}: {len(lats) + 1} items"
    assert (lats == expect_new) == (outcomes == ["completed"])


def _patient_upload(g, items: list, tries: int = 20) -> bool:
    """Upload, starting over (a new MISSION_COUNT) after 0.6 s of silence; True once accepted."""
    for _ in range(tries):
        g.mav.mission_count_send(1, 1, len(items), 0)
        while True:
            msg = g.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 0.6, sysid=1)
            if msg is None:
                break
            if msg.get_type() == "MISSION_ACK":
                if msg.type == 0:
                    return True
                break
            g.mav.send(items[msg.seq])
    return False


def _patient_download(g, tries: int = 8):
    """Download with re-requests (what a GCS does on a lossy link); None if the vehicle keeps refusing."""
    count = None
    for _ in range(tries):
        g.mav.mission_request_list_send(1, 1, 0)
        msg = g.recv(["MISSION_COUNT", "MISSION_ACK"], 0.4, sysid=1)
        if msg is not None and msg.get_type() == "MISSION_COUNT":
            count = msg.count
            break
        if msg is not None:          # MAV_MISSION_DENIED: an upload is still open on the vehicle
            time.sleep(0.5)
    if count is None:
        return None
    items = []
    for seq in range(count):
        for _ in range(tries):
            g.mav.mission_request_int_send(1, 1, seq, 0)
            item = g.recv("MISSION_ITEM_INT", 0.3, cond=lambda m, s=seq: m.seq == s, sysid=1)
            if item is not None:
                items.append(item)
                break
        else:
            return None
    return items


def test_rover_process_stops_when_its_parent_dies():
    import os
    import signal
    import subprocess
    import sys

    code = ("from fleet.mock import MockFleet, RoverSpec\n"
            "import time\n"
            "f = MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=1.0, home_lon_deg=2.0)])\n"
            "print(f.rovers[0].pid, flush=True)\n"
            "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        rover_pid = int(parent.stdout.readline())
        parent.send_signal(signal.SIGKILL)               # no cleanup at all
        parent.wait(timeout=5)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            try:
                os.kill(rover_pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            os.kill(rover_pid, signal.SIGKILL)
            pytest.fail("the rover outlived its parent by 5 s")
    finally:
        if parent.poll() is None:
            parent.kill()
        parent.stdout.close()
