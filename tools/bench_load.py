"""Budgets under load: how far ``mtusp plan --seconds T`` (the whole process) and an in-process
replan overrun their budget with 0, 1, 2 CPU-bound processes beside them.

For each number of hogs (``tools.chaos.Hogs``: busy loops, each ending by itself) the command
``mtusp plan MAP --range R --start ... --seconds T`` runs ``--runs`` times as a user runs it,
timed from before its process starts to its exit; and one process makes a first plan, then
``--runs`` replans of ``--replan-seconds`` (``fleet.replan.make_plan``, as the coordinator calls
it: two survivors from a third of their routes, warm-started, the set-up reused), each timed.
Printed: the median wall time and the overrun against the budget, per number of hogs, and
the machine's load average at the start.

Run: ``python tools/bench_load.py [--seconds 3] [--replan-seconds 0.5] [--runs 3] [--hogs 0 1 2]``.
``--repo DIR`` measures another checkout's code (e.g. ``git worktree add /tmp/base main``); given twice,
both are measured with their runs interleaved and a table printed for each.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tools.chaos import Hogs  # noqa: E402

MAP = "random-32-32-10"
STARTS = ("0.5,0.5", "5.5,0.5", "10.5,0.5")

_REPLANS = r"""
import json, sys, time
import mtusp
from fleet.replan import PlanRequest, make_plan
from mtusp.params import PlanParams
from mtusp.vehicle import rover_model
seconds, replan_s, runs = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
area = mtusp.read_map(mtusp.bundled_map(sys.argv[4]))
starts = [tuple(float(v) for v in s.split(",")) for s in sys.argv[5:]]
ids = tuple(f"ugv{i + 1}" for i in range(len(starts)))
model = rover_model()
try:  # as the coordinator does while its fleet comes up, where the code has it
    from mtusp.warmup import warm_up
    warm_up()
except ImportError:
    pass
first = make_plan(area, PlanRequest(vehicle_ids=ids, starts_m=tuple(starts),
                                    params=PlanParams(sensor_range_m=8.0, alpha=1.0, time_limit_s=seconds, seed=1,
                                                      vehicle=model)))
out = {"first_s": first.wall_s, "replans_s": []}
survivors = first.plan.vehicles[:-1]
at = tuple(tuple(float(c) for c in v.waypoints[len(v.waypoints) // 3]) for v in survivors)
for k in range(runs):
    t = time.monotonic()
    make_plan(area, PlanRequest(vehicle_ids=tuple(v.id for v in survivors), starts_m=at,
                                params=PlanParams(sensor_range_m=8.0, alpha=1.0, time_limit_s=replan_s, seed=1 + k,
                                                  vehicle=model), warm_start=first.plan))
    out["replans_s"].append(time.monotonic() - t)
print(json.dumps(out))
"""


def _env(repo: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(repo)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # as a user runs it: the bytecode cached, not compiled each start
    return env


def whole_command(repo: Path, seconds: float, out: Path) -> float | None:
    """Wall seconds of one ``mtusp plan ... --seconds`` process, from before it starts to its exit
    (None: it refused, its budget used up before planning began)."""
    argv = [sys.executable, "-m", "mtusp", "plan", MAP, "--range", "8", "--seconds", str(seconds), "--seed", "1",
            "--out", str(out)]
    for s in STARTS:
        argv += ["--start", s]
    t = time.monotonic()
    done = subprocess.run(argv, env=_env(repo), cwd=repo, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - t
    if done.returncode == 2 and "used up before planning began" in done.stderr:
        return None
    if done.returncode != 0:
        raise SystemExit(f"mtusp plan failed (exit {done.returncode}): {done.stderr.strip()[-300:]}")
    return wall


def replans(repo: Path, seconds: float, replan_s: float, runs: int) -> tuple[float, list[float]]:
    """Wall seconds of a fresh process's first plan of ``seconds`` (after the planner's warm-up where the
    code has one, as the coordinator makes it) and of ``runs`` in-process replans of ``replan_s`` after it."""
    argv = [sys.executable, "-c", _REPLANS, str(seconds), str(replan_s), str(runs), MAP, *STARTS]
    out = subprocess.run(argv, check=True, env=_env(repo), cwd=repo, capture_output=True, text=True).stdout
    got = json.loads(out.strip().splitlines()[-1])
    return got["first_s"], got["replans_s"]


def measure(repos: list[Path], hogs: int, args) -> dict[Path, dict]:
    """Every figure for each checkout of ``repos`` beside ``hogs`` hogs, the checkouts' runs interleaved
    (so that a change of the machine's other load falls on all alike)."""
    rows = {r: {"hogs": hogs, "plan_s": []} for r in repos}
    with Hogs(hogs, max_s=900.0), tempfile.TemporaryDirectory() as tmp:
        time.sleep(0.3)  # the hogs are running
        for k in range(args.runs):
            for i, repo in enumerate(repos):
                rows[repo]["plan_s"].append(whole_command(repo, args.seconds, Path(tmp) / f"plan{i}-{k}.json"))
        for repo in repos:
            rows[repo]["first_s"], rows[repo]["replan_s"] = replans(repo, args.seconds, args.replan_seconds, args.runs)
    return rows


def _row(r: dict, seconds: float, replan_seconds: float) -> str:
    done = [t for t in r["plan_s"] if t is not None]
    refused = len(r["plan_s"]) - len(done)
    p, q, f = (statistics.median(done) if done else None), statistics.median(r["replan_s"]), r["first_s"]
    cell = "-" if p is None else f"{p:.2f} s"
    over = "-" if p is None else f"{100 * (p / seconds - 1):+.0f} %"
    if refused:
        over += f" ({refused} of {len(r['plan_s'])} refused: budget used up before planning)"
    return (f"| {r['hogs']} | {cell} | {over} | {f:.2f} s ({100 * (f / seconds - 1):+.0f} %) | {q:.2f} s | "
            f"{100 * (q / replan_seconds - 1):+.0f} % |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="mtusp plan --seconds (default 3)")
    ap.add_argument("--replan-seconds", type=float, default=0.5, help="the replans' budget (default 0.5)")
    ap.add_argument("--runs", type=int, default=3, help="runs per number of hogs (default 3; the median is given)")
    ap.add_argument("--hogs", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--repo", type=Path, action="append",
                    help="a checkout whose code is measured (repeatable: measured interleaved; default this one)")
    ap.add_argument("--json", type=Path, help="also write the raw figures here")
    args = ap.parse_args(argv)
    repos = [r.resolve() for r in (args.repo or [ROOT])]
    load = os.getloadavg()[0]
    rows = {r: [] for r in repos}
    for h in args.hogs:
        for repo, row in measure(repos, h, args).items():
            rows[repo].append(row)
    print(f"{MAP}, {len(STARTS)} rovers; load average {load:.2f} at the start, {os.getloadavg()[0]:.2f} at the end, "
          f"{os.cpu_count()} cores; median of {args.runs}")
    for repo in repos:
        print(f"\n{repo}\n")
        print(f"| hogs | mtusp plan --seconds {args.seconds:g} (whole process) | overrun | first plan of "
              f"{args.seconds:g} s in a fresh process (one run) | replan of {args.replan_seconds:g} s (in process) | "
              f"overrun |")
        print("| --- | --- | --- | --- | --- | --- |")
        for r in rows[repo]:
            print(_row(r, args.seconds, args.replan_seconds))
    if args.json:
        args.json.write_text(json.dumps({"load": load, "seconds": args.seconds, "replan_seconds": args.replan_seconds,
                                         "rows": {str(k): v for k, v in rows.items()}}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
