"""``mtusp download``: a vehicle's mission (and its fence and rally points) into a .plan or WPL file."""

from __future__ import annotations

import argparse
import sys

from mtusp.app.linkopts import link_options, signing_key
from mtusp.app.mission import FORMATS


def register(subparsers) -> None:
    _download_parser(subparsers)


class _Once(argparse.Action):
    """An option that may be given once: a second one is an error, not silently the winner."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, self.dest, None) is not None:
            parser.error(f"{option_string} given twice; download reads one vehicle (run it once per vehicle)")
        setattr(namespace, self.dest, values)


def _download_parser(subparsers) -> None:
    """``mtusp download``."""
    p = subparsers.add_parser("download", help="read a vehicle's mission into a .plan or WPL file",
                              description="Download the mission of one vehicle.")
    p.add_argument("--vehicle", required=True, action=_Once, metavar="ID=URL[#SYSID]",
                   help="vehicle id and MAVLink URL (one vehicle; serial links as for upload)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file; .plan is QGC JSON, anything else QGC WPL 110")
    p.add_argument("--format", choices=sorted(FORMATS), default=None, help="override the format the suffix implies")
    link_options(p)
    p.set_defaults(func=cmd_download)


def cmd_download(args) -> int:
    from mission_io.upload_many import open_links, parse_vehicle, resolve_sysid
    from mission_io.protocol import download_mission
    from mission_io.qgc_plan import write_qgc_plan
    from mission_io.wpl import write_wpl

    from mission_io.errors import MissionError, NotReachedError
    from mission_io.link import normalize_url
    from mtusp.app.outputs import check_target

    target = parse_vehicle(args.vehicle)
    target = type(target)(target.vehicle_id, normalize_url(target.url), target.sysid)
    fmt = args.format or ("qgc" if args.out.endswith(".plan") else "wpl")
    check_target(args.out, "--out")
    try:
        links = open_links([target], signing_key(args))
    except NotReachedError as exc:
        print(f"mtusp download: {target.vehicle_id}: not reached: {exc}", file=sys.stderr)
        return 1
    try:
        link = links[target.url]
        sysid = resolve_sysid(link, target, args.heartbeat_timeout, step="download")
        mission = download_mission(link, sysid, timeout_s=args.timeout, retries=args.retries,
                                   vehicle=target.vehicle_id, heartbeat_timeout_s=args.heartbeat_timeout)
        fence, rally = _download_fence(link, sysid, target.vehicle_id, args, mission.flavour)
    except MissionError as exc:
        print(f"mtusp download: {exc}", file=sys.stderr)
        return 1
    finally:
        for link in links.values():
            link.close()
    path = write_qgc_plan(mission, args.out, fence, rally) if fmt == "qgc" else write_wpl(mission, args.out)
    print(f"{target.vehicle_id} (system {sysid}): {len(mission.items)} items ({mission.flavour}) -> {path}")
    if fence or rally:
        where = "in its geoFence and rallyPoints" if fmt == "qgc" else "not written (a WPL file holds the mission " \
                                                                       "only; .plan keeps them)"
        print(f"{target.vehicle_id}: fence of {len(fence)} items and {len(rally)} rally point(s) {where}")
    return 0


def _download_fence(link, sysid: int, vehicle: str, args, flavour: str):
    """The vehicle's fence and rally items (ArduPilot; PX4 keeps neither for rovers here: empty)."""
    from mission_io.autopilot import autopilot_for
    from mission_io.fence import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, download_items

    if not autopilot_for(flavour).fence_and_rally:
        return [], []
    kw = dict(vehicle=vehicle, timeout_s=args.timeout, retries=args.retries,
              heartbeat_timeout_s=args.heartbeat_timeout)
    return download_items(link, sysid, MISSION_TYPE_FENCE, **kw), download_items(link, sysid, MISSION_TYPE_RALLY, **kw)
