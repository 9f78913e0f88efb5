"""Mock rovers parked side by side in the warehouse, surveyed with ``mtusp run``, one killed: how
close did they come? (issue 19)

    python tools/mock_separation_run.py OUT_DIR [--count 6] [--spacing-m 1] [--time-scale 2]
        [--kill ugv3] [--kill-after 10] [--seconds 4]

Protocol: the 50 x 30 m warehouse of ``tools/warehouse_map.py`` (0.1 m cells, planned on 0.5 m);
``mtusp mock-fleet`` with ``--count`` rovers from map point (2, 2) eastwards ``--spacing-m`` apart
(robot radius 0.3 m, contact on: rovers whose bodies touch stop with a "Collision" text, and the
run shows it), skid steering at 1 m/s in ``--time-scale`` simulated time; a scenario with
``[vehicle] robot_radius_m = 0.3`` (``tests.sitl.drive.fleet_scenario``); ``mtusp run`` on it; ``--kill-after`` wall seconds after every
rover holds plan v1, the ``--kill`` rover's mock process is SIGKILLed (``none``: no kill). At the
end ``mtusp log separation`` on the run's MCAP log. Everything goes to OUT_DIR (``run-out/``,
``run.stdout``, ``separation.json``); the run's and the measure's lines are printed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fleet.zconfig import loopback_endpoint  # noqa: E402
from mission_io.geodesy import GeoFrame  # noqa: E402
from tests.sitl.drive import fleet_scenario, write_warehouse  # noqa: E402

FRAME = GeoFrame(47.397742, 8.545594, 488.0)
FIRST_XY = (2.0, 2.0)
LINE = re.compile(r"^ugv(\d+) sysid=(\d+) url=(\S+) mavsdk_url=\S+ pid=(\d+)$")


def _scenario(path: Path, yaml: Path, rovers, args, listen: str) -> Path:
    from types import SimpleNamespace

    vehicles = [(f"ugv{sysid}", SimpleNamespace(url=url, sysid=sysid)) for sysid, url, _ in rovers]
    return fleet_scenario(path, yaml, FRAME, vehicles, listen, sensor_range_m=8.0, time_scale=args.time_scale,
                          run_timeout_s=900.0, plan_seconds=args.seconds)


def _start_fleet(args) -> tuple[subprocess.Popen, list[tuple[int, str, int]]]:
    lat, lon, _ = FRAME.to_wgs84(*FIRST_XY)
    fleet = subprocess.Popen([sys.executable, "-m", "mtusp", "mock-fleet", "--count", str(args.count),
                              "--base-port", "0", "--home", f"{lat},{lon}", "--spacing-m", str(args.spacing_m),
                              "--speed", "1", "--time-scale", str(args.time_scale)],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=ROOT)
    rovers = []
    for _ in range(args.count):
        m = LINE.match(fleet.stdout.readline().strip())
        if m is None:
            fleet.kill()
            raise SystemExit("mock_separation_run: mtusp mock-fleet did not start")
        rovers.append((int(m.group(2)), m.group(3), int(m.group(4))))
    return fleet, rovers


def _run(args, scenario: Path, out: Path, rovers) -> int:
    pids = {f"ugv{sysid}": pid for sysid, _, pid in rovers}
    run = subprocess.Popen([sys.executable, "-m", "mtusp", "run", str(scenario), "--out-dir", str(out / "run-out")],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    held = 0
    with open(out / "run.stdout", "w") as log:
        for line in run.stdout:
            log.write(line)
            print(line, end="", flush=True)
            held += "holds plan v1" in line
            if held == args.count and args.kill != "none":
                held += 1      # once
                victim = pids[args.kill]
                timer = threading.Timer(args.kill_after, lambda: (os.kill(victim, signal.SIGKILL), print(
                    f"### SIGKILL {args.kill} (mock pid {victim})", flush=True)))
                timer.daemon = True
                timer.start()
    return run.wait()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--spacing-m", type=float, default=1.0)
    ap.add_argument("--time-scale", type=float, default=2.0)
    ap.add_argument("--kill", default="ugv3", help="the rover to SIGKILL, or none")
    ap.add_argument("--kill-after", type=float, default=10.0, metavar="S")
    ap.add_argument("--seconds", type=float, default=4.0, help="planning time (default 4)")
    args = ap.parse_args(argv)
    if not 2 <= args.count <= 20:
        ap.error("--count must be 2..20")
    if args.kill != "none" and args.kill not in {f"ugv{k}" for k in range(1, args.count + 1)}:
        ap.error(f"--kill {args.kill!r}: one of ugv1..ugv{args.count}, or none")
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    yaml = write_warehouse(out / "map", 0.1)
    fleet, rovers = _start_fleet(args)
    try:
        scenario = _scenario(out / "scenario.toml", yaml, rovers, args, loopback_endpoint())
        code = _run(args, scenario, out, rovers)
    finally:
        fleet.send_signal(signal.SIGINT)
        fleet.wait(10)
    log = out / "run-out" / "run.mcap"
    if not log.exists():
        print(f"mock_separation_run: no run log (mtusp run exited {code})", file=sys.stderr)
        return 1
    sep = subprocess.run([sys.executable, "-m", "mtusp", "log", "separation", str(log), "--json"],
                         capture_output=True, text=True, cwd=ROOT, check=True).stdout
    (out / "separation.json").write_text(sep)
    print(subprocess.run([sys.executable, "-m", "mtusp", "log", "separation", str(log)],
                         capture_output=True, text=True, cwd=ROOT).stdout, end="")
    print(f"mtusp run exited {code}; kept: {json.loads(sep)['kept']}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
