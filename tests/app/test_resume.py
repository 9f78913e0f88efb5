"""``mtusp run SCENARIO --resume RUN.mcap`` as a user runs it: the coordinator's process SIGKILLed
mid-run, a second ``mtusp run --resume`` takes the fleet back from the first run's log and the
bridges still serving the rovers. Real mock rovers (subprocesses, MAVLink over UDP), real Zenoh,
real MCAP logs; the rovers' modes watched by an independent MAVLink client on each rover's link."""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
import time

import pytest

import mtusp
from fleet.childenv import child_env
from mission_io.geodesy import GeoFrame
from tests.app.scenarios import write_scenario

MAP = "random-32-32-10"
FRAME = GeoFrame(47.397742, 8.545594, 488.0)
STARTS = ((0.5, 0.5), (5.5, 0.5), (10.5, 0.5))   # free cells of the bottom row, 5 m apart


class Lines:
    """A child's stdout, line by line with the monotonic time each came."""

    def __init__(self, proc) -> None:
        self.proc, self.lines, self._q = proc, [], queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._q.put((time.monotonic(), line))
        self._q.put(None)

    def until(self, predicate, timeout_s: float) -> float:
        """The time of the first line (from now on) for which ``predicate`` holds."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                item = self._q.get(timeout=0.5)
            except queue.Empty:
                continue
            if item is None:
                break
            self.lines.append(item[1])
            if predicate(item[1]):
                return item[0]
        pytest.fail("no such line:\n" + "".join(self.lines))

    def rest(self, timeout_s: float) -> str:
        self.proc.wait(timeout=timeout_s)
        while (item := self._q.get(timeout=5)) is not None:
            self.lines.append(item[1])
        return "".join(self.lines)


class ModeWatch:
    """Every autopilot HEARTBEAT's mode, per rover, from a MAVLink client of our own (system 254)."""

    def __init__(self, rovers) -> None:
        from mission_io import MavLink

        self.modes: dict[int, list[tuple[float, str]]] = {r.sysid: [] for r in rovers}
        self.links = []
        for r in rovers:
            link = MavLink(r.url, source_system=254)
            link.subscribe(r.sysid, lambda msg, sid=r.sysid: self._on(sid, msg))
            self.links.append(link)

    def _on(self, sysid: int, msg) -> None:
        from pymavlink import mavutil

        if msg.get_type() == "HEARTBEAT" and msg.autopilot != 8:
            self.modes[sysid].append((time.monotonic(), mavutil.mode_string_v10(msg)))

    def between(self, sysid: int, t0: float, t1: float) -> list[str]:
        return [m for t, m in list(self.modes[sysid]) if t0 <= t <= t1]

    def close(self) -> None:
        for link in self.links:
            link.close()


def _run(*args):
    return subprocess.Popen([sys.executable, "-m", "mtusp", "run", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=child_env())


def _killed_mid_run(sc, out, grace_s: str) -> float:
    """``mtusp run`` of ``sc`` SIGKILLed once its rovers drive (every one holds plan v1 and the first
    progress line came); when it died."""
    first = _run(sc, "--out-dir", out, "--on-end-grace", grace_s)
    lines = Lines(first)
    for v in ("ugv1", "ugv2", "ugv3"):
        lines.until(lambda line, v=v: f"{v} holds plan v1" in line, 180)
    lines.until(lambda line: "] seen " in line, 60)
    first.kill()
    first.wait(timeout=10)
    return time.monotonic()


def _seen_cells_in(log_path, area) -> int:
    """The cells the first run's log shows seen (its logged positions and reached waypoints)."""
    from fleet.resume import read_resume_point
    from fleet.seen import SeenTracker
    from mtusp.grid import reachable_from_points

    point = read_resume_point(log_path, area)
    tracker = SeenTracker(area, 8.0, reachable_from_points(area, list(point.first_starts_m)))
    for v, track in point.tracks_m.items():
        for x, y in track:
            tracker.add(v, x, y)
    for x, y in point.reached_m:
        tracker.add_seen_from(x, y)
    tracker.update()
    return int((tracker.seen & tracker.target).sum())


def _three_rovers():
    """Three mock rovers on the bottom row of the map, 5 m apart, at time scale 3."""
    from fleet.mock import MockFleet, RoverSpec

    return MockFleet.spawn([RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, time_scale=3.0)
                            for i, (lat, lon, alt) in enumerate(FRAME.to_wgs84(x, y) for x, y in STARTS)])


def _scenario(tmp_path, fleet) -> str:
    return write_scenario(tmp_path / "s.toml", fleet.rovers, map_name=MAP, run_timeout_s=180.0,
                          ids=["ugv1", "ugv2", "ugv3"], extra_planner="replan_seconds = 0.3\ntime_scale = 3.0")


def _metadata(path) -> dict:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


def test_a_sigkilled_coordinator_is_resumed_with_the_rovers_driving_on(tmp_path):
    area = mtusp.read_map(mtusp.bundled_map(MAP))
    out = tmp_path / "out"
    with _three_rovers() as fleet:
        sc = _scenario(tmp_path, fleet)
        watch = ModeWatch(fleet.rovers)
        try:
            t_kill = _killed_mid_run(sc, out, "20")
            second = _run(sc, "--out-dir", out, "--on-end-grace", "20", "--resume", out / "run.mcap")
            again = Lines(second)
            t_back = again.until(lambda line: "resumed from" in line, 60)
            text = again.rest(240)
        finally:
            watch.close()
    assert second.returncode == 0, text
    restart_s = t_back - t_kill
    print(f"restart to fleet taken back: {restart_s:.2f} s")
    assert "outcome: complete" in text and "coverage: 100.0%" in text
    assert "drive plan v1 on, nothing re-uploaded" in text and "holds plan" not in text, text
    kept = sorted(out.glob("run-unfinished-*.mcap"))
    assert len(kept) == 1                                             # the first log, set aside, chained
    assert _metadata(out / "run.mcap")["mtusp"]["resumes"] == str(kept[0])
    summary = json.loads((out / "summary.json").read_text())
    logged = _seen_cells_in(kept[0], area)
    resumed = summary["resumed"]
    assert resumed["kept"] == ["ugv1", "ugv2", "ugv3"] and resumed["bridges_kept"] == ["ugv1", "ugv2", "ugv3"]
    assert resumed["seen_cells"] >= logged > 0                        # nothing seen lost
    assert summary["outcome"] == "complete" and summary["seen_cells"] == summary["target_cells"] >= logged
    # the modes, as the autopilots said them on their own links, from the kill to the fleet taken back and on
    # (a rover live separation held at the kill is in HOLD for it, and let go by the take-back)
    from fleet.resume import read_resume_point

    held = {v for v, st in read_resume_point(kept[0], area).last_status.items() if st.get("held")}
    checked = [s for s in (1, 2, 3) if f"ugv{s}" not in held]
    assert len(checked) >= 2, held
    # to 1.5 s past the take-back (nothing re-uploaded: they drive on in AUTO), so a quick restart still
    # spans at least two of the mock's 1 Hz heartbeats
    for sysid, modes in ((s, watch.between(s, t_kill, t_back + 1.5)) for s in checked):
        assert len(modes) >= 2 and set(modes) == {"AUTO"}, (sysid, modes, restart_s)
    for v in ("ugv1", "ugv2", "ugv3"):
        assert "coordinator gone" not in (out / f"bridge-{v}.log").read_text()


def _wait_line(path, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text():
            return
        time.sleep(0.1)
    pytest.fail(f"{path} never said {text!r}")


def test_a_rover_lost_while_the_coordinator_was_down_has_its_work_replanned(tmp_path):
    out = tmp_path / "out"
    with _three_rovers() as fleet:
        sc = _scenario(tmp_path, fleet)
        _killed_mid_run(sc, out, "20")
        fleet.rovers[2].kill()                                # ugv3's autopilot dies while nobody coordinates
        _wait_line(out / "bridge-ugv3.log", "heartbeat lost", 30)
        second = _run(sc, "--out-dir", out, "--on-end-grace", "20", "--resume", out / "run.mcap")
        text = Lines(second).rest(240)
    assert second.returncode == 0, text
    assert "ugv3 LOST: liveliness (not up again after the coordinator restart)" in text
    assert "(ugv3 of plan v1 not up again)" in text and "plan v2 (resume) for ugv1, ugv2" in text, text
    assert "ugv1 holds plan v2" in text and "ugv2 holds plan v2" in text
    assert "outcome: complete" in text and "coverage: 100.0%" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed"]["kept"] == [] and summary["losses"][0]["vehicle"] == "ugv3"
    assert [p["reason"] for p in summary["plans"]] == ["initial", "resume"]


def test_a_coordinator_truly_gone_still_ends_in_the_on_end_action(tmp_path):
    """No restart within --on-end-grace: the bridges of the killed run hold their rovers, then stop."""
    out = tmp_path / "out"
    with _three_rovers() as fleet:
        sc = _scenario(tmp_path, fleet)
        watch = ModeWatch(fleet.rovers)
        try:
            t_kill = _killed_mid_run(sc, out, "2")
            for v in ("ugv1", "ugv2", "ugv3"):
                _wait_line(out / f"bridge-{v}.log", f"bridge {v} stopped", 30)
            deadline = time.monotonic() + 10   # the autopilots' next heartbeats say the mode they were put in
            while time.monotonic() < deadline and any(watch.modes[s][-1][1] != "HOLD" for s in (1, 2, 3)):
                time.sleep(0.2)
        finally:
            watch.close()
    for v in ("ugv1", "ugv2", "ugv3"):
        assert f"{v}: run ended (coordinator gone): hold" in (out / f"bridge-{v}.log").read_text()
    for sysid in (1, 2, 3):
        modes = watch.between(sysid, t_kill, time.monotonic())
        assert modes[0] == "AUTO" and modes[-1] == "HOLD", (sysid, modes)   # driving at the kill, then held


@pytest.mark.parametrize("content, message", [
    (b"hello, not a log\n", "not an MCAP run log (no MCAP magic at its start)"),
    (None, "the log is of another map"),
])
def test_a_bad_resume_log_is_one_line_and_exit_2(tmp_path, content, message):
    from fleet.mock import MockFleet, RoverSpec
    from tests.fleet.test_resume import _write_log

    log = tmp_path / "first.mcap"
    if content is None:   # a whole log of empty-32-32, the scenario's map is random-32-32-10
        _write_log(log, mtusp.read_map(mtusp.bundled_map("empty-32-32")))
    else:
        log.write_bytes(content)
    lat, lon, alt = FRAME.to_wgs84(0.5, 0.5)
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt)]) as fleet:
        sc = write_scenario(tmp_path / "s.toml", fleet.rovers, map_name=MAP)
        res = subprocess.run([sys.executable, "-m", "mtusp", "run", sc, "--out-dir", str(tmp_path / "out"),
                              "--resume", str(log)], capture_output=True, text=True, timeout=120, env=child_env())
    assert res.returncode == 2, res.stdout + res.stderr
    errors = res.stderr.strip().splitlines()
    assert len(errors) == 1 and errors[0].startswith("mtusp run: error: --resume ") and message in errors[0], res.stderr
    assert "holds plan" not in res.stdout and not (tmp_path / "out" / "run.mcap").exists()


def test_a_resume_with_no_rover_up_again_says_so_in_one_line_and_exits_1(tmp_path):
    """The log's rovers (ugv1; ugv2 was lost in it) not up again: nobody to take back."""
    from fleet.zconfig import free_tcp_port
    from tests.fleet.test_resume import _write_log

    log = tmp_path / "first.mcap"
    _write_log(log, mtusp.read_map(mtusp.bundled_map("empty-32-32")))
    sc = tmp_path / "s.toml"
    sc.write_text(f"""map = "empty-32-32"
[origin]
lat_deg = 47.397742
lon_deg = 8.545594
alt_m = 488.0
[planner]
sensor_range_m = 8.0
[zenoh]
listen = ["tcp/127.0.0.1:{free_tcp_port()}"]
[[vehicles]]
id = "ugv1"
url = "udpout:127.0.0.1:{free_tcp_port()}"
[[vehicles]]
id = "ugv2"
url = "udpout:127.0.0.1:{free_tcp_port()}"
""")
    res = subprocess.run([sys.executable, "-m", "mtusp", "run", str(sc), "--out-dir", str(tmp_path / "out"),
                          "--resume", str(log)], capture_output=True, text=True, timeout=120, env=child_env())
    assert res.returncode == 1, res.stdout + res.stderr
    errors = res.stderr.strip().splitlines()
    assert len(errors) == 1 and "no vehicle of" in errors[0] and "came up again within 8 s: ugv1: " in errors[0], \
        res.stderr
    assert "resume: " in res.stdout and "lost ugv2" in res.stdout
