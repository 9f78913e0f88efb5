"""``mtusp export``, ``mtusp upload``: plans become missions on rovers (``mtusp download``: :mod:`mtusp.app.download`)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import sys
import threading
from pathlib import Path

from mission_io.flavour import DEFAULT_FLAVOUR, Flavour
from mtusp.app.argtypes import positive
from mtusp.app.errors import CliError
from mtusp.app.fencing import add_fence_option, fence_step
from mtusp.app.linkopts import link_options, signing_key

FORMATS = {"qgc": ".plan", "wpl": ".waypoints"}


def register(subparsers) -> None:
    _export_parser(subparsers)
    _upload_parser(subparsers)


def _conversion_options(p: argparse.ArgumentParser, flavour_default: str) -> None:
    """The options that turn a plan into missions (export and upload)."""
    p.add_argument("plan", help="plan JSON written by `mtusp plan`")
    p.add_argument("--origin", required=True, metavar="LAT,LON[,ALT]",
                   help="WGS84 position of the map origin, and its altitude in m above mean sea level (AMSL, as QGC and MAVLink home)")
    p.add_argument("--bearing", type=float, default=90.0, metavar="DEG",
                   help="compass bearing of the map's x axis (default 90: east)")
    names = [f.value for f in Flavour]
    p.add_argument("--flavour", choices=names + ["auto"] if flavour_default == "auto" else names,
                   default=flavour_default,
                   help=f"autopilot: ArduPilot puts home at seq 0, PX4 does not (default {flavour_default})")
    p.add_argument("--speed", type=float, default=None, metavar="M_S",
                   help="ground speed set by a DO_CHANGE_SPEED before the first waypoint (export: default "
                        "the speed the plan was made for, its vehicle block's speed_m_s)")
    p.add_argument("--max-speed", type=positive("m/s"), default=None, metavar="M_S",
                   help="the highest speed (--speed, or the plan's) accepted (default 10 m/s, mtusp/limits.py)")
    p.add_argument("--dwell", type=float, default=0.0, metavar="S",
                   help="hold time at each surveillance waypoint for the sensor (default 0)")
    p.add_argument("--force", action="store_true",
                   help="use a plan that failed its own check (verification.ok false)")


def _export_parser(subparsers) -> None:
    """``mtusp export``."""
    p = subparsers.add_parser("export", help="write each vehicle's mission as a QGC .plan or WPL 110 file",
                              description="Convert a plan to one mission file per vehicle.")
    _conversion_options(p, DEFAULT_FLAVOUR.value)
    p.add_argument("--format", choices=sorted(FORMATS), required=True,
                   help="qgc: QGroundControl .plan (JSON); wpl: QGC WPL 110 text (.waypoints)")
    p.add_argument("--out-dir", required=True, metavar="DIR", help="directory for <vehicle>.plan|.waypoints")
    p.set_defaults(func=cmd_export)


def _upload_parser(subparsers) -> None:
    """``mtusp upload``."""
    p = subparsers.add_parser("upload", help="upload each vehicle's mission over MAVLink 2, verify, optionally start",
                              description="Upload, read back and compare each vehicle's mission, all vehicles "
                                          "at once. Exit 1 if any vehicle did not take its mission.")
    _conversion_options(p, "auto")
    p.add_argument("--vehicle", action="append", required=True, metavar="ID=URL[#SYSID]",
                   help="a plan vehicle and its MAVLink URL (udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, or a serial "
                        "link: /dev/ttyUSB0, serial:/dev/ttyUSB0:57600, serial:///dev/ttyUSB0:57600; 57600 baud "
                        "unless given); "
                        "repeat per vehicle; #SYSID when several share a URL")
    link_options(p)
    p.add_argument("--no-verify", action="store_true", help="do not read the mission back")
    p.add_argument("--start", action="store_true", help="then arm, set AUTO and start the mission")
    p.add_argument("--keep-params", action="store_true",
                   help="leave the autopilot's navigation parameters (speed, waypoint radius, pivot turns) as "
                        "they are; warn where they differ from what the plan's vehicle block needs")
    p.add_argument("--only", type=lambda t: [v.strip() for v in t.split(",") if v.strip()], default=None,
                   metavar="ID[,ID...]",
                   help="upload only these plan vehicles (each with its --vehicle), knowingly leaving the plan's "
                        "others without a rover; without it a plan vehicle with no --vehicle is refused")
    p.add_argument("--params-dir", metavar="DIR", default=None,
                   help="where params-<vehicle>.json records the parameters the upload changes, with their old "
                        "values, for `mtusp params restore` (default: the plan's directory)")
    p.add_argument("--map", metavar="MAP", default=None,
                   help="the plan's map (as given to `mtusp plan`): a rover outside it or on an obstacle is "
                        "refused; needed by --approach")
    p.add_argument("--resolution", type=positive("metres"), default=None, metavar="M",
                   help="with --map: its cell size, as given to `mtusp plan`")
    p.add_argument("--cell", type=positive("metres"), default=None, metavar="M",
                   help="with --map: the planning cell, as given to `mtusp plan`")
    p.add_argument("--approach", action="store_true",
                   help="a rover farther from its start than the tolerance gets an approach leg from where it "
                        "stands, planned through the map's free space, in front of its mission (needs --map)")
    add_fence_option(p)
    p.add_argument("--start-tolerance", type=positive("metres"), default=None, metavar="M",
                   help="how far from its plan's start a rover may stand (default: max(2 x the waypoint "
                        "radius, the GPS error its fix reports))")
    p.set_defaults(func=cmd_upload)


def _missions(args, plan, frame, speed_m_s: float | None = None):
    """Each vehicle's mission of ``plan`` (:func:`_plan_and_frame`); ``speed_m_s`` (else ``--speed``)
    becomes a DO_CHANGE_SPEED item."""
    from mission_io.convert import plan_to_missions

    import dataclasses as dc

    from mtusp.limits import check_vehicle_limits

    check_vehicle_limits(plan.vehicle, args.max_speed, speed_name="the plan's speed_m_s")
    if args.speed is not None and args.speed > 0:  # (not > 0: refused by the conversion, naming it)
        check_vehicle_limits(dc.replace(plan.vehicle, speed_m_s=args.speed), args.max_speed, speed_name="--speed")
    flavour = DEFAULT_FLAVOUR if args.flavour == "auto" else Flavour(args.flavour)
    speed = args.speed if args.speed is not None else speed_m_s
    return plan_to_missions(plan, frame, flavour, speed_m_s=speed, dwell_s=args.dwell)


def _plan_speed(plan_path: str) -> float | None:
    """The speed the plan was made for (its vehicle block's ``speed_m_s``), None for a plan without one."""
    try:
        block = json.loads(Path(plan_path).read_text()).get("vehicle")
    except (OSError, ValueError, AttributeError):
        return None  # _missions reads the plan again and names what is wrong with it
    speed = block.get("speed_m_s") if isinstance(block, dict) else None
    return float(speed) if isinstance(speed, (int, float)) and not isinstance(speed, bool) else None


def _plan_and_frame(args):
    """The typed plan (checked) and its GeoFrame."""
    from mission_io.errors import MissionFileError
    from mission_io.geodesy import parse_origin
    from mtusp.document import Plan, PlanDocumentError

    try:
        plan = json.loads(Path(args.plan).read_text())
    except OSError as exc:
        raise MissionFileError(f"cannot read plan {args.plan}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"plan {args.plan} is not JSON ({exc.msg} at line {exc.lineno})") from None
    try:
        plan = Plan.from_json(plan)
    except PlanDocumentError as exc:
        raise MissionFileError(f"plan {args.plan}: {exc}") from None
    if plan.verification is not None and not plan.verification.ok and not getattr(args, "force", False):
        raise MissionFileError(f"plan {args.plan} failed its own check when it was made (verification.ok is "
                               "false: see its verification block); a rover would drive it into obstacles or miss "
                               "cells. Plan again, or --force to use it anyway")
    return plan, parse_origin(args.origin, args.bearing)


def cmd_export(args) -> int:
    from mission_io.errors import MissionFileError
    from mission_io.qgc_plan import write_qgc_plan
    from mission_io.wpl import write_wpl

    from mtusp.app.outputs import check_out_dir

    out = check_out_dir(args.out_dir, "--out-dir")
    missions = _missions(args, *_plan_and_frame(args), _plan_speed(args.plan))  # the speed the plan was made for
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MissionFileError(f"cannot create {out}: {exc.strerror}") from None
    writer = write_qgc_plan if args.format == "qgc" else write_wpl
    for vid, mission in missions.items():
        path = writer(mission, out / f"{vid}{FORMATS[args.format]}")
        print(f"{vid}: {len(mission.items)} items ({mission.nav_count} waypoints, {mission.flavour}) -> {path}")
    return 0


def cmd_upload(args) -> int:
    from mission_io.upload_many import parse_vehicle, upload_fleet

    if args.approach and not args.map:
        raise CliError("--approach plans the approach on the plan's map: give --map MAP")
    if (args.resolution or args.cell) and not args.map:
        raise CliError("--resolution and --cell describe the plan's map: give --map MAP")
    plan, frame = _plan_and_frame(args)
    missions = _missions(args, plan, frame)
    nav = _nav_inputs(plan)
    fence = fence_step(args, plan, frame, args.timeout, args.retries, args.heartbeat_timeout)
    targets = [parse_vehicle(v) for v in args.vehicle]
    skipped = _uncovered(args, missions, targets)
    progress, on_done = _reporters()

    from mission_io.errors import UploadInterrupted

    from mission_io.cancel import Cancel

    params_dir = _params_dir(args)
    guard = _start_guard(args, nav, plan, frame)
    cancel = Cancel()
    try:
        with _signals_cancel(cancel):
            outcomes = upload_fleet(missions, targets, signing_key=signing_key(args), timeout_s=args.timeout,
                                    retries=args.retries, verify=not args.no_verify, start=args.start,
                                    match_flavour=args.flavour == "auto", heartbeat_timeout_s=args.heartbeat_timeout,
                                    progress=progress, on_done=on_done, keep_params=args.keep_params,
                                    preflight=guard, fence=fence, cancel=cancel, **nav)
    except UploadInterrupted as exc:  # what was changed before the signal is recorded all the same
        _record_params(exc.outcomes, targets, params_dir, fence)
        raise
    for line in _record_params(outcomes, targets, params_dir, fence):
        print(line)
    if skipped:
        print(f"not uploaded (--only {','.join(args.only)}): {', '.join(skipped)}")
    failed = [v for v, o in outcomes.items() if not o.ok]
    if failed:
        print(f"mtusp upload: {len(failed)} of {len(outcomes)} vehicle(s) did not take their mission: "
              f"{', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _reporters():
    """(progress, on_done) for :func:`mission_io.upload_many.upload_fleet`: each vehicle's upload in
    quarters, then what was done on it (one line each, from any thread)."""
    out_lock = threading.Lock()
    shown: dict[str, int] = {}

    def progress(vid: str, step: str, done: int, total: int) -> None:
        quarter = 4 * done // total
        if step == "upload" and quarter > shown.get(vid, 0):
            shown[vid] = quarter
            with out_lock:
                print(f"{vid}: upload {done}/{total}", flush=True)

    def on_done(o) -> None:
        with out_lock:
            if o.preflight:
                print(o.preflight, flush=True)
            if o.nav is not None:
                print(o.nav.summary(), flush=True)
            if o.fence:
                print(o.fence, flush=True)
            if o.ok:
                r = o.result
                print(f"{o.vehicle_id} (system {o.sysid}): {r.items} items uploaded"
                      f"{', verified' if r.verified else ''}{', started' if o.started else ''}"
                      f" in {r.duration_ns / 1e6:.1f} ms ({r.resends} resends)", flush=True)
                if o.held and not o.started:
                    print(f"{o.vehicle_id}: was driving in AUTO, now holds (HOLD); --start drives the new mission "
                          "from item 1", flush=True)
            else:
                print(f"mtusp upload: {o.error}", file=sys.stderr, flush=True)

    return progress, on_done


@contextlib.contextmanager
def _signals_cancel(cancel):
    """While the upload runs, Ctrl-C, SIGTERM and SIGHUP cancel it (every vehicle is then left with no
    partial mission, and the upload raises UploadInterrupted) instead of raising KeyboardInterrupt
    into the middle of it; a second signal only asks again."""
    import signal

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    before = {s: signal.getsignal(s) for s in sigs}
    for s in sigs:
        signal.signal(s, lambda signum, frame: cancel.cancel(signum=signum))
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)


def _uncovered(args, missions: dict, targets) -> list[str]:
    """The plan's vehicles left without a rover: refused (their share would go unseen) unless
    ``--only`` names exactly the vehicles uploaded, each with its ``--vehicle``."""
    from mission_io.link import normalize_url

    for t in targets:  # a bad URL, or a vehicle the plan lacks, is named first (as the upload would)
        normalize_url(t.url)
    given = [t.vehicle_id for t in targets]
    if any(v not in missions for v in given):
        return []  # upload_fleet names them
    left = [v for v in missions if v not in given]
    if args.only is None:
        if left:
            raise CliError(f"the plan's {', '.join(left)} {'has' if len(left) == 1 else 'have'} no --vehicle: "
                           "their share of the area would never be seen; give each a --vehicle, or --only "
                           f"{','.join(v for v in missions if v in given)} to upload only those")
        return []
    only = list(dict.fromkeys(args.only))
    if not only:
        raise CliError("--only names no vehicle: give ID[,ID...]")
    unknown = [v for v in only if v not in missions]
    if unknown:
        raise CliError(f"--only {', '.join(unknown)}: not in the plan (it has {', '.join(missions)})")
    if sorted(only) != sorted(given):
        raise CliError(f"--only names {', '.join(only)} but --vehicle gives {', '.join(given)}: name the same vehicles")
    return left


def _params_dir(args) -> Path:
    """Where the parameter records go: ``--params-dir``, else beside the plan; checked before any work."""
    from mtusp.app.outputs import check_target

    directory = Path(args.params_dir) if args.params_dir else Path(args.plan).resolve().parent
    if not directory.is_dir():
        raise CliError(f"--params-dir {directory} is not a directory")
    check_target(str(directory / "params-x.json"), "--params-dir")
    return directory


def _record_params(outcomes: dict, targets, directory: Path, fence=None) -> list[str]:
    """``params-<vehicle>.json`` (:mod:`mission_io.paramrecord`) for every vehicle whose parameters the
    upload changed (its navigation settings, and its fence's: ``fence``, the fence step); the lines
    that say where."""
    from mission_io.paramrecord import ParamRecord, merge_changes, record_path
    from mtusp.app.params import recorded_line

    urls = {t.vehicle_id: t.url for t in targets}
    lines = []
    for vid, o in outcomes.items():
        changed = tuple(getattr(o.nav, "changed", ()) if o.nav is not None else ())
        changed += tuple(fence.changes.get(vid, ())) if fence is not None else ()
        if not changed:
            continue
        path = record_path(directory, vid)
        flavour = o.nav.flavour if o.nav is not None else ""
        record = (ParamRecord.read(path) if path.exists()
                  else ParamRecord(vid, o.sysid, urls.get(vid, ""), flavour))
        record = dataclasses.replace(record, sysid=o.sysid, url=urls.get(vid, record.url))
        upload = {"ok": o.ok, "items": getattr(o.result, "items", 0), "started": o.started,
                  "error": str(o.error) if o.error else None,
                  "vehicle_limits": dict(o.nav.limits) if o.nav is not None else {}}
        merge_changes(record, changed, upload=upload).write(path)
        lines.append(recorded_line(vid, path))
    return lines


def _start_guard(args, nav: dict, plan, frame):
    """The check of each rover's position against its plan's start (:mod:`mtusp.app.interlocks`)."""
    from mission_io.navsettings import waypoint_radius_m
    from mtusp.app.interlocks import StartGuard

    radii = {v.id: waypoint_radius_m(nav["nav_model"], nav["min_leg_m"].get(v.id)) for v in plan.vehicles}
    return StartGuard(plan, frame, radii, area=_plan_map(args, plan), tolerance_m=args.start_tolerance,
                      require=args.start, approach=args.approach, speed_m_s=args.speed, dwell_s=args.dwell,
                      timeout_s=args.heartbeat_timeout)


def _plan_map(args, plan):
    """``--map`` loaded as the plan was made on it (robot radius, cell), checked against the plan's grid."""
    if not args.map:
        return None
    from mtusp.maps import load_map

    area = load_map(args.map, resolution_m=args.resolution, robot_radius_m=plan.vehicle.robot_radius_m,
                    cell_m=args.cell, keep_out=plan.keep_out,
                    keep_out_margin_m=plan.vehicle.robot_radius_m + plan.vehicle.clearance_m)
    grid = plan.stats.grid if plan.stats is not None else None
    if grid is not None and tuple(grid) != tuple(area.shape):
        raise CliError(f"--map {args.map} is {area.shape[0]} x {area.shape[1]} cells as loaded, the plan was made "
                       f"on {grid[0]} x {grid[1]}: not the plan's map, or give the plan's --resolution / --cell")
    return area


def _nav_inputs(plan) -> dict:
    """The typed plan's vehicle block and each vehicle's shortest leg, for the navigation settings."""
    from mission_io.navsettings import shortest_leg_m

    legs = {v.id: shortest_leg_m(v.waypoints) for v in plan.vehicles}
    return {"nav_model": plan.vehicle, "min_leg_m": {k: d for k, d in legs.items() if d is not None}}
