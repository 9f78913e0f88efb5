"""Car-like rovers against skid ones on maps with dead ends and narrow aisles (issue 21).

    python tools/bench_car.py [--seeds 1 2] [--maps warehouse office lak307d] [--out DIR]

Plans each map with ``mtusp plan`` as a user runs it (a fresh process each, its wall time measured
against ``--seconds``): skid, then car for each turning radius, for each seed; prints one Markdown
row a plan: verified (exit 0), makespan (car also as a ratio to the skid plan of the same seed),
reversals (``DO_SET_REVERSE`` runs: stretches driven backwards), the wall time against the budget,
and the check's summary where the plan fails it. A few radii are planned forward only too
(``--no-reverse``).

Maps: the issue's warehouse (``tools/warehouse_map.py``: a ROS map at 3 cm, ``--robot-radius 0.3
--cell 0.24 --speed 1.5``, 3 rovers at (0,0), (1,0), (0,1), R 8 m, 20 s), the office of
``tools/instances.py`` (office-48x64-s3, rooms off a corridor: 1 m cells, 3 rovers, R 8 m, 10 s) and
the bundled lak307d (1 m cells, 3 rovers, R 8 m, 10 s). ``--separation 0`` on the 1 m maps (rovers
starting 1 m apart in one-lane corridors: the planned-separation check is another matter).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))


@dataclass(frozen=True)
class MapCase:
    name: str
    args: tuple[str, ...]       # the map and everything but steering, seed, budget
    seconds: float
    radii_m: tuple[float, ...]
    forward_only_m: tuple[float, ...] = ()   # radii also planned with --no-reverse


def _cases(work: Path) -> dict[str, MapCase]:
    import numpy as np

    from instances import corner_starts, office
    from tests.sitl.drive import write_warehouse

    import mtusp

    yaml = write_warehouse(work, 0.03)
    off = office((48, 64), seed=3)
    np.save(work / "office.npy", off.free)
    lak = mtusp.read_map(mtusp.bundled_map("lak307d"))

    def starts(area) -> tuple[str, ...]:
        return tuple(a for x, y in corner_starts(area, 3) for a in ("--start", f"{x:g},{y:g}"))

    return {
        "warehouse": MapCase("warehouse (ROS, 3 cm)", (str(yaml), "--robot-radius", "0.3", "--cell", "0.24",
                                                       "--speed", "1.5", "--range", "8", "--start", "0,0",
                                                       "--start", "1,0", "--start", "0,1"), 20.0, (0.7, 1.0, 1.3), (1.0,)),
        "office": MapCase("office-48x64-s3 (1 m)", (str(work / "office.npy"), "--range", "8", "--separation", "0",
                                                    *starts(off)), 10.0, (1.0, 1.5), (1.0,)),
        "lak307d": MapCase("lak307d (1 m)", ("lak307d", "--range", "8", "--separation", "0", *starts(lak)), 10.0,
                           (1.0, 1.5)),
    }


@dataclass(frozen=True)
class Outcome:
    ok: bool
    makespan_m: float
    reversals: int
    wall_s: float
    summary: str


def _plan(case: MapCase, steering: tuple[str, ...], seed: int, out: Path) -> Outcome:
    cmd = [sys.executable, "-m", "mtusp", "plan", *case.args, *steering, "--seed", str(seed),
           "--seconds", f"{case.seconds:g}", "--quiet", "--out", str(out)]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t = time.monotonic()
    run = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.monotonic() - t
    if not out.exists():
        return Outcome(False, float("nan"), 0, wall, (run.stderr.strip().splitlines() or ["no output"])[-1])
    plan = json.loads(out.read_text())
    runs = 0
    for v in plan["vehicles"]:
        rev = sorted(v.get("reverse") or [])
        runs += sum(1 for k, i in enumerate(rev) if k == 0 or rev[k - 1] != i - 1)
    makespan = max(sum(math.dist(a, b) for a, b in zip(v["waypoints"], v["waypoints"][1:])) for v in plan["vehicles"])
    return Outcome(run.returncode == 0, makespan, runs, wall, _why(run.stdout))


def _why(stdout: str) -> str:
    """What a failing plan's output says of it: the cells no place the car can stop at sees (their
    count, as mtusp plan names them), else the driven path's part of the check."""
    lines = stdout.strip().splitlines()
    named = [int(t.split()[0]) for t in lines if "are seen from no place" in t]
    more = [int(t.split()[2]) for t in lines if t.strip().startswith("... and")]
    if named:
        return f"{sum(named) + sum(more)} cells no place this car can reach and leave sees, named"
    first = lines[0] if lines else ""
    part = first[first.find("driven path"):] if "driven path" in first else first
    return part.split("; ")[0] + ("; " + part.split("; ")[1] if "; " in part else "")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--maps", nargs="+", default=["warehouse", "office", "lak307d"])
    ap.add_argument("--out", type=Path, default=None, help="keep the plans here (default: a temporary folder)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        work = args.out or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        cases = _cases(work)
        print("| map | seed | steering | verified | makespan m (car / skid) | reversals | wall s / budget |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for key in args.maps:
            case = cases[key]
            for seed in args.seeds:
                skid = _plan(case, ("--steering", "skid"), seed, work / f"{key}-s{seed}-skid.json")
                _row(case, seed, "skid", skid, None)
                runs = [(r, ()) for r in case.radii_m] + [(r, ("--no-reverse",)) for r in case.forward_only_m]
                for r, more in runs:
                    car = _plan(case, ("--steering", "car", "--turn-radius", f"{r:g}", *more), seed,
                                work / f"{key}-s{seed}-car{r:g}{''.join(more)}.json")
                    _row(case, seed, f"car R {r:g} m" + (", forward only" if more else ""), car, skid)
    return 0


def _row(case: MapCase, seed: int, steering: str, o: Outcome, skid: Outcome | None) -> None:
    ratio = f" ({o.makespan_m / skid.makespan_m:.2f})" if skid is not None and skid.makespan_m > 0 else ""
    why = "" if o.ok else f" ({o.summary[:150]})"
    print(f"| {case.name} | {seed} | {steering} | {'yes' if o.ok else 'NO'}{why} | {o.makespan_m:.1f}{ratio} | "
          f"{o.reversals} | {o.wall_s:.1f} / {case.seconds:g} |", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
