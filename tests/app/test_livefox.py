"""`mtusp demo --foxglove`: the run served live to a real client of the Foxglove WebSocket protocol
(Node, @foxglove/ws-protocol) while it drives; a bad or taken port is one line and exit 2."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from mission_io.mcaplog import iter_records, layers, topics
from tests.fleet.foxclient import fox_client  # noqa: F401  (the fixture)

ROOT = Path(__file__).parents[2]


class _Run:
    """``python -m mtusp ARGS`` with its output drained on threads (a full pipe would stall it)."""

    def __init__(self, *args: str) -> None:
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), MAVLINK20="1")
        self.proc = subprocess.Popen([sys.executable, "-m", "mtusp", *args], cwd=ROOT, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.out: list[str] = []
        self.err: list[str] = []
        self.url = ""
        self.has_url = threading.Event()
        self._threads = [threading.Thread(target=self._drain, args=(self.proc.stdout, self.out), daemon=True),
                         threading.Thread(target=self._drain, args=(self.proc.stderr, self.err), daemon=True)]
        for t in self._threads:
            t.start()

    def _drain(self, stream, lines: list[str]) -> None:
        for line in stream:
            lines.append(line)
            m = re.search(r"foxglove: live on (ws://127\.0\.0\.1:\d+)", line)
            if m:
                self.url = m.group(1)
                self.has_url.set()

    def wait(self, timeout_s: float) -> int:
        try:
            code = self.proc.wait(timeout=timeout_s)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
        for t in self._threads:
            t.join(10)
        return code

    def text(self) -> str:
        return "".join(self.out) + "".join(self.err)[-3000:]


def test_a_demo_run_served_live_to_a_foxglove_client(tmp_path, fox_client):  # noqa: F811
    out = tmp_path / "demo"
    run = _Run("demo", "--count", "2", "--kill", "none", "--seconds", "1", "--out-dir", str(out), "--foxglove", "0")
    try:
        assert run.has_url.wait(90), run.text()
        code, got = fox_client.watch(run.url, rovers=2, timeout_s=90.0)
    finally:
        exit_code = run.wait(240)
    assert code == 0, (got, run.text())
    assert exit_code == 0, run.text()
    assert "finished: complete" in "".join(run.out)
    from mtusp.app.demo import DemoSettings, demo_inputs

    area = demo_inputs(DemoSettings(count=2, kill=None))[0]   # the demo's map, as it plans on it
    occ = got["grids"]["/map/occupancy"]
    assert (occ["column_count"], occ["rows"], occ["frame_id"]) == (area.width, area.height, "map")
    assert occ["values"].get("100") == int((~area.free).sum())            # the map's blocked cells
    assert sorted(got["rovers"]) == ["rover/ugv1", "rover/ugv2"]            # the rover count
    for v in ("ugv1", "ugv2"):                                              # poses in the map frame, on the map
        pose = got["poses"][f"/fleet/{v}/pose"]
        x, y = pose["pose"]["position"]["x"], pose["pose"]["position"]["y"]
        assert pose["frame_id"] == "map" and 0 <= x <= area.width and 0 <= y <= area.height
        assert got["tf"][v]["parent_frame_id"] == "map"
    assert got["routes"] == ["route/ugv1", "route/ugv2"]
    assert any("fleet up" in line["message"] for line in got["logs"])
    seen = layers.grid_cells({"column_count": area.width, "row_stride": area.width, "data": got["grids"]["/seen"]["data"]})
    assert not (seen[~area.free] == layers.SEEN).any()                      # no blocked cell seen
    # the log of the same run holds the same layers; its last seen grid covers every reachable cell
    last = [r.decoded() for r in iter_records(out / "run.mcap", [topics.SEEN])][-1]
    assert (layers.grid_cells(last) == layers.TO_SEE).sum() == 0
    assert np.isin(layers.grid_cells(last), (layers.SEEN, layers.NOT_TARGET)).all()


def test_a_bad_or_taken_port_is_one_line_and_exit_2(tmp_path):
    bad = _Run("demo", "--foxglove", "70000", "--out-dir", str(tmp_path / "a"))
    assert bad.wait(60) == 2 and "'70000' is not a TCP port" in "".join(bad.err)
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        run = _Run("demo", "--count", "1", "--kill", "none", "--out-dir", str(tmp_path / "b"), "--foxglove", str(port))
        code = run.wait(120)
    assert code == 2, run.text()
    assert f"--foxglove {port}: cannot serve Foxglove on 127.0.0.1:{port}" in "".join(run.err)


def test_a_scenario_run_without_a_log_served_live_on_the_port_given(tmp_path, capsys, fox_client):  # noqa: F811
    from fleet.mock import MockFleet, RoverSpec
    from fleet.zconfig import free_tcp_port
    from mission_io.geodesy import GeoFrame
    from mtusp.app import main
    from tests.app.scenarios import write_scenario

    frame = GeoFrame(47.397742, 8.545594, 488.0)
    specs = []
    for i, x in enumerate((0.5, 5.5)):
        lat, lon, alt = frame.to_wgs84(x, 0.5)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, time_scale=3.0))
    port = free_tcp_port()
    codes: list[int] = []
    with MockFleet.spawn(specs) as fleet:
        sc = write_scenario(tmp_path / "s.toml", fleet.rovers)
        run = threading.Thread(target=lambda: codes.append(main(["run", sc, "--out-dir", str(tmp_path / "out"),
                                                                 "--no-mcap", "--foxglove", str(port)])))
        run.start()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:          # the server is up once its port takes connections
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.05)
        code, got = fox_client.watch(f"ws://127.0.0.1:{port}", rovers=2, timeout_s=60.0)
        run.join(120)
    text = capsys.readouterr().out
    assert codes == [0], text
    assert f"foxglove: live on ws://127.0.0.1:{port}" in text
    assert code == 0, got
    assert sorted(got["rovers"]) == ["rover/r1", "rover/r2"]
    assert got["grids"]["/map/occupancy"]["column_count"] == 32 and got["grids"]["/map/occupancy"]["rows"] == 32
    assert got["poses"]["/fleet/r2/pose"]["frame_id"] == "map"
