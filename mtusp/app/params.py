"""``mtusp params restore``: put back the parameter values a record says the product changed."""

from __future__ import annotations

import sys
from pathlib import Path

from mtusp.app.errors import CliError


def register(subparsers) -> None:
    from mtusp.app.linkopts import link_options

    p = subparsers.add_parser("params", help="the autopilot parameters the product changed: restore them",
                              description="Work with the params-<vehicle>.json records that upload and run write.")
    sub = p.add_subparsers(dest="params_command", metavar="ACTION", required=True)
    r = sub.add_parser("restore", help="set every recorded parameter back to its old value (read back)",
                       description="Set each parameter of a params-<vehicle>.json record back to the value it had "
                                   "before the product first changed it, each read back. Exit 1 if the vehicle "
                                   "cannot be reached or refuses a value.")
    r.add_argument("record", nargs="+", metavar="FILE", help="params-<vehicle>.json written by upload or run")
    r.add_argument("--vehicle", action="append", default=[], metavar="ID=URL[#SYSID]",
                   help="where the vehicle is now, if not at the URL the record names")
    link_options(r)
    r.set_defaults(func=cmd_restore)


def restore_one(record, url: str, sysid: int | None, *, signing_key=None, timeout_s: float = 1.0,
                retries: int = 3, heartbeat_timeout_s: float = 5.0) -> tuple[int, list]:
    """Restore ``record`` on the vehicle at ``url``; (its system id, the changes made). Raises the
    errors of :mod:`mission_io` (not reached, no heartbeat, a value refused)."""
    from mission_io.link import MavLink, normalize_url
    from mission_io.paramrecord import restore_params
    from mission_io.params import VehicleParams
    from mission_io.upload_many import VehicleTarget, resolve_sysid

    target = VehicleTarget(record.vehicle, normalize_url(url), sysid)
    with MavLink(target.url, signing_key=signing_key) as link:
        sid = resolve_sysid(link, target, heartbeat_timeout_s, step="params restore")
        link.wait_heartbeat(sid, heartbeat_timeout_s)
        params = VehicleParams(link, sid, vehicle=record.vehicle, timeout_s=min(timeout_s, 0.5),
                               retries=retries, heartbeat_timeout_s=heartbeat_timeout_s)
        return sid, restore_params(params, record)


def recorded_line(vehicle: str, path) -> str:
    """Where the record of what ``upload`` or ``run`` changed on ``vehicle`` went, and how to undo it."""
    return f"{vehicle}: parameters changed are recorded in {path} (mtusp params restore {path})"


def restore_line(vehicle: str, sysid: int, done: list) -> str:
    if not done:
        return f"{vehicle} (system {sysid}): every recorded parameter already has its old value"
    return f"{vehicle} (system {sysid}): restored " + ", ".join(f"{c.name} {c.old:g} -> {c.new:g}" for c in done)


def cmd_restore(args) -> int:
    from mission_io.errors import MissionIOError
    from mission_io.paramrecord import ParamRecord
    from mission_io.upload_many import parse_vehicle
    from mtusp.app.linkopts import signing_key

    records = [ParamRecord.read(Path(f)) for f in args.record]
    given = {t.vehicle_id: t for t in (parse_vehicle(v) for v in args.vehicle)}
    unknown = sorted(set(given) - {r.vehicle for r in records})
    if unknown:
        raise CliError(f"--vehicle {', '.join(unknown)}: no record given for it "
                       f"(the records are for {', '.join(r.vehicle for r in records)})")
    failed = []
    for record in records:
        t = given.get(record.vehicle)
        url, sysid = (t.url, t.sysid if t.sysid is not None else record.sysid) if t else (record.url, record.sysid)
        if not url:
            raise CliError(f"the record of {record.vehicle} names no URL: give --vehicle {record.vehicle}=URL")
        try:
            sid, done = restore_one(record, url, sysid, signing_key=signing_key(args), timeout_s=args.timeout,
                                    retries=args.retries, heartbeat_timeout_s=args.heartbeat_timeout)
        except MissionIOError as exc:
            print(f"mtusp params restore: {record.vehicle}: {exc}", file=sys.stderr)
            failed.append(record.vehicle)
            continue
        print(restore_line(record.vehicle, sid, done))
    if failed:
        print(f"mtusp params restore: not restored: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
