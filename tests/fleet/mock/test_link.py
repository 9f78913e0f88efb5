"""The rover's link: latency each way, loss, MAVLink 2 signing (only correctly signed messages obeyed)."""

from __future__ import annotations

import hashlib
import time

from fleet.mock import MockFleet, RoverSpec


LAT, LON = 47.3977, 8.5456
HOME = dict(home_lat_deg=LAT, home_lon_deg=LON)
KEY = hashlib.sha256(b"mtusp mock rover test").digest()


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


def test_unsigned_and_wrongly_signed_commands_are_refused(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)], signing_key=KEY) as fleet:
        url = fleet.rovers[0].url
        good = gcs(url, key=KEY, sysid=245)
        unsigned = gcs(url, sysid=246)
        wrong = gcs(url, key=hashlib.sha256(b"not the key").digest(), sysid=247)
        hb = good.recv("HEARTBEAT", 3, sysid=1)
        assert hb is not None and hb._signed          # the rover signs, and the signature checks out
        for g in (unsigned, wrong):
            g.heartbeat()
            assert g.command(1, 400, 1, timeout=0.7) is None          # no ACK: the arm was dropped
            g.mav.mission_request_list_send(1, 1, 0)
            assert g.recv("MISSION_COUNT", 0.4) is None
        assert good.recv("HEARTBEAT", 2, cond=lambda m: not m.base_mode & 128, sysid=1) is not None
        assert good.command(1, 400, 1).result == 0
        assert good.recv("HEARTBEAT", 2, cond=lambda m: m.base_mode & 128, sysid=1) is not None
        # what the others hear of the rover is signed with a key they do not have: they accept none of it
        assert wrong.recv("HEARTBEAT", 1.2, sysid=1) is None
        # a replayed signed command (same signature timestamp) is refused
        frame = good.mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(good.mav)
        good.conn.write(frame)
        assert good.recv("COMMAND_ACK", 2, cond=lambda m: m.command == 400, sysid=1).result == 0
        good.conn.write(frame)
        assert good.recv("COMMAND_ACK", 0.7, cond=lambda m: m.command == 400, sysid=1) is None
