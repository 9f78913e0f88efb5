"""Chaos on a loopback fleet: CPU hogs, a Zenoh router that goes away; and the run of issue 26.

    python tools/chaos.py --runs 10 --hogs 1 --out-dir /tmp/issue26

runs, ``--runs`` times, what a new user tried: three mock rovers, their bridges started by
hand (``python -m fleet.bridge``), every process a Zenoh client of one router, ``mtusp run``
with remote vehicles, the router SIGKILLed ``--outage-at`` (4.5) s after ``mtusp run``
opened its session and started again ``--outage`` (3) s later, ``--hogs`` CPU-bound processes beside it.
One line per run (outcome, coverage, losses, plans, wall time) and a tally; exit 0 when every
run ended ``complete`` at 100 %.

:class:`Hogs` (N busy processes, each ending by itself after ``max_s``) is the load generator
of ``tools/bench_load.py`` and of the chaos suite (``tests/app/test_chaos.py``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fleet.childenv import child_env  # noqa: E402

_HOG = "import sys, time\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end:\n    pass\n"
MAP = "random-32-32-10"
ORIGIN = (47.397742, 8.545594, 488.0)


class Hogs:
    """``count`` CPU-bound processes (a busy loop each) while the context is open; every one
    ends by itself after ``max_s`` even if its parent is killed."""

    def __init__(self, count: int, *, max_s: float = 600.0) -> None:
        if count < 0 or not max_s > 0:
            raise ValueError(f"hogs: count {count} must be >= 0 and max_s {max_s} > 0")
        self.count = int(count)
        self.max_s = float(max_s)
        self._procs: list[subprocess.Popen] = []

    def __enter__(self) -> "Hogs":
        self._procs = [subprocess.Popen([sys.executable, "-c", _HOG, str(self.max_s)], stdin=subprocess.DEVNULL)
                       for _ in range(self.count)]
        return self

    def __exit__(self, *exc) -> None:
        for p in self._procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
        self._procs = []

    @property
    def pids(self) -> tuple[int, ...]:
        return tuple(p.pid for p in self._procs)


@dataclass(frozen=True, kw_only=True)
class RunOutcome:
    """How one run of the issue's scenario ended (from its summary.json)."""

    outcome: str
    coverage: float
    losses: tuple[str, ...]
    plans: int
    readmitted: int
    wall_s: float
    exit_code: int
    out_dir: Path

    @property
    def passed(self) -> bool:
        return self.outcome == "complete" and self.coverage >= 1.0

    def line(self) -> str:
        lost = ", ".join(self.losses) or "none"
        return (f"{self.outcome}, coverage {100 * self.coverage:.1f} %, plans {self.plans}, lost {lost}, "
                f"re-admitted {self.readmitted}, exit {self.exit_code}, {self.wall_s:.1f} s ({self.out_dir})")


def scenario_toml(endpoint: str, count: int, *, plan_seconds: float, time_scale: float) -> str:
    lat, lon, alt = ORIGIN
    head = (f'map = "{MAP}"\n\n[origin]\nlat_deg = {lat}\nlon_deg = {lon}\nalt_m = {alt}\n\n'
            f"[planner]\nsensor_range_m = 8.0\nplan_seconds = {plan_seconds}\nreplan_seconds = 0.5\nseed = 1\n"
            f"time_scale = {time_scale}\n\n"
            f'[zenoh]\nmode = "client"\nconnect = ["{endpoint}"]\nlisten = []\n')
    return head + "".join(f'\n[[vehicles]]\nid = "ugv{i + 1}"\nbridge = "remote"\nsysid = {i + 1}\n'
                          for i in range(count))


@contextmanager
def mock_rovers(count: int, *, time_scale: float, speed_m_s: float = 2.0, **faults):
    """``count`` mock rovers (UDP) on the depot cells of the map; ``faults``: RoverSpec's fault
    fields (``loss``, ``latency_ms``, ...)."""
    import mtusp
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.geodesy import GeoFrame
    from mtusp.app.demo import depot_starts

    frame = GeoFrame(*ORIGIN)
    area = mtusp.read_map(mtusp.bundled_map(MAP))
    specs = []
    for i, (x, y) in enumerate(depot_starts(area, count)):
        lat, lon, alt = frame.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                               speed_m_s=speed_m_s, time_scale=time_scale, **faults))
    with MockFleet.spawn(specs, transport="udp") as fleet:
        yield fleet


def bridge_argv(vehicle: str, url: str, sysid: int, endpoint: str) -> list[str]:
    """A bridge as a user starts it by hand on a rover, a Zenoh client of the router at ``endpoint``."""
    lat, lon, alt = ORIGIN
    return [sys.executable, "-m", "fleet.bridge", "--vehicle", vehicle, "--url", url, "--sysid", str(sysid),
            "--origin", f"{lat},{lon},{alt}", "--zenoh-mode", "client", "--zenoh-connect", endpoint]


def _outage(router, at_s: float, down_s: float, run_log: Path, stop: threading.Event, log: dict) -> None:
    """``at_s`` after ``mtusp run`` has its session open (its first line after the start, "waiting for
    ... to come up"; on a loaded machine its start alone can take longer than 4.5 s), stop the router
    for ``down_s``."""
    while not stop.wait(0.05):
        if "to come up" in (run_log.read_text(errors="replace") if run_log.exists() else ""):
            break
    t0 = time.monotonic()
    log["session_open"] = t0
    if stop.wait(at_s):
        return
    router.kill()
    log["killed_s"] = time.monotonic() - t0
    stop.wait(down_s)
    router.start()
    log["restarted_s"] = time.monotonic() - t0


def issue_run(out_dir: Path, *, hogs: int = 1, outage_at_s: float = 4.5, outage_s: float = 3.0, count: int = 3,
              plan_seconds: float = 3.0, time_scale: float = 5.0, timeout_s: float = 240.0,
              verbose: bool = False) -> RunOutcome:
    """One run of the issue's scenario (see the module doc); its outcome from ``out_dir/summary.json``."""
    from fleet.router import RouterProcess
    from fleet.zconfig import free_tcp_port, loopback_endpoint

    out_dir.mkdir(parents=True, exist_ok=True)
    endpoint = loopback_endpoint(free_tcp_port())
    scenario = out_dir / "scenario.toml"
    scenario.write_text(scenario_toml(endpoint, count, plan_seconds=plan_seconds, time_scale=time_scale))
    stop = threading.Event()
    log: dict = {}
    with ExitStack() as stack:
        router = stack.enter_context(RouterProcess((endpoint,)))
        fleet = stack.enter_context(mock_rovers(count, time_scale=time_scale))
        stack.enter_context(Hogs(hogs, max_s=timeout_s + 60))
        bridges = []
        for i, rover in enumerate(fleet.rovers):
            out = open(out_dir / f"bridge-ugv{i + 1}.log", "wb")
            stack.callback(out.close)
            bridges.append(subprocess.Popen(bridge_argv(f"ugv{i + 1}", rover.url, rover.sysid, endpoint),
                                            stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                            env=child_env()))
        stack.callback(_stop, bridges)
        with open(out_dir / "run.log", "wb") as out:
            t0 = time.monotonic()
            run = subprocess.Popen([sys.executable, "-m", "mtusp"] + (["-v"] if verbose else [])
                                   + ["run", str(scenario), "--out-dir", str(out_dir), "--no-mcap"], stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                   env=child_env())
            chaos = threading.Thread(target=_outage, args=(router, outage_at_s, outage_s, out_dir / "run.log", stop, log),
                                     daemon=True)
            chaos.start()
            try:
                code = run.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                run.kill()
                code = run.wait()
            wall = time.monotonic() - t0
            stop.set()
            chaos.join(timeout=30)
    return _read_outcome(out_dir, code, wall)


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _read_outcome(out_dir: Path, code: int, wall_s: float) -> RunOutcome:
    path = out_dir / "summary.json"
    if not path.exists():
        return RunOutcome(outcome="no summary", coverage=0.0, losses=(), plans=0, readmitted=0, wall_s=wall_s,
                          exit_code=code, out_dir=out_dir)
    s = json.loads(path.read_text())
    losses = tuple(f"{l['vehicle']} by {l['cause']}" for l in s.get("losses", []))
    return RunOutcome(outcome=s["outcome"], coverage=float(s["coverage"]), losses=losses,
                      plans=len(s.get("plans", [])), readmitted=len(s.get("readmissions", [])), wall_s=wall_s,
                      exit_code=code, out_dir=out_dir)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--hogs", type=int, default=1, help="CPU-bound processes beside the run (default 1)")
    ap.add_argument("--outage-at", type=float, default=4.5, help="seconds after mtusp run starts (default 4.5)")
    ap.add_argument("--outage", type=float, default=3.0, help="seconds the router stays down (default 3)")
    ap.add_argument("--plan-seconds", type=float, default=3.0)
    ap.add_argument("--out-dir", type=Path, default=Path("chaos-out"))
    ap.add_argument("-v", "--verbose", action="store_true", help="mtusp run -v (the library's INFO log)")
    args = ap.parse_args(argv)
    results = []
    for k in range(args.runs):
        r = issue_run(args.out_dir / f"run{k + 1}", hogs=args.hogs, outage_at_s=args.outage_at,
                      outage_s=args.outage, plan_seconds=args.plan_seconds, verbose=args.verbose)
        results.append(r)
        print(f"run {k + 1}: {r.line()}", flush=True)
    good = sum(r.passed for r in results)
    print(f"{good} of {len(results)} runs complete at 100 % ({args.hogs} hog(s), router down {args.outage:g} s "
          f"at {args.outage_at:g} s)")
    return 0 if good == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
