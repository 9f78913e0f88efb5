"""Benchmark: the planner (ours, "tabu", and the paper's method, "paper") against an OR-Tools routing model.

Protocol (issue 2, "Speed and quality"); figures and the exact commands are in docs/benchmarks.md.

Instances: ``random-64-64-20`` (R = 10 m, 4 vehicles), ``lak307d`` (R = 12 m, 4 vehicles) and
``Berlin_1_256`` (1 m cells, R = 25 m, 8 vehicles), bundled maps read by ``mtusp.read_map``; the
vehicles start on the distinct free cells whose centres are nearest the map's lower-left corner;
alpha = 1 (min-max), free finish.

1. **First valid plan.** Wall time of ``mtusp.plan(..., iterations=0)`` (the constructed plan,
   polylines and verification included), median of ``--repeats`` (3) runs in one process after one
   warm-up run.
2. **Makespan at a budget.** For every budget in ``--budgets`` (10, 60 s) and seed in ``--seeds``:
   ``plan(..., time_limit_s=T, seed=S)`` for "tabu" and "paper", and the OR-Tools model of
   tools/ortools_model.py given the same wall time from before ``prepare()`` (set-up included).
   OR-Tools' node sequences are turned into polylines by the planner's own ``build_polyline``, and
   every plan (ours and OR-Tools') is scored by its polyline makespan and checked by ``mtusp.verify``.
   The ratio reported is makespan(ours) / makespan(OR-Tools) (target <= 0.9).
3. **Peak memory.** Every measurement runs in a fresh subprocess; it reports its own peak resident
   set size (``ru_maxrss`` of itself) and that of its children (the distance workers' pool), in MiB.

``--suite peer`` (issue 10) is another benchmark: ours against the stock peer of tools/peer_stock.py (greedy
viewpoint cover + OR-Tools routing) on the instances of tools/instances.py, each solver in a fresh subprocess at equal
wall-time budgets; see docs/benchmarks.md.

Run: ``python tools/bench_planner.py --out bench_planner.json`` (about 15 minutes on 2 cores);
``--quick`` runs the two small maps with a 3 s budget, one first-plan repeat (about a minute).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

INSTANCES = {  # name: (sensor range R in metres, vehicles)
    "random-64-64-20": (10.0, 4),
    "lak307d": (12.0, 4),
    "Berlin_1_256": (25.0, 8),
}
METHODS = ("tabu", "paper", "ortools", "ortools-c1", "ortools-points")
# ortools-cK: OR-Tools with at most K candidates per set; ortools-points: OR-Tools routing the viewpoints our
# planner keeps after its visibility pruning (the same points our search orders: a test of search alone)


def corner_starts(area, count: int) -> list[tuple[float, float]]:
    """Centres of the ``count`` distinct free cells nearest the lower-left corner of the map."""
    import numpy as np

    rr, cc = np.nonzero(area.free)
    x, y = area.cell_center(rr, cc)
    x0, y0 = area.origin
    order = np.lexsort((cc, -rr, np.hypot(x - x0, y - y0)))[:count]
    if len(order) < count:
        raise ValueError(f"map {area.name} has only {len(order)} free cells for {count} vehicles")
    return [(float(x[i]), float(y[i])) for i in order]


def load(name: str):
    import mtusp

    if name not in INSTANCES:
        raise ValueError(f"unknown instance {name!r}; choose from {', '.join(INSTANCES)}")
    area = mtusp.read_map(mtusp.bundled_map(name))
    r, n = INSTANCES[name]
    return area, corner_starts(area, n), r


def _memory() -> dict:
    kib_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kib_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {"peak_rss_mib": round(kib_self / 1024, 1), "peak_rss_children_mib": round(kib_children / 1024, 1)}


def job_first(name: str, repeats: int, seed: int) -> dict:
    import mtusp

    area, starts, r = load(name)
    mtusp.plan(area, starts, r, iterations=0, time_limit_s=None, seed=seed)  # warm-up
    times, last = [], None
    for _ in range(repeats):
        t = time.monotonic()
        last = mtusp.plan(area, starts, r, iterations=0, time_limit_s=None, seed=seed)
        times.append(time.monotonic() - t)
    return {"job": "first", "instance": name, "seed": seed, "seconds": [round(t, 3) for t in times],
            "median_s": round(statistics.median(times), 3), "makespan_m": round(last.plan.makespan_m, 2),
            "ok": last.report.ok, "coverage": last.report.coverage, "sets": last.stats.sets,
            "candidates": last.stats.candidates, "setup_s": last.stats.setup_s, **_memory()}


def job_ours(name: str, method: str, budget: float, seed: int) -> dict:
    import mtusp

    area, starts, r = load(name)
    t = time.monotonic()
    res = mtusp.plan(area, starts, r, alpha=1.0, time_limit_s=budget, seed=seed, method=method)
    wall = time.monotonic() - t
    return {"job": "budget", "instance": name, "method": method, "budget_s": budget, "seed": seed,
            "wall_s": round(wall, 3), "makespan_m": round(res.plan.makespan_m, 2), "total_m": round(res.plan.total_m, 2),
            "ok": res.report.ok, "coverage": res.report.coverage, "iterations": res.stats.iterations,
            "sets": res.stats.sets, **_memory()}


def _max_candidates(method: str) -> int | None:
    """``ortools`` -> None (all candidates), ``ortools-cK`` -> K."""
    if method in ("ortools", "ortools-points"):
        return None
    if method.startswith("ortools-c") and method[9:].isdigit() and int(method[9:]) > 0:
        return int(method[9:])
    raise ValueError(f"unknown method {method!r}: use tabu, paper, ortools or ortools-cK (K candidates per set)")


def _viewpoint_instance(inst, starts, seed: int):
    """The instance with one singleton set per viewpoint that our planner keeps after construction and pruning
    (what ``plan()`` does before its viewpoint search); these points together see every target cell."""
    import dataclasses

    import numpy as np

    from mtusp.prune import ViewCache, prune_stops
    from mtusp.construct import construct, nearest_sets, order_by_distance

    o, cand, rg = inst.oracle, inst.cand, inst.route_graph
    near = nearest_sets(o.set_distances(cand.set_nodes), 10)
    start_dist = np.array([o.D[np.ix_(s, inst.start_nodes)].min() for s in cand.set_nodes])
    states = construct(rg, len(starts), alpha=1.0, near=near, order=order_by_distance(start_dist))
    routes = [rg.choose(v, s.seq) for v, s in enumerate(states)]
    views = ViewCache(inst.area, cand.cells, inst.targets, inst.sensor_range_m)
    fixed = [views.point_view(tuple(map(float, p))) for p in starts]
    points = sorted({p for r in prune_stops(routes, inst.start_nodes, fixed, views, o, inst.finish_nodes) for p in r})
    singles = tuple(np.array([p], dtype=np.int64) for p in points)
    return dataclasses.replace(inst, cand=dataclasses.replace(cand, set_nodes=singles))


def job_ortools(name: str, method: str, budget: float, seed: int, exact: bool) -> dict:
    import numpy as np

    import mtusp
    from mtusp.planner import prepare
    from mtusp.taut import build_polyline
    from tools.ortools_model import solve

    max_candidates = _max_candidates(method)
    area, starts, r = load(name)
    t0 = time.monotonic()
    inst = prepare(area, starts, r)
    if method == "ortools-points":
        inst = _viewpoint_instance(inst, starts, seed)
    t_prep = time.monotonic() - t0
    run = solve(inst, t0 + budget, max_candidates=max_candidates, exact=exact, budget_start=t0)
    wall = time.monotonic() - t0
    out = {"job": "budget", "instance": name, "method": method, "budget_s": budget, "seed": seed,
           "wall_s": round(wall, 3), "status": run.status, "nodes": run.nodes, "pairs": run.pairs,
           "bounded_pairs": run.bounded_pairs, "prepare_s": round(t_prep, 3),
           "distances_s": round(run.seconds_distances - t_prep, 3), "model_s": round(run.seconds_model, 3),
           "search_s": round(run.seconds_search, 3), "search_limit_s": round(run.search_limit_s, 3),
           "solutions": len(run.solutions),
           "first_solution_s": round(run.solutions[0][0], 3) if run.solutions else None,
           "model_makespan_m": run.model_makespan_m, "max_candidates": max_candidates, "exact": exact,
           "sets": len(inst.cover)}
    if run.routes is None:
        out.update(makespan_m=None, total_m=None, ok=False, coverage=None)
    else:
        t = time.monotonic()
        paths = {}
        for v, nodes in enumerate(run.routes):
            wps, _ = build_polyline(area, inst.oracle, starts[v], inst.start_nodes[v], list(nodes), None)
            paths[f"ugv{v + 1}"] = wps
        lengths = [float(np.hypot(*np.diff(w, axis=0).T).sum()) if len(w) > 1 else 0.0 for w in paths.values()]
        rep = mtusp.verify(area, paths, r, inst.targets, inst.unreachable_cells)
        out.update(makespan_m=round(max(lengths), 2), total_m=round(sum(lengths), 2), ok=rep.ok,
                   coverage=rep.coverage, scoring_s=round(time.monotonic() - t, 3))
    out.update(_memory())
    return out


# ---- the peer suite (issue 10): the stock peer of tools/peer_stock.py against ours, on tools/instances.py ----

def _peer_memory_and_check(inst, paths: dict, targets) -> dict:
    import mtusp

    rep = mtusp.verify(inst.area, paths, inst.sensor_range_m, targets)
    lengths = [float(np.hypot(*np.diff(w, axis=0).T).sum()) if len(w) > 1 else 0.0
               for w in (np.asarray(p, dtype=float).reshape(-1, 2) for p in paths.values())]
    return {"makespan_m": round(max(lengths), 2), "total_m": round(sum(lengths), 2), "ok": rep.ok,
            "coverage": rep.coverage, "check": rep.summary(), **_memory()}


def job_peer_suite(name: str, solver: str, budget: float, seed: int) -> dict:
    """One solver on one instance at one budget; both plans checked by ``mtusp.verify`` against the same
    targets (the free cells reachable from the starts, computed by the peer's own code)."""
    import mtusp
    from tools.instances import load as load_instance
    from tools.peer_stock import plan_peer, reachable_targets

    inst = load_instance(name)
    targets = reachable_targets(inst.area, inst.starts)
    out = {"job": "peer", "instance": name, "solver": solver, "budget_s": budget, "seed": seed,
           "shape": list(inst.area.shape), "vehicles": inst.vehicles, "sensor_range_m": inst.sensor_range_m,
           "target_cells": int(targets.sum()), "mtusp_module": mtusp.__file__}
    if solver == "peer":
        t = time.monotonic()
        res = plan_peer(inst.area, inst.starts, inst.sensor_range_m, time_limit_s=budget)
        wall = time.monotonic() - t
        c = res.cover
        out.update(wall_s=round(wall, 3), first_plan_s=_round(res.first_solution_s), status=res.status,
                   solutions=res.solutions, viewpoints=len(c.cells), greedy=c.greedy, singletons=c.singletons,
                   stride=c.lattice_stride, candidates=c.candidates, candidates_viewed=c.candidates_viewed,
                   cover_truncated=c.truncated, cover_s=round(c.elapsed_s, 3),
                   distances_s=round(res.distances_s, 3), search_s=round(res.search_s, 3),
                   pull_s=round(res.pull_s, 3), model_makespan_m=_round(res.model_makespan_m))
        paths = {f"ugv{v + 1}": p for v, p in enumerate(res.paths)}
    elif solver == "ours":
        first: list[float] = []
        t = time.monotonic()

        def progress(msg: str) -> None:  # plan() reports its constructed plan as "first plan after ..."
            if not first and msg.startswith("first plan"):
                first.append(time.monotonic() - t)

        res = mtusp.plan(inst.area, list(inst.starts), inst.sensor_range_m, alpha=1.0, **{_budget_keyword(): budget},
                         seed=seed,
                         on_progress=progress)
        wall = time.monotonic() - t
        stats = getattr(res, "stats", None)  # informative only (names differ across planner versions)
        out.update(wall_s=round(wall, 3), first_plan_s=_round(first[0] if first else None),
                   iterations=getattr(stats, "iterations", None),
                   setup_s=getattr(stats, "setup_s", getattr(stats, "seconds_setup", None)),
                   sets=getattr(stats, "sets", None), own_check_ok=getattr(getattr(res, "report", None), "ok", None),
                   viewpoints=sum(len(getattr(v, "surveillance", ())) for v in res.plan.vehicles))
        paths = {v.id: np.asarray(v.waypoints, dtype=float) for v in res.plan.vehicles}
    elif solver == "cover":  # the paper's cover as an OR-Tools set TSP (tools/ortools_model.py), set-up included
        from mtusp.planner import prepare
        from mtusp.taut import build_polyline
        from tools.ortools_model import solve

        t = time.monotonic()
        cov = prepare(inst.area, list(inst.starts), inst.sensor_range_m, method="tabu")
        run = solve(cov, t + budget, budget_start=t)
        paths = {}
        if run.routes is not None:
            for v, nodes in enumerate(run.routes):
                wps, _ = build_polyline(inst.area, cov.oracle, inst.starts[v], cov.start_nodes[v], list(nodes), None)
                paths[f"ugv{v + 1}"] = wps
        wall = time.monotonic() - t
        out.update(wall_s=round(wall, 3), status=run.status, sets=len(cov.cover), solutions=len(run.solutions),
                   first_plan_s=round(run.solutions[0][0], 3) if run.solutions else None,
                   viewpoints=sum(len(r) for r in run.routes) if run.routes is not None else None)
        if not paths:
            out.update(makespan_m=None, ok=False, **_memory())
            return out
    else:
        raise ValueError(f"unknown solver {solver!r}: use peer, cover or ours")
    out.update(_peer_memory_and_check(inst, paths, targets))
    return out


def _budget_keyword() -> str:
    """plan()'s wall-time keyword: ``time_limit_s`` (``seconds`` before the rename), so the suite also measures
    earlier planner versions (the baseline in docs/benchmarks.md)."""
    import inspect

    import mtusp

    return "time_limit_s" if "time_limit_s" in inspect.signature(mtusp.plan).parameters else "seconds"


def _round(x, nd: int = 3):
    return None if x is None else round(float(x), nd)


def geomean(values: list[float]) -> float | None:
    return float(np.exp(np.mean(np.log(values)))) if values else None


def summarize_peer(results: list[dict]) -> list[str]:
    """Per instance and budget: the stock peer, the cover peer (if run), ours, ours / the better peer; geomeans."""
    rows: dict = {}
    for r in results:
        key = (r["instance"], r.get("budget_s", r.get("budget")), r.get("seed", 1))
        rows.setdefault(key, {})[r["solver"]] = r
    several = len({k[2] for k in rows}) > 1  # seeds: each row names its own
    lines = ["stock peer (greedy viewpoint cover + OR-Tools), cover peer (the paper's cover as an OR-Tools set TSP) "
             "and ours, makespan in m (polyline, mtusp.verify); ratio = ours / the better valid peer; "
             "wall = the call, set-up included; MiB = peak RSS (+ largest child)",
             f"{'instance':<17} {'cells':>7} {'N':>2} {'R':>3} {'T s':>4} {'peer m':>8} {'cover m':>8} {'ours m':>8} "
             f"{'ratio':>6} {'ok':>5} {'first s p/c/o':>15} {'wall s p/c/o':>16} {'MiB p/c/o':>15}  notes"]
    by_budget: dict = {}

    def f(r, k, spec="{:.1f}"):
        return "-" if r is None else _fmt(r.get(k), spec)

    for (name, budget, seed), group in sorted(rows.items(), key=lambda kv: (kv[0][1], list(rows).index(kv[0]))):
        p, c, o = group.get("peer"), group.get("cover"), group.get("ours")
        name = f"{name} s{seed}" if several else name
        errs = [f"{k}: {v['error']}" for k, v in group.items() if "error" in v]
        if errs or o is None:
            lines.append(f"{name:<17} {'':>7} {'':>2} {'':>3} {budget:>4g} ERROR {'; '.join(errs) or 'missing run'}")
            continue
        peers = [r["makespan_m"] for r in (p, c) if r is not None and r.get("ok") and r.get("makespan_m")]
        ratio = o["makespan_m"] / min(peers) if (peers and o["ok"]) else None
        if ratio is not None:
            by_budget.setdefault(budget, []).append(ratio)
        ref = p or c or o  # the peers were not asked for: ours alone, no ratio
        shape = "x".join(map(str, ref["shape"]))
        oks = "".join("-" if r is None else ("y" if r.get("ok") else "N") for r in (p, c, o))
        mem = "/".join(f(r, "peak_rss_mib", "{:.0f}") for r in (p, c, o)) + (
            f"+{o['peak_rss_children_mib']:.0f}" if o.get("peak_rss_children_mib") else "")
        notes = (f"peer {p['viewpoints']} vp; " if p else "") + f"ours {o.get('viewpoints')} vp, " \
            f"{_fmt(o.get('iterations'), '{}')} it"
        lines.append(f"{name:<17} {shape:>7} {ref['vehicles']:>2} {ref['sensor_range_m']:>3.0f} {budget:>4g} "
                     f"{f(p, 'makespan_m'):>8} {f(c, 'makespan_m'):>8} {o['makespan_m']:>8.1f} "
                     f"{_fmt(ratio, '{:.3f}'):>6} {oks:>5} "
                     f"{'/'.join(f(r, 'first_plan_s', '{:.2f}') for r in (p, c, o)):>15} "
                     f"{'/'.join(f(r, 'wall_s') for r in (p, c, o)):>16} {mem:>15}  {notes}")
    for budget, ratios in by_budget.items():
        lines.append(f"geometric mean of ours / the better peer at {budget:g} s: {geomean(ratios):.3f} over "
                     f"{len(ratios)} instances (best {min(ratios):.3f}, worst {max(ratios):.3f})")
    ours = {(r["instance"], r.get("budget_s"), r.get("seed", 1)): r for r in results
            if r.get("solver") == "ours" and r.get("ok")}
    budgets = sorted({b for _, b, _ in ours})
    if len(budgets) > 1:
        top = budgets[-1]
        for b in budgets[:-1]:
            rel = [ours[(n, b, sd)]["makespan_m"] / ours[(n, top, sd)]["makespan_m"] for n, bb, sd in ours
                   if bb == b and (n, top, sd) in ours]
            if rel:
                lines.append(f"convergence: ours at {b:g} s / ours at {top:g} s: worst {max(rel):.3f}, "
                             f"geometric mean {geomean(rel):.3f} over {len(rel)} runs (instance and seed)")
    return lines


def main_peer(args, ap) -> int:
    from tools.instances import QUICK, SPECS

    names = (args.instances.split(",") if args.instances else list(QUICK if args.quick else SPECS))
    for n in names:
        if n not in SPECS:
            ap.error(f"unknown instance {n!r} for --suite peer; choose from {', '.join(SPECS)}")
    budgets = [float(b) for b in (args.budgets or ("2" if args.quick else "10,60")).split(",")]
    if any(not b > 0 for b in budgets):
        ap.error(f"budgets must be positive seconds, got {args.budgets}")
    seeds = [int(x) for x in args.seeds.split(",")]
    try:
        import ortools
    except ImportError:
        ap.error("OR-Tools is not installed: pip install -e '.[bench]' (or pip install ortools)")
    meta = {"argv": sys.argv, "suite": "peer", "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "cpus": os.cpu_count(), "python": sys.version.split()[0], "ortools": ortools.__version__,
            **_git_state()}
    solvers = args.solvers.split(",") if getattr(args, "solvers", None) else ["peer", "cover", "ours"]
    for s_ in solvers:
        if s_ not in ("peer", "cover", "ours"):
            ap.error(f"unknown solver {s_!r}; choose from peer, cover, ours")
    specs = [{"kind": "peer", "instance": n, "solver": s, "budget": b, "seed": seed}
             for b in budgets for seed in seeds for n in names for s in solvers]
    results = []
    for k, spec in enumerate(specs):
        label = " ".join(f"{key}={val}" for key, val in spec.items())
        print(f"[{k + 1}/{len(specs)}] {label}", file=sys.stderr, flush=True)
        load_before = os.getloadavg()[0]
        t = time.monotonic()
        res = run_job(spec, 3 * spec["budget"] + 300.0)
        res["process_s"] = round(time.monotonic() - t, 3)
        res["load_1min"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]  # the machine's, before and after
        res.setdefault("solver", spec["solver"])
        res.setdefault("instance", spec["instance"])
        results.append(res)
        if args.out:
            args.out.write_text(json.dumps({"meta": meta, "results": results}, indent=1))
    print("\n".join(summarize_peer(results)))
    return 0


def worker(spec: dict) -> dict:
    kind = spec["kind"]
    if kind == "peer":
        return job_peer_suite(spec["instance"], spec["solver"], spec["budget"], spec["seed"])
    if kind == "first":
        return job_first(spec["instance"], spec["repeats"], spec["seed"])
    if spec["method"].startswith("ortools"):
        return job_ortools(spec["instance"], spec["method"], spec["budget"], spec["seed"], spec.get("exact", False))
    return job_ours(spec["instance"], spec["method"], spec["budget"], spec["seed"])


def run_job(spec: dict, timeout_s: float) -> dict:
    """One measurement in a fresh interpreter; its last stdout line is the JSON result."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(spec)]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env, cwd=str(ROOT))
    except subprocess.TimeoutExpired:
        return {**spec, "error": f"timed out after {timeout_s:.0f} s"}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {**spec, "error": f"exit {proc.returncode}: {tail}"}
    return json.loads(lines[-1])


def _fmt(x, spec="{:.1f}") -> str:
    return "-" if x is None else spec.format(x)


def best_baseline(budget_results: list[dict], points: bool = False) -> dict:
    """(instance, budget, seed) -> the shortest verified OR-Tools makespan: over the variants of the issue's
    model (one disjunction per set: ``ortools``, ``ortools-cK``), or (``points``) of ``ortools-points``."""
    ref: dict = {}
    for r in budget_results:
        if not (r["method"].startswith("ortools") and r.get("ok") and r.get("makespan_m") is not None):
            continue
        if (r["method"] == "ortools-points") != points:
            continue
        key = (r["instance"], r["budget_s"], r["seed"])
        ref[key] = min(ref.get(key, float("inf")), r["makespan_m"])
    return ref


def summarize(results: list[dict]) -> list[str]:
    lines = ["first valid plan (plan(..., iterations=0)), median of repeats after a warm-up:",
             f"{'instance':<16} {'median s':>9} {'runs s':<24} {'makespan m':>10} {'ok':>3} {'sets':>5} "
             f"{'peak MiB':>8} {'+child':>7}"]
    for r in results:
        if r.get("job") == "first":
            lines.append(f"{r['instance']:<16} {r['median_s']:>9.2f} {','.join(map(str, r['seconds'])):<24} "
                         f"{r['makespan_m']:>10.1f} {'yes' if r['ok'] else 'NO':>3} {r['sets']:>5} "
                         f"{r['peak_rss_mib']:>8.0f} {r['peak_rss_children_mib']:>7.0f}")
        elif "error" in r and r.get("kind") == "first":
            lines.append(f"{r['instance']:<16} ERROR {r['error']}")
    budget = [r for r in results if r.get("job") == "budget" or (r.get("kind") == "budget" and "error" in r)]
    if len(lines) == 2:
        lines = []
    if not budget:
        return lines
    lines += ["", "makespan (m, polyline, verified) at a wall-time budget; ratio = ours / best verified OR-Tools "
              "model of one disjunction per set at that budget; vs pts = ours / OR-Tools on our kept viewpoints:",
              f"{'instance':<16} {'T s':>4} {'seed':>4} {'method':<14} {'makespan':>9} {'ok':>3} {'wall s':>7} "
              f"{'ratio':>6} {'vs pts':>6} {'peak MiB':>8} {'+child':>7}  notes"]
    ref = best_baseline(budget)
    ref_pts = best_baseline(budget, points=True)
    for r in budget:
        key = (r["instance"], r.get("budget_s", r.get("budget")), r["seed"])
        if "error" in r:
            lines.append(f"{key[0]:<16} {key[1]:>4g} {key[2]:>4} {r['method']:<14} ERROR {r['error']}")
            continue
        ours = r["makespan_m"] is not None and r["ok"] and not r["method"].startswith("ortools")
        base, base_pts = ref.get(key), ref_pts.get(key)
        ratio = r["makespan_m"] / base if (base and ours) else None
        ratio_pts = r["makespan_m"] / base_pts if (base_pts and ours) else None
        notes = ""
        if r["method"].startswith("ortools"):
            setup = r["prepare_s"] + r["distances_s"] + r["model_s"]
            notes = (f"{r['status']}; {r['nodes']} nodes; set-up {setup:.1f} s"
                     f"; first sol. {_fmt(r['first_solution_s'])} s; {r['solutions']} sols")
            if r["bounded_pairs"]:
                notes += f"; {r['bounded_pairs']} bounded pairs"
            if r["max_candidates"]:
                notes += f"; <= {r['max_candidates']} cand./set"
        else:
            notes = f"{r['iterations']} iterations"
        lines.append(f"{key[0]:<16} {key[1]:>4g} {key[2]:>4} {r['method']:<14} {_fmt(r['makespan_m']):>9} "
                     f"{('yes' if r['ok'] else 'NO') if r['makespan_m'] is not None else '-':>3} {r['wall_s']:>7.1f} "
                     f"{_fmt(ratio, '{:.3f}'):>6} {_fmt(ratio_pts, '{:.3f}'):>6} {r['peak_rss_mib']:>8.0f} "
                     f"{r['peak_rss_children_mib']:>7.0f}"
                     f"  {notes}")
    return lines


def _git_state() -> dict:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "mtusp"], cwd=ROOT, capture_output=True,
                               text=True).stdout.split()
        return {"commit": head, "mtusp_uncommitted": dirty[1::2]}
    except OSError:
        return {}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instances", default=None, help="comma-separated (default: all three; --quick: the small two)")
    ap.add_argument("--budgets", default=None, help="seconds, comma-separated (default 10,60; --quick: 3)")
    ap.add_argument("--seeds", default="1", help="comma-separated seeds for the budget runs (default 1)")
    ap.add_argument("--methods", default=",".join(METHODS),
                    help="comma-separated from tabu, paper, ortools (all candidates), ortools-cK (K per set)")
    ap.add_argument("--repeats", type=int, default=None, help="first-plan runs after the warm-up (default 3)")
    ap.add_argument("--no-first", action="store_true", help="skip the first-plan measurement")
    ap.add_argument("--no-budget", action="store_true", help="skip the budget runs")
    ap.add_argument("--ortools-exact", action="store_true",
                    help="compute every distance for OR-Tools (counts against its budget) instead of hub bounds")
    ap.add_argument("--quick", action="store_true", help="small maps, 3 s budget, one first-plan repeat")
    ap.add_argument("--out", type=Path, default=None, help="write all results as JSON here")
    ap.add_argument("--solvers", default=None,
                    help="--suite peer: comma-separated from peer (stock), cover (OR-Tools on the paper's cover), ours "
                         "(default all three)")
    ap.add_argument("--suite", choices=("ortools", "peer"), default="ortools",
                    help="ortools: ours and the paper's method against OR-Tools models of our cover (issue 2); "
                         "peer: ours against the stock peer of tools/peer_stock.py on tools/instances.py (issue 10)")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker is not None:
        print(json.dumps(worker(json.loads(args.worker))), flush=True)
        return 0
    if args.suite == "peer":
        return main_peer(args, ap)
    names = (args.instances or ("random-64-64-20,lak307d" if args.quick else ",".join(INSTANCES))).split(",")
    for n in names:
        if n not in INSTANCES:
            ap.error(f"unknown instance {n!r}; choose from {', '.join(INSTANCES)}")
    budgets = [float(b) for b in (args.budgets or ("3" if args.quick else "10,60")).split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    methods = args.methods.split(",")
    for m in methods:
        if m not in ("tabu", "paper") and not m.startswith("ortools"):
            ap.error(f"unknown method {m!r}")
        if m.startswith("ortools"):
            try:
                _max_candidates(m)
            except ValueError as e:
                ap.error(str(e))
    repeats = args.repeats or (1 if args.quick else 3)
    specs = []
    if not args.no_first:
        specs += [{"kind": "first", "instance": n, "repeats": repeats, "seed": seeds[0]} for n in names]
    if not args.no_budget:
        specs += [{"kind": "budget", "instance": n, "method": m, "budget": b, "seed": s,
                   "exact": args.ortools_exact}
                  for n in names for b in budgets for s in seeds for m in methods]
    meta = {"argv": sys.argv, "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "cpus": os.cpu_count(), "python": sys.version.split()[0], **_git_state()}
    try:
        import ortools
        meta["ortools"] = ortools.__version__
    except ImportError:
        if any(m.startswith("ortools") for m in methods) and not args.no_budget:
            ap.error("OR-Tools is not installed: pip install -e '.[bench]' (or pip install ortools)")
    results = []
    for k, spec in enumerate(specs):
        label = " ".join(f"{key}={val}" for key, val in spec.items() if val not in (None, False))
        print(f"[{k + 1}/{len(specs)}] {label}", file=sys.stderr, flush=True)
        timeout = 600.0 if spec["kind"] == "first" else 3 * spec["budget"] + 300.0
        res = run_job(spec, timeout)
        res.setdefault("kind", spec["kind"])
        results.append(res)
        if args.out:
            args.out.write_text(json.dumps({"meta": meta, "results": results}, indent=1))
    print("\n".join(summarize(results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
