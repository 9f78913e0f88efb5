"""Repeated ``mtusp demo`` runs and, from each run's MCAP log alone, whether the bodies kept apart.

Each run is ``mtusp demo --count N --spacing 1 --contact`` (``--spacing 0``: the demo's depot) (mock rovers that collide where their
bodies touch) in a fresh out-dir; then ``mtusp log separation RUN.mcap --json`` gives the least
body gap, and the log's ``collision`` events the contacts. ``--hogs K`` starts K busy-looping
processes beside the runs (a loaded machine; stopped at the end). Printed per run: outcome,
least body gap, time below the separation, contacts, holds; then the totals.

Run: ``python tools/demo_separation_runs.py [--runs 15] [--count 6] [--spacing 1] [--hogs 1] [--out /tmp/runs]
[-- extra mtusp demo flags]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _mtusp(*args: str, timeout_s: float = 600) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "mtusp", *args], capture_output=True, text=True, env=env,
                          timeout=timeout_s, cwd=ROOT)


def _contacts(mcap: Path) -> int:
    sys.path.insert(0, str(ROOT))
    from mission_io.mcaplog import iter_records

    return sum(1 for r in iter_records(mcap, ["/events"]) if json.loads(r.data).get("kind") == "collision")


def one_run(k: int, out: Path, count: int, spacing_m: float, extra: list[str]) -> dict:
    d = out / f"run{k:02d}"
    spacing = ["--spacing", f"{spacing_m:g}"] if spacing_m > 0 else []
    p = _mtusp("demo", "--count", str(count), *spacing, "--contact", "--out-dir", str(d), *extra)
    summary = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else {}
    rep = _mtusp("log", "separation", str(d / "run.mcap"), "--json")
    sep = json.loads(rep.stdout) if rep.returncode == 0 and rep.stdout.strip() else {}
    below = max((q["below_separation_s"] for q in sep.get("pairs", [])), default=None)
    live = summary.get("separation") or {}
    return dict(run=k, rc=p.returncode, outcome=summary.get("outcome", "?"), least_gap_m=sep.get("least_gap_m"),
                pair="-".join(sep.get("least_pair", [])), below_s=below,
                contacts=_contacts(d / "run.mcap") if (d / "run.mcap").exists() else None,
                holds=live.get("holds"), held_s=live.get("held_s"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--spacing", type=float, default=1.0, help="metres between parked rovers (0: the demo's depot)")
    ap.add_argument("--hogs", type=int, default=1, help="busy-looping processes beside the runs")
    ap.add_argument("--out", type=Path, default=Path("/tmp/demo-separation-runs"))
    ap.add_argument("extra", nargs="*", help="further mtusp demo flags (after --)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.hogs)]
    rows = []
    try:
        where = f"--spacing {args.spacing:g}" if args.spacing > 0 else "(depot)"
        print(f"{args.runs} runs of mtusp demo --count {args.count} {where} --contact {' '.join(args.extra)}"
              f" beside {args.hogs} CPU hog(s), in {args.out}", flush=True)
        print("run rc outcome        gap m  pair       below s contacts holds held s", flush=True)
        for k in range(args.runs):
            r = one_run(k, args.out, args.count, args.spacing, args.extra)
            rows.append(r)
            print(f"{r['run']:3d} {r['rc']:2d} {r['outcome']:<12} {r['least_gap_m']!s:>7} {r['pair']:<10} "
                  f"{r['below_s']!s:>7} {r['contacts']!s:>8} {r['holds']!s:>5} {r['held_s']!s:>6}", flush=True)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    gaps = [r["least_gap_m"] for r in rows if r["least_gap_m"] is not None]
    print(f"{len(rows)} runs: {sum(1 for r in rows if r['outcome'] == 'complete')} complete, "
          f"{sum(1 for r in rows if r['contacts'])} with contacts ({sum(r['contacts'] or 0 for r in rows)} in all), "
          f"{sum(1 for g in gaps if g < 0.3 - 1e-9)} below 0.3 m; least body gap min {min(gaps, default=float('nan')):.3f} m, "
          f"median {statistics.median(gaps) if gaps else float('nan'):.3f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
