"""The vehicle bridge process: ``python -m fleet.bridge`` (and ``mtusp bridge``), its flags, and the
names of the bridge (:mod:`fleet.vehiclebridge`, :mod:`fleet.bridgeconfig`, :mod:`fleet.mavframe`)
where their users import them."""

from __future__ import annotations

import logging
import threading
import time

from fleet.bridgeconfig import BridgeConfig
from fleet.bridgemissions import NOT_STARTED, STEP_RETRIES, waypoint_map
from fleet.onend import DEFAULT_GRACE_S
from fleet.mavframe import MAVLINK_HEADER, pack_mavlink, unpack_mavlink
from fleet.vehiclebridge import HEARTBEAT_SPAN, VehicleBridge
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour

__all__ = ["BridgeConfig", "VehicleBridge", "waypoint_map", "pack_mavlink", "unpack_mavlink", "MAVLINK_HEADER",
           "STEP_RETRIES", "HEARTBEAT_SPAN", "NOT_STARTED", "add_arguments", "config_from_args", "command_line",
           "serve", "main"]

log = logging.getLogger(__name__)


def add_arguments(parser) -> None:
    """The bridge's command-line flags (``python -m fleet.bridge`` and ``mtusp bridge``)."""
    from fleet.zconfig import add_zenoh_arguments

    parser.add_argument("--vehicle", required=True, metavar="ID", help="vehicle id, e.g. ugv1")
    parser.add_argument("--url", required=True,
                        help="MAVLink URL: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial link "
                             "(/dev/ttyUSB0, serial:/dev/ttyUSB0:57600, serial:///dev/ttyUSB0:57600)")
    parser.add_argument("--sysid", type=int, default=1, metavar="ID", help="the autopilot's MAVLink system id (default 1)")
    parser.add_argument("--origin", required=True, metavar="LAT,LON[,ALT]", help="WGS84 of the map origin")
    parser.add_argument("--bearing", type=float, default=90.0, metavar="DEG",
                        help="compass bearing of the map x axis (default 90)")
    parser.add_argument("--flavour", default=DEFAULT_FLAVOUR.value, choices=[f.value for f in Flavour])
    parser.add_argument("--status-hz", type=float, default=5.0, metavar="HZ", help="status rate (default 5)")
    parser.add_argument("--heartbeat-timeout", type=float, default=1.5, metavar="S",
                        help="heartbeat older than this counts as lost (default 1.5)")
    parser.add_argument("--upload-timeout", type=float, default=0.5, metavar="S",
                        help="timeout of one mission-protocol step, resent up to 8 times (default 0.5)")
    parser.add_argument("--no-forward-mavlink", action="store_true",
                        help="do not forward raw frames for the log")
    parser.add_argument("--vehicle-model", metavar="JSON", default=None,
                        help="the plans' vehicle block as JSON (steering, robot_radius_m, clearance_m, turn_radius_m, "
                             "speed_m_s): the rover's navigation parameters are set before each upload, for the vehicle model "
                             "the assignment carries (this one when it carries none)")
    parser.add_argument("--keep-params", action="store_true",
                        help="with --vehicle-model: change no parameter, warn where they differ")
    parser.add_argument("--on-end", choices=("hold", "rtl", "disarm"), default="hold",
                        help="what the rover does when its run ends (finished, aborted, Ctrl-C, the coordinator gone "
                             "for --on-end-grace): hold where it is (default), RTL, or disarm")
    parser.add_argument("--on-end-grace", type=float, default=DEFAULT_GRACE_S, metavar="S",
                        help="how long the coordinator may be gone before the run counts as ended (default "
                             f"{DEFAULT_GRACE_S:g}; a coordinator back within it, mtusp run --resume, takes the run back)")
    parser.add_argument("--whole-missions", action="store_true",
                        help="upload every mission whole before the start (default: a long mission of an "
                             "ArduPilot rover, skid or car, starts on its first items and the rest follows while it drives)")
    add_zenoh_arguments(parser)


def config_from_args(args) -> BridgeConfig:
    from fleet.zconfig import settings_from_args
    from mission_io.geodesy import parse_origin

    frame = parse_origin(args.origin, args.bearing)
    return BridgeConfig(vehicle=args.vehicle, url=args.url, sysid=args.sysid, origin_lat_deg=frame.lat_deg,
                        origin_lon_deg=frame.lon_deg, origin_alt_m=frame.alt_m, bearing_deg=frame.bearing_deg,
                        flavour=args.flavour, status_hz=args.status_hz,
                        heartbeat_timeout_s=args.heartbeat_timeout, upload_timeout_s=args.upload_timeout,
                        forward_mavlink=not args.no_forward_mavlink, zenoh=settings_from_args(args),
                        vehicle_model=_vehicle_model_arg(args.vehicle_model), keep_params=args.keep_params,
                        first_window=not args.whole_missions, on_end=args.on_end, on_end_grace_s=args.on_end_grace)


def _vehicle_model_arg(text: str | None):
    if text is None:
        return None
    import json

    from mission_io.navsettings import model_from_plan

    try:
        return model_from_plan({"vehicle": json.loads(text)})
    except json.JSONDecodeError as exc:
        raise ValueError(f"--vehicle-model is not JSON ({exc.msg})") from None


def command_line(cfg: BridgeConfig) -> list[str]:
    """The flags that start a bridge process for ``cfg`` (the inverse of :func:`config_from_args`)."""
    args = ["--vehicle", cfg.vehicle, "--url", cfg.url, "--sysid", str(cfg.sysid),
            f"--origin={cfg.origin_lat_deg!r},{cfg.origin_lon_deg!r},{cfg.origin_alt_m!r}",  # "=": a negative latitude is not an option
            "--bearing", repr(cfg.bearing_deg), "--flavour", cfg.flavour,
            "--status-hz", repr(cfg.status_hz), "--heartbeat-timeout", repr(cfg.heartbeat_timeout_s),
            "--upload-timeout", repr(cfg.upload_timeout_s)]
    if not cfg.forward_mavlink:
        args.append("--no-forward-mavlink")
    if cfg.vehicle_model is not None:
        import json

        args += ["--vehicle-model", json.dumps(cfg.vehicle_model.to_json(), separators=(",", ":"))]
    if not cfg.first_window:
        args.append("--whole-missions")
    if cfg.keep_params:
        args.append("--keep-params")
    if cfg.on_end != "hold" or cfg.on_end_grace_s != DEFAULT_GRACE_S:
        args += ["--on-end", cfg.on_end, "--on-end-grace", repr(cfg.on_end_grace_s)]
    return args + cfg.zenoh.to_args()


def serve(cfg: BridgeConfig, announce=lambda line: None, exit_with_parent: bool = False) -> None:
    """Run one bridge until SIGTERM/SIGINT; ``announce`` gets one line when it is up and when it stops.

    With ``exit_with_parent`` the bridge also stops when the process that started it is gone,
    whatever ended it (SIGKILL and the OOM killer included): at once when its rover holds no mission,
    else once the run has ended for it (:meth:`fleet.onend.EndWatch.run_over`: a coordinator back
    within ``on_end_grace_s``, ``mtusp run --resume``, takes it back; none is the coordinator gone,
    the ``on_end`` action): a bridge never outlives its run.
    """
    import os
    import signal

    bridge = VehicleBridge(cfg)
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, lambda *_: bridge.stop())
    if exit_with_parent:
        parent = os.getppid()

        def watch_parent() -> None:
            while os.getppid() == parent:
                time.sleep(0.25)
            bridge.parent_gone()

        threading.Thread(target=watch_parent, name="parent-watch", daemon=True).start()
    ready = threading.Event()
    threading.Thread(target=lambda: ready.wait() and announce(f"bridge {cfg.vehicle} up ({cfg.url})"),
                     daemon=True).start()
    bridge.run(ready)
    announce(f"bridge {cfg.vehicle} stopped")


def main(argv: list[str] | None = None) -> int:
    """``python -m fleet.bridge``: one vehicle bridge; bad input is one line and exit 2."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="python -m fleet.bridge",
                                     description="One vehicle bridge: MAVLink to one autopilot <-> Zenoh.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output on stderr")
    parser.add_argument("--exit-with-parent", action="store_true",
                        help="stop when the process that started this bridge is gone (used by mtusp run/demo)")
    add_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2),
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        serve(config_from_args(args), announce=lambda line: print(line, flush=True),
              exit_with_parent=args.exit_with_parent)
    except (ValueError, OSError, LookupError, RuntimeError, TimeoutError) as exc:
        print(f"fleet.bridge: error: {' '.join(str(exc).split()) or type(exc).__name__}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
