"""``mtusp plan``: plan a map, check the plan, write plan.json (and a PNG)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from mtusp.app.argtypes import non_negative, positive
from mtusp.maps import map_spec_help
from mtusp.params import DEFAULT_TIME_LIMIT_S, RUN_SEED
from mtusp.separation import DEFAULT_SEPARATION_M
from mtusp.variants import CoverKind, Finish, Method, Steering, choices


def _point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a point X,Y in metres") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite point")
    return x, y


def _range(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of metres (or 'inf')") from None
    return value


MAX_SECONDS = 86_400.0  # a day: beyond, a typo, not a budget


_positive_m = positive("metres")
_positive_m_s = positive("m/s")
_budget_s = positive("seconds", at_most=MAX_SECONDS, note="the planner returns its best plan by then")


def register(sub) -> None:
    p = sub.add_parser("plan", help="plan minimum-time surveillance of a map",
                       description="Plan paths for a fleet so that every reachable free cell of MAP is seen, "
                                   "in minimum time (Anisi & Ogren), check them, and write plan.json.")
    p.add_argument("map", metavar="MAP", help=map_spec_help())
    p.add_argument("--range", dest="sensor_range", type=_range, required=True, metavar="R",
                   help="sensor range in metres ('inf': walls alone limit sight)")
    p.add_argument("--start", type=_point, action="append", required=True, metavar="X,Y",
                   help="a vehicle's start in the map frame, metres; once per vehicle")
    p.add_argument("--resolution", type=float, default=None, metavar="M",
                   help="cell size of a Moving AI map in metres (default 1; a ROS map carries its own)")
    p.add_argument("--cell", type=_positive_m, default=None, metavar="M",
                   help="plan on coarser cells of M metres (free only where all fine cells are free)")
    _vehicle_flags(p)
    p.add_argument("--keep-out", default=None, metavar="FILE",
                   help="keep-out zones and an inclusion boundary (JSON in map metres or lat/lon with --origin, or "
                        "GeoJSON): planned around with --robot-radius + clearance, kept in the plan for the "
                        "autopilot's fence (docs/fences.md)")
    p.add_argument("--alpha", type=float, default=1.0, metavar="A",
                   help="objective weight: 1 minimises the makespan, 0 the total distance (default 1)")
    p.add_argument("--finish", choices=choices(Finish), default=Finish.FREE.value, help="where the vehicles end")
    p.add_argument("--seconds", type=_budget_s, default=DEFAULT_TIME_LIMIT_S, metavar="T",
                   help="time bound for the whole run, reading included (default 10)")
    p.add_argument("--iterations", type=int, default=None, metavar="K",
                   help="search iteration bound (with --seed the result is reproducible)")
    p.add_argument("--seed", type=int, default=RUN_SEED, metavar="S", help="random seed (default 1)")
    p.add_argument("--method", default=Method.VIEWS.value, choices=choices(Method),
                   help="views: lattice viewpoints, coverage-aware search (default); "
                        "tabu: relocate/exchange/2-opt Tabu search on a pruned maximal cover; "
                        "paper: the paper's pairwise-interchange Tabu search on the full maximal cover")
    p.add_argument("--cover", default=CoverKind.MAXIMAL.value, choices=choices(CoverKind),
                   help="maximal convex cover (default) or a disjoint partition (the paper's Figure 5)")
    p.add_argument("--id", dest="ids", action="append", default=None, metavar="NAME",
                   help="vehicle ids, once per --start (default ugv1, ugv2, ...)")
    _output_flags(p)
    p.set_defaults(func=run)


def _vehicle_flags(p) -> None:
    v = p.add_argument_group("vehicle (the plan's vehicle block; the upload sets the autopilot for it)")
    v.add_argument("--robot-radius", type=float, default=0.0, metavar="M",
                   help="the rover's radius: obstacles are inflated by it first (default 0)")
    v.add_argument("--steering", choices=choices(Steering), default=Steering.SKID.value,
                   help="skid: straight legs, turns in place (default); car: curvature at most 1/--turn-radius")
    v.add_argument("--turn-radius", type=float, default=None, metavar="M",
                   help="the car's minimum turning radius in metres (needed with --steering car)")
    v.add_argument("--no-reverse", dest="can_reverse", action="store_false",
                   help="the car cannot drive backwards: forward paths only (by default a car reverses out of "
                        "a dead end or a pocket where a turn does not fit, MAV_CMD_DO_SET_REVERSE in the mission)")
    v.add_argument("--speed", type=float, default=None, metavar="M_S",
                   help="driving speed the autopilot is set to, m/s (default 1)")
    v.add_argument("--max-speed", type=_positive_m_s, default=None, metavar="M_S",
                   help="the highest --speed accepted (default 10 m/s, mtusp/limits.py)")
    v.add_argument("--clearance", type=float, default=None, metavar="M",
                   help="margin kept beyond the robot radius wherever the free space allows (default 0.2)")
    v.add_argument("--view-margin", type=float, default=None, metavar="M",
                   help="every cell is seen from anywhere within M of its waypoint, since a rover takes a waypoint "
                        "as reached within its acceptance radius (default: that radius, 0.25-0.5 m; 0: from "
                        "the exact points, the paper's problem)")
    v.add_argument("--separation", type=non_negative("metres"), default=DEFAULT_SEPARATION_M, metavar="M",
                   help="gap kept between the rovers' bodies (discs of --robot-radius), driven as timed within "
                        "+-20 %% in time: routes are timed and the rovers wait at waypoints where needed "
                        "(default 0.3; docs/separation.md)")


def _output_flags(p) -> None:
    p.add_argument("--out", required=True, metavar="plan.json", help="where to write the plan")
    p.add_argument("--plot", default=None, metavar="plan.png",
                   help="also draw the plan to a picture: PNG, or PDF / SVG by the suffix (.png, .pdf, .svg)")
    p.add_argument("--log", default=None, metavar="plan.mcap", help="also log the plan (and with --origin the map, "
                                                                    "cover and routes as GeoJSON) to an MCAP file")
    p.add_argument("--origin", default=None, metavar="LAT,LON[,ALT]",
                   help="WGS84 position of the map frame's origin, for --log's GeoJSON layers and a lat/lon "
                        "--keep-out file")
    p.add_argument("--bearing", type=float, default=None, metavar="DEG",
                   help="compass bearing of the map's x axis, with --origin (default 90: east)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")



def run(args) -> int:
    import time

    import mtusp
    from mtusp.planner import request, run_request

    t0 = getattr(args, "started", None) or time.monotonic()  # the command's start: the budget's too
    say = (lambda msg: None) if args.quiet else (lambda msg: print(f"[{time.monotonic() - t0:5.1f} s] {msg}",
                                                                    file=sys.stderr, flush=True))
    if args.ids is not None and len(args.ids) != len(args.start):
        raise ValueError(f"{len(args.ids)} --id given for {len(args.start)} --start")
    frame = _frame(args)
    vehicle = _vehicle_model(args)
    _check_view_margin(args, vehicle)
    plot_format = _check_outputs(args)
    keep_out = _keep_out(args.keep_out, frame)
    params = _params(args, vehicle, keep_out)
    area = mtusp.load_map(args.map, resolution_m=args.resolution, robot_radius_m=args.robot_radius,
                          cell_m=args.cell, keep_out=keep_out,
                          keep_out_margin_m=vehicle.robot_radius_m + vehicle.clearance_m)
    req = request(area, args.start, params, vehicle_ids=args.ids, on_progress=say, started=t0)
    say(f"map {area.name}: {area.height} x {area.width} cells of {area.resolution:g} m, "
        f"{int(area.free.sum())} free")
    if args.seconds and time.monotonic() - t0 >= args.seconds:  # a busy machine: the least plan, said so
        say(f"--seconds {args.seconds:g} was used up before planning began (starting, importing and reading "
            f"the map took {time.monotonic() - t0:.2f} s): planning the least (the first plan, no search)")
    result = run_request(req)
    if keep_out:
        say(f"keep-out: {len(keep_out.zones)} zone(s) from {args.keep_out} planned around")
    _write(args, area, result, frame, plot_format)
    _print_result(args, result)
    return 0 if result.report.ok else 1


def _frame(args):
    """The map frame's place on Earth from ``--origin`` and ``--bearing`` (None without them)."""
    if args.origin is not None and not args.log and not args.keep_out:
        raise ValueError("--origin places the map for --log's GeoJSON layers and a lat/lon --keep-out file; without "
                         "--log or --keep-out it would do nothing (add --log plan.mcap, or drop --origin)")
    if args.bearing is not None and args.origin is None:
        raise ValueError("--bearing turns the map frame placed by --origin; give --origin too, or drop --bearing")
    if args.origin is None:
        return None
    from mission_io.geodesy import parse_origin

    return parse_origin(args.origin, 90.0 if args.bearing is None else args.bearing)


def _check_view_margin(args, vehicle) -> None:
    """The planner's view-margin rule, said in the flags' words."""
    from mtusp.errors import PlanInputError

    if args.sensor_range > 0:  # (a range <= 0 is refused as such by the planner's input check)
        try:
            vehicle.seen_range_m(args.sensor_range)
        except PlanInputError:
            raise PlanInputError(f"--view-margin {vehicle.view_margin_m:g} must be less than --range "
                                 f"{args.sensor_range:g} (nothing of the range would be left to see with)") from None


def _check_outputs(args) -> str | None:
    """The output files checked before planning; the picture's format (None without --plot)."""
    from mtusp.app.outputs import check_distinct, check_target, picture_format

    check_distinct((args.out, "--out"), (args.plot, "--plot"), (args.log, "--log"))
    check_target(args.out, "--out")
    plot_format = None
    if args.plot:
        plot_format = picture_format(args.plot, "--plot")
        check_target(args.plot, "--plot")
    if args.log:
        check_target(args.log, "--log")
    return plot_format


def _params(args, vehicle, keep_out):
    """The plan's parameters from the flags (:class:`mtusp.params.PlanParams`)."""
    from mtusp.params import PlanParams

    return PlanParams(sensor_range_m=args.sensor_range, alpha=args.alpha, finish=args.finish,
                      time_limit_s=args.seconds or None, iterations=args.iterations, seed=args.seed,
                      method=args.method, cover=args.cover, vehicle=vehicle, separation_m=args.separation,
                      keep_out=keep_out or None)


def _write(args, area, result, frame, plot_format) -> None:
    """plan.json, and the picture and the log when asked: all or nothing (plan.json is not left without them)."""
    from mtusp.app.outputs import OutputSet

    with OutputSet() as files:
        files.add(Path(args.out), "--out").write_text(_dumps(result.plan.to_json()))
        if args.plot:
            from mtusp.app.plot import save_plan_png

            title = (f"{area.name}: R={result.plan.sensor_range_m:g} m, alpha={args.alpha:g}, makespan "
                     f"{result.plan.makespan_m:.1f} m, {result.report.coverage * 100:.1f}% seen")
            faults = None
            if not result.report.ok:   # where it fails its check, in red with the reason in the key
                from mtusp.faults import plan_faults

                faults = plan_faults(result.area, result.plan, result.report)
                title += " - PLAN INVALID"
            save_plan_png(files.add(Path(args.plot), "--plot"), area, result.plan, result.cover, title,
                          fmt=plot_format, faults=faults)
        if args.log:
            _log_plan(files.add(Path(args.log), "--log"), area, result, frame)
        files.commit()


def _print_result(args, result) -> None:
    print(result.summary())
    if not result.report.ok and result.plan.vehicle.steering is Steering.CAR:
        from mtusp.faults import car_blind_spots, car_unseeable

        for spot in car_blind_spots(result.area, result.plan, result.report):
            print(f"  {spot.describe(result.plan.vehicle)}")
        driven = getattr(result.report, "driven", None)
        stuck = bool(getattr(driven, "undrivable", ())) or result.report.coverage < 1.0
        blind = car_unseeable(result.area, result.targets, result.reuse) if stuck else ()
        for spot in blind[:5]:
            print(f"  {spot.describe(result.plan.vehicle)}")
        if len(blind) > 5:
            print(f"  ... and {sum(b.cells for b in blind[5:])} cells more in {len(blind) - 5} places")
    for v in result.plan.vehicles:
        held = [h for h in (v.holds_s or ()) if h > 0]
        timing = f", {v.finish_s:.1f} s" if v.finish_s is not None else ""
        timing += f" ({len(held)} holds, {sum(held):.0f} s)" if held else ""
        print(f"  {v.id}: {len(v.waypoints)} waypoints, {len(v.surveillance)} surveillance points, "
              f"{v.length_m:.1f} m{timing}")
    also = (f" and {args.plot}" if args.plot else "") + (f" and {args.log}" if args.log else "")
    print(f"wrote {Path(args.out)}{also}")


def _keep_out(path, frame):
    """The ``--keep-out`` file in map metres (None without one)."""
    if not path:
        return None
    from mission_io.keepout_file import read_keep_out

    return read_keep_out(path, frame)


def _vehicle_model(args):
    """The vehicle block from the flags; a bad combination is one line naming the flag."""
    from mtusp.errors import PlanInputError
    from mtusp.limits import check_vehicle_limits
    from mtusp.vehicle import rover_model

    given = {"steering": args.steering, "robot_radius_m": args.robot_radius, "turn_radius_m": args.turn_radius,
             "speed_m_s": args.speed, "clearance_m": args.clearance, "view_margin_m": args.view_margin,
             "can_reverse": None if args.can_reverse else False}
    flags = {"robot_radius_m": "--robot-radius", "turn_radius_m": "--turn-radius", "speed_m_s": "--speed",
             "clearance_m": "--clearance", "steering": "--steering", "view_margin_m": "--view-margin"}
    car = args.steering == Steering.CAR
    if not car and not args.can_reverse:
        raise PlanInputError("--no-reverse is for a car; a skid rover turns in place (add --steering car)")
    if not car and args.turn_radius is not None:
        raise PlanInputError("--turn-radius is the car's turning radius; a skid rover turns in place "
                             "(add --steering car, or drop --turn-radius)")
    try:
        model = rover_model(**{k: v for k, v in given.items() if v is not None})
        check_vehicle_limits(model, args.max_speed)
        return model
    except PlanInputError as exc:
        text = str(exc)
        for name, flag in flags.items():
            text = text.replace(name, flag)
        if car and args.turn_radius is None:
            text = "--steering car needs --turn-radius M (the car's minimum turning radius)"
        raise PlanInputError(text) from None


def _dumps(data: dict) -> str:
    """Indented JSON with each [x, y] point on one line."""
    import re

    text = json.dumps(data, indent=1)
    return re.sub(r"\[\s+(-?[\d.eE+-]+),\s+(-?[\d.eE+-]+)\s+\]", r"[\1, \2]", text)


def _log_plan(path: str, area, result, frame) -> None:
    from fleet.mapshapes import cover_boxes, map_shapes
    from mission_io.mcaplog import RunLog

    with RunLog(path, metadata={"map": area.name}) as log:
        if frame is not None:
            log.map(map_shapes(area), cover=cover_boxes(result.cover_rects, area), frame=frame)
        log.plan(result.plan.to_json(), version=1, reason="initial", frame=frame)
