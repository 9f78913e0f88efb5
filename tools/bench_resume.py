"""How long a restarted coordinator takes to get its fleet back (``mtusp run --resume``).

    python tools/bench_resume.py --runs 5

Each run: three mock rovers (``fleet.mock``, 5 m apart on random-32-32-10, time scale 3), ``mtusp run``
of a scenario for them, SIGKILLed at its first progress line (the rovers driving), then ``mtusp run
--resume`` of its log. Measured per run, wall clock from this process: the first run's start (its
launch to every rover holding plan v1: the baseline, what starting again costs before any rover
moves) and the restart (the resumed run's launch to its ``resumed from`` line: the fleet taken
back), with the coordinator's own figure (``taken back in``) and whether the rovers drove on
untouched. One line per run, then the medians and their ratio.
"""

from __future__ import annotations

import argparse
import queue
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fleet.childenv import child_env  # noqa: E402

MAP = "random-32-32-10"
STARTS = ((0.5, 0.5), (5.5, 0.5), (10.5, 0.5))


def _lines(proc) -> queue.Queue:
    q: queue.Queue = queue.Queue()

    def read() -> None:
        for line in proc.stdout:
            q.put((time.monotonic(), line))
        q.put(None)
    threading.Thread(target=read, daemon=True).start()
    return q


def _until(q: queue.Queue, predicate, timeout_s: float = 180.0) -> tuple[float, str]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        item = q.get(timeout=timeout_s)
        if item is None:
            break
        if predicate(item[1]):
            return item
    raise RuntimeError("the run ended or timed out before the line looked for")


def _scenario(path: Path, rovers) -> Path:
    from fleet.zconfig import free_tcp_port

    vehicles = "".join(f'[[vehicles]]\nid = "ugv{r.sysid}"\nurl = "{r.url}"\nsysid = {r.sysid}\n' for r in rovers)
    path.write_text(f'map = "{MAP}"\n[origin]\nlat_deg = 47.397742\nlon_deg = 8.545594\nalt_m = 488.0\n'
                    f'[planner]\nsensor_range_m = 8.0\nplan_seconds = 1.0\nreplan_seconds = 0.3\ntime_scale = 3.0\n'
                    f'[zenoh]\nlisten = ["tcp/127.0.0.1:{free_tcp_port()}"]\n{vehicles}')
    return path


def one_run(tmp: Path) -> dict:
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.geodesy import GeoFrame

    frame = GeoFrame(47.397742, 8.545594, 488.0)
    specs = [RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, time_scale=3.0)
             for i, (lat, lon, alt) in enumerate(frame.to_wgs84(x, y) for x, y in STARTS)]
    out = tmp / "out"
    run = [sys.executable, "-m", "mtusp", "run"]
    with MockFleet.spawn(specs) as fleet:
        sc = _scenario(tmp / "s.toml", fleet.rovers)
        t0 = time.monotonic()
        first = subprocess.Popen(run + [str(sc), "--out-dir", str(out), "--on-end-grace", "20"], text=True,
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=child_env())
        q = _lines(first)
        t_held = max(_until(q, lambda line, v=v: f"ugv{v} holds plan v1" in line)[0] for v in (1, 2, 3))
        _until(q, lambda line: "] seen " in line)
        first.kill()
        first.wait()
        t_kill = time.monotonic()
        second = subprocess.Popen(run + [str(sc), "--out-dir", str(out), "--on-end-grace", "20", "--resume",
                                         str(out / "run.mcap")], text=True, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, env=child_env())
        q2 = _lines(second)
        t_back, line = _until(q2, lambda line: "resumed from" in line)
        _, outcome = _until(q2, lambda line: line.startswith("outcome: "))
        second.wait(timeout=240)
    coordinator_s = float(line.rsplit("taken back in ", 1)[1].split(" s")[0])
    return {"start_s": t_held - t0, "restart_s": t_back - t_kill, "coordinator_s": coordinator_s,
            "kept": "nothing re-uploaded" in line, "outcome": outcome.split(":")[1].strip()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    rows = []
    for k in range(args.runs):
        with tempfile.TemporaryDirectory(prefix="bench-resume-") as tmp:
            r = one_run(Path(tmp))
        rows.append(r)
        print(f"run {k + 1}: start {r['start_s']:.2f} s, restart to fleet taken back {r['restart_s']:.2f} s "
              f"(coordinator {r['coordinator_s']:.2f} s), {'kept' if r['kept'] else 'replanned'}, {r['outcome']}",
              flush=True)
    start = statistics.median(r["start_s"] for r in rows)
    restart = statistics.median(r["restart_s"] for r in rows)
    print(f"median over {len(rows)} runs: restart to fleet taken back {restart:.2f} s "
          f"(coordinator {statistics.median(r['coordinator_s'] for r in rows):.2f} s); a fresh start to every rover "
          f"driving {start:.2f} s; ratio {restart / start:.2f}; kept {sum(r['kept'] for r in rows)} of {len(rows)}, "
          f"complete {sum(r['outcome'] == 'complete' for r in rows)} of {len(rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
