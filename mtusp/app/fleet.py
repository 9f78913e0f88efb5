"""``mtusp demo``, ``mtusp run`` and ``mtusp bridge``: the fleet over Zenoh."""

from __future__ import annotations

import argparse
import sys
import time

from fleet.variants import Outcome
from mtusp.app.errors import CliError
from mtusp.app.liveweb import LiveWeb, add_web_arguments
from mtusp.app.livefox import LiveFoxglove, add_foxglove_arguments


def register(sub) -> None:
    _register_demo(sub)
    _register_run(sub)
    _register_bridge(sub)


def _register_demo(sub) -> None:
    d = sub.add_parser("demo", help="the whole job: mock rovers, plan, drive, a dropout, replan, finish",
                       description="Plan a bundled map for N mock rovers, upload, drive at a time scale, "
                                   "kill one rover part way, replan for the survivors, finish; writes a "
                                   "summary, a PNG and the MCAP log to --out-dir.")
    d.add_argument("--map", default="random-32-32-10", help="bundled map name (default random-32-32-10)")
    d.add_argument("--count", type=int, default=3, metavar="N", help="number of rovers (default 3)")
    d.add_argument("--range", "--sensor-range", dest="sensor_range", type=float, default=8.0, metavar="R",
                   help="sensor range in metres, as mtusp plan --range (default 8)")
    d.add_argument("--alpha", type=float, default=1.0, metavar="A", help="makespan/total trade-off (default 1)")
    d.add_argument("--speed", type=float, default=2.0, metavar="M_S", help="rover speed, m/s (default 2)")
    d.add_argument("--time-scale", type=float, default=5.0, metavar="K",
                   help="simulated seconds per wall second (default 5)")
    d.add_argument("--kill", default="auto", metavar="ID",
                   help="rover to drop out (default: ugv2, none with a single rover); 'none' for no dropout")
    d.add_argument("--kill-at", type=float, default=0.33, metavar="FRACTION",
                   help="when, as a fraction of its planned route's time (default 0.33)")
    d.add_argument("--hang", action="store_true", help="SIGSTOP the rover instead of SIGKILL (lease detection)")
    d.add_argument("--contact", dest="contact", action="store_true", default=True,
                   help="the mock rovers collide where their bodies (0.3 m) touch: both stop in HOLD with a "
                        "'Collision' STATUSTEXT (as in mtusp mock-fleet); the default")
    d.add_argument("--no-contact", dest="contact", action="store_false",
                   help="the mock rovers drive through each other (contact is not detected)")
    d.add_argument("--no-live-separation", dest="live_separation", action="store_false",
                   help="the coordinator does not hold rovers that would come too close (a baseline to compare)")
    d.add_argument("--spacing", type=float, default=None, metavar="M",
                   help="park the rovers in a row this far apart (default: a depot, two cells apart)")
    d.add_argument("--seed", type=int, default=1, metavar="S", help="planner seed (default 1)")
    d.add_argument("--seconds", "--plan-seconds", dest="plan_seconds", type=float, default=2.0, metavar="T",
                   help="planner time bound of the first plan, as mtusp plan --seconds (default 2)")
    d.add_argument("--replan-seconds", type=float, default=0.5, metavar="T",
                   help="planner time bound of each replan (default 0.5)")
    d.add_argument("--out-dir", default="demo-out", metavar="DIR", help="where the files go (default ./demo-out)")
    add_web_arguments(d)
    add_foxglove_arguments(d)
    d.set_defaults(func=cmd_demo)


def _register_run(sub) -> None:
    from fleet.zconfig import add_zenoh_arguments

    r = sub.add_parser("run", help="survey with the vehicles of a scenario file (real or mock rovers)",
                       description="Read a scenario TOML (map, origin, planner, vehicles with MAVLink URLs), "
                                   "start a bridge per vehicle with a url, plan, upload, start, replan on "
                                   "dropouts, finish. See fleet/examples/three-mock-rovers.toml.")
    r.add_argument("scenario", help="scenario .toml")
    r.add_argument("--out-dir", default="run-out", metavar="DIR", help="where the files go (default ./run-out)")
    r.add_argument("--no-mcap", action="store_true", help="do not write the MCAP log")
    r.add_argument("--allow-missing", action="store_true",
                   help="a scenario vehicle that never comes up is planned without (the outcome says so); "
                        "without this the run ends incomplete before any rover starts")
    r.add_argument("--restore-params", action="store_true",
                   help="at the end, put back every autopilot parameter the run changed (the params-<vehicle>.json "
                        "records in --out-dir), once the bridges have stopped")
    r.add_argument("--on-end", choices=("hold", "rtl", "disarm"), default="hold",
                   help="what the rovers do when the run ends (finished, aborted, Ctrl-C, or the coordinator gone for "
                        "--on-end-grace): hold where they are (default), RTL, or disarm; done by each rover's bridge")
    from fleet.onend import DEFAULT_GRACE_S

    r.add_argument("--on-end-grace", type=float, default=DEFAULT_GRACE_S, metavar="S",
                   help="how long the bridges started here let their rovers drive on without a coordinator before "
                        f"--on-end acts (default {DEFAULT_GRACE_S:g}): a coordinator restarted within it (--resume) takes "
                        "the run back with no rover stopped")
    r.add_argument("--resume", metavar="RUN.mcap", default=None,
                   help="take back the run whose coordinator crashed or was stopped, from its MCAP log: what was seen, "
                        "the plan each rover holds (not uploaded again), replanning only if needed (a rover lost "
                        "meanwhile, cells its remaining routes miss); a log cut short is read as far as it is whole")
    add_zenoh_arguments(r, "endpoint the coordinator listens on (overrides the scenario's [zenoh] listen)")
    add_web_arguments(r)
    add_foxglove_arguments(r)
    r.set_defaults(func=cmd_run)


def _register_bridge(sub) -> None:
    from fleet.bridge import add_arguments as bridge_arguments

    b = sub.add_parser("bridge", help="run one vehicle bridge (MAVLink <-> Zenoh) by hand",
                       description="Own the MAVLink link to one autopilot, publish its status on "
                                   "mtusp/fleet/<id>/status, hold mtusp/fleet/<id>/alive while its heartbeat "
                                   "is fresh, upload the missions the coordinator assigns.")
    bridge_arguments(b)
    b.set_defaults(func=cmd_bridge)


def _printer(t0: float):
    """Prints each fleet event as one line (:func:`mtusp.app.eventlines.event_line`), stamped with the run's time."""
    from mtusp.app.eventlines import event_line

    def on_event(ev) -> None:
        t = f"[{time.monotonic() - t0:6.2f} s]"
        line = event_line(ev)
        if line is not None:
            print(f"{t} {line}")
        sys.stdout.flush()
    return on_event


def separation_line(report) -> str:
    """The summary's "least body gap" line, measured from the run's MCAP log."""
    least = report.least
    if least is None:
        return "least body gap: - (fewer than two rovers with positions in the log)"
    verdict = (f"separation {report.separation_m:.2f} m kept" if report.kept else
               f"closer than the separation {report.separation_m:.2f} m for "
               f"{sum(p.below_s for p in report.pairs):.1f} s")
    return (f"least body gap: {least.least_gap_m:.2f} m ({least.a}-{least.b} at +{least.least_at_s:.1f} s, "
            f"centres {least.least_distance_m:.2f} m, radius {report.robot_radius_m:.2f} m; {verdict}; "
            f"from the MCAP log)")


def _print_outputs(result, outputs) -> None:
    for line in result.summary_lines():
        print(line)
    if outputs.separation is not None:
        print(separation_line(outputs.separation))
    print(f"files: {outputs.summary_json}, {outputs.plans_json}"
          + (f", {outputs.png}" if outputs.png else "") + (f", {outputs.mcap}" if outputs.mcap else ""))


def cmd_demo(args) -> int:
    from mtusp.app.demo import DemoSettings, choose_victim, demo_endpoint, run_demo

    settings = DemoSettings(map=args.map, count=args.count, sensor_range_m=args.sensor_range, alpha=args.alpha,
                            speed_m_s=args.speed, time_scale=args.time_scale,
                            kill=choose_victim(args.kill, args.count), kill_at=args.kill_at,
                            hang=args.hang, contact=args.contact, live_separation=args.live_separation,
                            spacing_m=args.spacing, seed=args.seed, plan_seconds=args.plan_seconds,
                            replan_seconds=args.replan_seconds, zenoh_listen=demo_endpoint())
    import mtusp

    mtusp.bundled_map(settings.map)  # a bad name fails here, before anything starts
    from mtusp.app.outputs import check_out_dir

    check_out_dir(args.out_dir, "--out-dir")
    t0 = time.monotonic()
    print(f"demo: {settings.count} mock rover{'s' if settings.count != 1 else ''} on {settings.map}, R = {settings.sensor_range_m:g} m, "
          f"time scale {settings.time_scale:g}, out-dir {args.out_dir}")
    watch = "" if settings.zenoh_listen.endswith(":37447") else f" --zenoh-connect {settings.zenoh_listen}"
    print(f"zenoh: coordinator on {settings.zenoh_listen} (live view: mtusp status{watch})")
    web = LiveWeb(args.web, args.web_stay) if args.web is not None else None
    fox = LiveFoxglove(args.foxglove) if args.foxglove is not False else None
    try:
        result, outputs = run_demo(settings, args.out_dir, on_event=_printer(t0), on_survey=_viewers(web, fox))
        _print_outputs(result, outputs)
        if web is not None:
            web.finish()
    finally:
        if fox is not None:
            fox.close()
        if web is not None:
            web.close()
    if result.outcome == Outcome.INTERRUPTED:
        from mtusp.app import interrupted_exit_code

        return interrupted_exit_code()
    return 0 if result.ok else 1


def _viewers(web: LiveWeb | None, fox: LiveFoxglove | None):
    """What attaches the live viewers asked for to a survey (None: none asked for); Foxglove reads the
    web page's live state when both are."""
    if web is None and fox is None:
        return None

    def attach(survey) -> None:
        if web is not None:
            web.attach(survey)
        if fox is not None:
            fox.attach(survey, state=web.live if web is not None else None)
    return attach


def _banner(sc, zenoh, taken: bool) -> str:
    """The run's first line: how many vehicles on which map, where the coordinator listens and connects."""
    from fleet.zconfig import DEFAULT_COORDINATOR_PORT

    n, listen = len(sc.vehicles), zenoh.listen
    return (f"run: {n} vehicle{'s' if n != 1 else ''} on {sc.map}, coordinator listening on {', '.join(listen) or 'nothing'}"
            + (f" ({DEFAULT_COORDINATOR_PORT} is taken: another coordinator on this host?)" if taken else "")
            + (f", routers {', '.join(zenoh.connect)}" if zenoh.connect else "")
            + (f", config {zenoh.config_file}" if zenoh.config_file else "")
            + (f", namespace {zenoh.namespace}" if zenoh.namespace else ""))


def _resumed_line(survey, result) -> str:
    """What a resumed run took back: from which log and plan, what was seen, replanned or not, how fast."""
    ev = survey.resumed
    return (f"resumed: from {ev.log} at plan v{ev.version}: {ev.seen_cells} of the {result.seen_cells} cells seen "
            f"were seen before the restart or by then; "
            + ("the rovers drove their plan on" if not ev.replan else f"replanned ({ev.replan})")
            + f"; fleet taken back in {ev.taken_back_s:.2f} s"
            + (f"; bridges of the first run kept for {', '.join(survey.adopted)}" if survey.adopted else ""))


def _survey_run(survey, web, fox):
    """The survey run with its live viewers attached; None (the reason printed) where the fleet could not
    be reached or no plan may start a rover."""
    from fleet.errors import FleetLost, StartRefused

    try:
        attach = _viewers(web, fox)
        if attach is not None:
            attach(survey)
        return survey.run()
    except FleetLost as exc:  # no vehicle reached: a fault of the fleet, not of the input
        logs = ", ".join(str(p) for p in survey.bridge_logs())
        print(f"mtusp run: {exc}" + (f" (the bridges' logs: {logs})" if logs else ""), file=sys.stderr)
        return None
    except StartRefused as exc:  # a rover where no plan may start it: nobody moved
        print(f"mtusp run: {exc}", file=sys.stderr)
        return None
    finally:
        if fox is not None:
            fox.close()


def cmd_run(args) -> int:
    from mtusp.app.launch import Survey
    from fleet.scenario import load_scenario
    from mission_io.geodesy import GeoFrame

    from mtusp.app.outputs import check_out_dir

    sc = load_scenario(args.scenario)
    check_out_dir(args.out_dir, "--out-dir")
    if not args.on_end_grace > 0:
        raise CliError(f"--on-end-grace {args.on_end_grace:g}: seconds > 0 expected")
    area = sc.load_area()
    resume = _resume_point(args, area)
    frame = GeoFrame(sc.origin_lat_deg, sc.origin_lon_deg, sc.origin_alt_m, sc.bearing_deg)
    from fleet.zconfig import DEFAULT_COORDINATOR_PORT, coordinator_endpoint

    zenoh = sc.zenoh_settings(listen=tuple(args.zenoh_listen), connect=tuple(args.zenoh_connect),
                              config_file=args.zenoh_config, lease_ms=args.zenoh_lease_ms, mode=args.zenoh_mode,
                              namespace=args.namespace, keep_alive=args.zenoh_keep_alive,
                              default_listen=resume.listening if resume and resume.listening else
                              (coordinator_endpoint(),))
    listen = zenoh.listen
    import dataclasses

    config = dataclasses.replace(sc.coordinator_config(), vehicle_model=sc.vehicle_model, keep_params=sc.keep_params,
                                 allow_missing=args.allow_missing)
    t0 = time.monotonic()
    taken = (not args.zenoh_listen and sc.zenoh_listen is None and listen and not (resume and resume.listening)
             and not listen[0].endswith(f":{DEFAULT_COORDINATOR_PORT}"))   # a resume listens where the first run did
    print(_banner(sc, zenoh, taken))
    web = LiveWeb(args.web, args.web_stay) if args.web is not None else None
    fox = LiveFoxglove(args.foxglove) if args.foxglove is not False else None
    with Survey(area, frame, list(sc.vehicles), config, args.out_dir, zenoh=zenoh,
                on_event=_printer(t0), mcap=not args.no_mcap, on_end=args.on_end,
                on_end_grace_s=args.on_end_grace, resume=resume) as survey:
        result = _survey_run(survey, web, fox)
        if result is None:
            if web is not None:
                web.close()
            return 1
        outputs = survey.write_outputs(f"{sc.map}: {result.outcome}")
    _print_outputs(result, outputs)
    if web is not None:
        web.finish()
    if survey.resumed is not None:
        print(_resumed_line(survey, result))
    from mtusp.app.params import recorded_line

    for vid, path in survey.param_records.items():
        print(recorded_line(vid, path))
    restored = _restore_params(survey, sc) if args.restore_params else True
    if result.outcome == Outcome.INTERRUPTED:
        from mtusp.app import interrupted_exit_code

        return interrupted_exit_code()
    return 0 if result.ok and restored else 1


def _resume_point(args, area):
    """``--resume LOG``: the first run as its log leaves it (one line, exit 2, for a log that is not an
    MCAP run log of this scenario's map), announced in one line; None without ``--resume``."""
    if args.resume is None:
        return None
    from fleet.resume import read_resume_point

    point = read_resume_point(args.resume, area)
    print(f"resume: {point.log_path}: plan v{point.latest.version} ({point.latest.reason}) for "
          f"{', '.join(point.latest.plan.vehicle_ids)}, {point.seen_points_m()} logged positions"
          + (f", lost {', '.join(point.lost)}" if point.lost else "")
          + (f"; the first run logged its end ({point.finished})" if point.finished else "")
          + (f"; {point.recovered}" if point.recovered else ""))
    return point


def _restore_params(survey, sc) -> bool:
    """``--restore-params``: the old values of what the run changed, vehicle by vehicle (the bridges
    have stopped, so the link is free); False if one could not be restored."""
    from mission_io.errors import MissionIOError
    from mission_io.paramrecord import ParamRecord
    from mtusp.app.params import restore_line, restore_one

    ok = True
    for vid, path in survey.param_records.items():
        record = ParamRecord.read(path)
        if not record.url:
            print(f"{vid}: parameters not restored: its bridge is not ours (no url in the scenario); "
                  f"mtusp params restore {path} --vehicle {vid}=URL", file=sys.stderr)
            ok = False
            continue
        try:
            sid, done = restore_one(record, record.url, record.sysid, heartbeat_timeout_s=5.0)
            print(restore_line(vid, sid, done))
        except MissionIOError as exc:
            print(f"mtusp run: {vid}: parameters not restored: {exc} (mtusp params restore {path})", file=sys.stderr)
            ok = False
    return ok


def cmd_bridge(args) -> int:
    from fleet.bridge import config_from_args, serve

    serve(config_from_args(args), announce=lambda line: print(line, flush=True))
    return 0
