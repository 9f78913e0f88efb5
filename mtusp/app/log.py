"""``mtusp log info|export|recover|replan|separation|grid`` and ``mtusp replay``: reading, repairing and replaying run logs."""

from __future__ import annotations

import argparse
import math
import sys


def register(subparsers) -> None:
    _register_log(subparsers)
    _register_replay(subparsers)


def _register_log(subparsers) -> None:
    """``mtusp log info|export|recover|replan|separation|grid``."""
    p = subparsers.add_parser("log", help="inspect, export or recover an MCAP run log",
                              description="Inspect, export or recover an MCAP run log.")
    sub = p.add_subparsers(dest="log_command", metavar="SUBCOMMAND")

    info = sub.add_parser("info", help="topics, counts, duration, vehicles, plans, events")
    info.add_argument("log", metavar="LOG.mcap")
    info.add_argument("--events", type=int, default=20, metavar="N",
                      help="list at most N events (default 20; 0 lists only their counts)")
    info.set_defaults(func=_info)

    export = sub.add_parser("export", help="one or more topics as CSV or JSON Lines (flattened fields)")
    export.add_argument("log", metavar="LOG.mcap")
    export.add_argument("--topic", action="append", required=True, metavar="TOPIC",
                        help="topic or glob (/fleet/*/status); repeat for several")
    export.add_argument("--format", choices=("csv", "json"), default="csv",
                        help="csv (default) or json: JSON Lines, one flattened object per message")
    export.add_argument("--out", metavar="FILE", help="write here instead of standard output")
    export.set_defaults(func=_export)

    recover = sub.add_parser("recover", help="rewrite a killed run's log (no footer) as a readable file")
    recover.add_argument("broken", metavar="BROKEN.mcap")
    recover.add_argument("fixed", metavar="FIXED.mcap")
    recover.set_defaults(func=_recover)

    replan = sub.add_parser("replan", help="plan every logged plan again from its logged inputs and compare",
                            description="Plan each logged plan again from the inputs the coordinator logged "
                                        "(/map/grid, /plan/request: survivors, starts, unseen cells, seed, the "
                                        "iterations it ran) and say whether the same plan comes out.")
    replan.add_argument("log", metavar="LOG.mcap")
    replan.add_argument("--version", type=int, action="append", default=None, metavar="N",
                        help="only plan version N (repeatable)")
    replan.set_defaults(func=_replan)

    _register_separation(sub)
    _register_grid(sub)

    from mtusp.app.logplay import register_play

    register_play(sub)

    p.set_defaults(func=lambda args: _usage(p))


def _register_separation(sub) -> None:
    """``mtusp log separation``."""
    sep = sub.add_parser("separation", help="how close the rovers came to each other, from the log alone",
                         description="Every /fleet/<v>/fix in local metres, interpolated at 10 Hz: per pair of "
                                     "rovers the least centre distance and when, the least gap between their "
                                     "bodies, the time closer than the separation and in how many episodes. The "
                                     "separation and robot radius are the logged plan's (else 0.3 m each). Exit 0 "
                                     "for a readable log either way; the verdict line says whether it was kept.")
    sep.add_argument("log", metavar="RUN.mcap")
    sep.add_argument("--robot-radius", type=float, default=None, metavar="R",
                     help="body radius of every rover in metres (default: the plan's, else 0.3)")
    sep.add_argument("--separation", type=float, default=None, metavar="M",
                     help="least gap between bodies in metres (default: the plan's separation_m, else 0.3)")
    sep.add_argument("--json", action="store_true", help="print the report as one JSON object")
    sep.set_defaults(func=_separation)


def _register_grid(sub) -> None:
    """``mtusp log grid``."""
    grid = sub.add_parser("grid", help="the seen cells (or the map grid) at a time of the run, as a PNG",
                          description="The /seen grid (foxglove.Grid: seen, still to see, not to see) as it stood "
                                      "SECONDS into the run (the last one logged by then), as a PNG, north up.")
    grid.add_argument("log", metavar="RUN.mcap")
    grid.add_argument("--at", type=float, default=None, metavar="SECONDS",
                      help="seconds after the log's first message (default: the end of the run)")
    grid.add_argument("--png", required=True, metavar="OUT.png", help="the PNG to write")
    grid.add_argument("--topic", default="/seen", choices=("/seen", "/map/occupancy"),
                      help="the grid layer (default /seen)")
    grid.add_argument("--scale", type=int, default=4, metavar="PX", help="pixels per cell (default 4)")
    grid.set_defaults(func=_grid)


def _register_replay(subparsers) -> None:
    """``mtusp replay``."""
    r = subparsers.add_parser("replay", help="publish a run log's status, events and plans on Zenoh",
                              description="Publish the recorded status, events and plans on Zenoh "
                                          "with their original timing, scaled by --speed.")
    r.add_argument("log", metavar="LOG.mcap")
    r.add_argument("--speed", type=float, default=1.0, metavar="K",
                   help="recorded seconds per wall second (default 1; inf: as fast as possible)")
    r.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="MCAP topics or globs (default: /fleet/*/status /events /plan; "
                        "/mavlink/* adds the raw frames)")
    r.add_argument("--liveliness", action="store_true",
                   help="also hold each rover's liveliness token mtusp/fleet/<v>/alive as its bridge did")
    r.add_argument("--answer-missions", action="store_true",
                   help="also accept mission assignments for the recorded rovers (run a coordinator against the log)")
    r.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    r.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on (repeatable)")
    r.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config file")
    r.add_argument("--namespace", default=None, metavar="NS",
                   help="Zenoh namespace to publish under (the recorded fleet's, e.g. site-a)")
    r.add_argument("--wait", type=float, default=0.5, metavar="S",
                   help="seconds to wait after opening the session before publishing (default 0.5)")
    r.set_defaults(func=_replay)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _info(args) -> int:
    from mission_io.mcaplog import log_info
    from mission_io.mcaplog.reader import utc_text

    info = log_info(args.log)
    print(f"log       {info.path}  (profile {info.profile!r}, {info.chunk_count} chunks)")
    if info.message_count:
        print(f"time      {utc_text(info.start_ns)} .. {utc_text(info.end_ns)} UTC  ({info.duration_s:.3f} s)")
    print(f"messages  {info.message_count}")
    print(f"vehicles  {', '.join(info.vehicles) or '-'}")
    print("topics")
    width = max((len(t.topic) for t in info.topics), default=0)
    for t in info.topics:
        print(f"  {t.topic:<{width}}  {t.message_count:>8}  {t.schema_name}")
    print(f"plans     {len(info.plans)}")
    for p in info.plans:
        span = f"  makespan {p.makespan:.1f}" if isinstance(p.makespan, (int, float)) else ""
        print(f"  v{p.version}  +{(p.log_time_ns - info.start_ns) / 1e9:8.3f} s  {p.reason}  "
              f"[{', '.join(p.vehicles)}]{span}")
    counts = info.event_counts()
    print(f"events    {len(info.events)}" + (f"  ({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))})"
                                             if counts else ""))
    for e in info.events[: max(0, args.events)]:
        fields = " ".join(f"{k}={v}" for k, v in e.fields.items())
        print(f"  +{(e.log_time_ns - info.start_ns) / 1e9:8.3f} s  {e.kind}  {fields}")
    if len(info.events) > args.events > 0:
        print(f"  ... {len(info.events) - args.events} more")
    return 0


def _export(args) -> int:
    from mission_io.mcaplog import export_topic

    if args.out:
        from pathlib import Path

        from mtusp.app.outputs import OutputSet

        with OutputSet() as files:  # all or nothing: no half-written export on a bad log
            with open(files.add(Path(args.out), "--out"), "w", newline="", encoding="utf-8") as out:
                n = export_topic(args.log, args.topic, args.format, out)
            files.commit()
        print(f"wrote {n} rows to {args.out}", file=sys.stderr)
    else:
        _to_stdout(lambda: export_topic(args.log, args.topic, args.format, sys.stdout))
    return 0


def _to_stdout(write) -> None:
    """``write()`` to standard output; a reader that stops early (``| head``) has what it wanted."""
    try:
        write()
        sys.stdout.flush()
    except BrokenPipeError:
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _replan(args) -> int:
    from fleet.reproduce import reproduce

    results = reproduce(args.log, args.version)
    for r in results:
        verdict = "identical" if r.identical else f"DIFFERENT ({r.difference})"
        print(f"plan v{r.version} ({r.reason}): planned again from the log: {verdict}; "
              f"makespan logged {r.logged_makespan:.1f} m, again {r.replanned_makespan:.1f} m")
    same = sum(r.identical for r in results)
    print(f"{same} of {len(results)} plans reproduced")
    return 0 if same == len(results) else 1


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' if n != 1 else ''}"


def separation_lines(report) -> list[str]:
    """The printed report of :func:`mission_io.mcaplog.measure_separation`; the last line is the verdict."""
    lines = [f"separation in {report.path}: {len(report.vehicles)} rovers, {report.rate_hz:g} Hz over "
             f"{report.span_s:.1f} s; robot radius {report.robot_radius_m:.2f} m ({report.robot_radius_source}), "
             f"separation {report.separation_m:.2f} m ({report.separation_source}); fixes up to "
             f"{report.max_step_m:.2f} m apart"]
    for p in report.pairs:
        lines.append(f"  {p.a}-{p.b}: least centre distance {p.least_distance_m:.2f} m at +{p.least_at_s:.1f} s "
                     f"(body gap {p.least_gap_m:.2f} m); closer than the separation {p.below_s:.1f} s "
                     f"in {_count(p.episodes, 'episode')}")
    least = report.least
    if least is None:
        lines.append("verdict: nothing to compare (fewer than two rovers with positions in the log)")
        return lines
    lines.append(f"least body gap: {least.least_gap_m:.2f} m ({least.a}-{least.b} at +{least.least_at_s:.1f} s)")
    if report.kept:
        lines.append(f"verdict: separation kept: least body gap {least.least_gap_m:.2f} m >= "
                     f"{report.separation_m:.2f} m")
    else:
        bad = [p for p in report.pairs if p.below_s > 0]
        lines.append(f"verdict: SEPARATION NOT KEPT: {_count(len(bad), 'pair')} closer than "
                     f"{report.separation_m:.2f} m, least body gap {least.least_gap_m:.2f} m "
                     f"({sum(p.below_s for p in bad):.1f} s in {_count(sum(p.episodes for p in bad), 'episode')})")
    return lines


def _grid(args) -> int:
    from pathlib import Path

    from mission_io.mcaplog.gridimage import grid_at, write_png
    from mtusp.app.outputs import OutputSet

    g = grid_at(args.log, args.at, args.topic)
    with OutputSet() as files:
        write_png(g, files.add(Path(args.png), "--png"), args.scale)
        files.commit()
    h, w = g.cells.shape
    counts = ", ".join(f"{v}: {n}" for v, n in sorted(g.counts().items()))
    print(f"wrote {args.png}: {args.topic} at +{g.offset_s:.3f} s, {w} x {h} cells (value: cells {counts})")
    return 0


def _separation(args) -> int:
    import json

    from mission_io.mcaplog import measure_separation

    report = measure_separation(args.log, robot_radius_m=args.robot_radius, separation_m=args.separation)
    text = json.dumps(report.to_json()) if args.json else "\n".join(separation_lines(report))
    _to_stdout(lambda: print(text))
    return 0


def _recover(args) -> int:
    from mission_io.mcaplog import recover

    from mtusp.app.outputs import check_distinct, check_target

    check_distinct((args.broken, "the broken log"), (args.fixed, "the fixed log"))
    check_target(args.fixed, "the fixed log")
    r = recover(args.broken, args.fixed)
    state = "was complete" if r.complete else f"stopped at: {r.stop_reason}; {r.dropped_bytes} bytes dropped"
    print(f"recovered {r.messages} messages in {r.chunks} chunks on {r.channels} channels "
          f"into {args.fixed} ({state})")
    return 0


def _peers(session) -> str:
    """"connected to router a1b2c3d4@tcp/...", or "" when the session reached nobody."""
    from fleet.connectivity import describe

    p = describe(session)
    names = [f"router {r}" for r in p.routers] + [f"peer {x}" for x in p.peers]
    return f"connected to {', '.join(names)}" if names else ""


def _replay(args) -> int:
    import threading
    import time

    from fleet.replay import replay
    from fleet.zconfig import ZenohSettings, open_session

    if not (args.speed > 0) or math.isnan(args.speed):
        raise ValueError(f"--speed {args.speed} not understood: a number > 0 expected (inf: no waiting)")
    settings = ZenohSettings(listen=tuple(args.zenoh_listen), connect=tuple(args.zenoh_connect),
                             config_file=args.zenoh_config, namespace=args.namespace)
    session = open_session(settings)
    stop = threading.Event()
    try:
        time.sleep(max(0.0, args.wait))
        try:
            result = replay(args.log, session, speed=args.speed, topics=args.topics, stop=stop,
                            liveliness=args.liveliness, answer_missions=args.answer_missions)
        except KeyboardInterrupt:
            stop.set()
            raise
        peers = _peers(session)
    finally:
        session.close()
    keys = ", ".join(f"{k} {v}" for k, v in sorted(result.per_key.items()))
    if result.messages and not result.heard_keys:
        where = ", ".join(args.zenoh_connect or args.zenoh_listen) or "this machine's Zenoh peers"
        print(f"mtusp replay: nobody received the {result.messages} messages: no subscriber to any of "
              f"{', '.join(sorted(result.per_key))} ({peers or 'no Zenoh peer or router was connected'}, "
              f"at {where})", file=sys.stderr)
        return 1
    print(f"replayed {result.messages} messages ({result.log_span_s:.3f} s recorded) in {result.wall_s:.3f} s: {keys}")
    if result.unheard_keys:
        print(f"(no subscriber for {', '.join(result.unheard_keys)})")
    return 0
