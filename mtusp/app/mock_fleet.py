"""``mtusp mock-fleet``: start N loopback mock rovers and keep them running until Ctrl-C."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time

# ArduPilot SITL's default location (CMAC, Canberra).
DEFAULT_HOME = (-35.363262, 149.165237)
DEFAULT_BASE_PORT = 20001


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "mock-fleet", help="run loopback mock rovers (MAVLink 2, ArduPilot Rover or PX4) until Ctrl-C",
        description="Start N mock rovers on 127.0.0.1 and print one line per rover with its system id and "
                    "connection URLs. Rover k (k = 1..N) has sysid k and listens on BASE_PORT + k - 1 "
                    "(all on BASE_PORT with --shared-port). A UDP rover replies to whoever sent it something "
                    "last: send it a HEARTBEAT first. Ctrl-C stops them.")
    p.add_argument("--count", type=int, default=1, metavar="N", help="number of rovers (default 1)")
    p.add_argument("--base-port", type=int, default=DEFAULT_BASE_PORT, metavar="P",
                   help=f"port of the first rover (default {DEFAULT_BASE_PORT}); 0: any free ports")
    p.add_argument("--home", default=f"{DEFAULT_HOME[0]},{DEFAULT_HOME[1]}", metavar="LAT,LON",
                   help="home of the first rover in degrees (default ArduPilot SITL's CMAC)")
    p.add_argument("--spacing-m", type=float, default=5.0, metavar="M",
                   help="the other rovers start this many metres apart, eastwards (default 5)")
    p.add_argument("--frame", choices=("car", "skid"), default=None,
                   help="as ArduPilot SITL's MODEL: car (Ackermann, 0.9 m turning radius, WP_SPEED 5, WP_RADIUS 3) "
                        "or skid (turns in place, WP_SPEED 3, WP_RADIUS 3); default: skid steering at --speed "
                        "with --acceptance-radius-m")
    p.add_argument("--speed", type=float, default=None, metavar="M/S",
                   help="driving speed, WP_SPEED (default 2, or the --frame's)")
    p.add_argument("--time-scale", type=float, default=1.0, metavar="K",
                   help="simulated seconds per wall-clock second (default 1)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key: 32 raw bytes, 64 hex digits, or a passphrase (SHA-256)")
    p.add_argument("--flavour", choices=("ardupilot", "px4"), default="ardupilot")
    p.add_argument("--tcp", action="store_true", help="TCP servers instead of UDP")
    p.add_argument("--serial", action="store_true",
                   help="each rover on a serial line of its own: a pseudo-terminal whose device (/dev/pts/N, 57600 "
                        "baud) is printed as its url, as a telemetry radio or USB cable would be")
    p.add_argument("--shared-port", action="store_true", help="all rovers on one port, in one process")
    p.add_argument("--sysid-base", type=int, default=1, metavar="ID", help="system id of the first rover")
    p.add_argument("--acceptance-radius-m", type=float, default=None, metavar="M",
                   help="WP_RADIUS (default 1, or the --frame's)")
    p.add_argument("--battery-s", type=float, default=3600.0, metavar="S",
                   help="simulated seconds of driving until the battery is empty (default 3600)")
    p.add_argument("--drain-fast-at", type=float, default=None, metavar="S",
                   help="a battery fault: from S wall seconds after start the battery drains 10 x as fast")
    p.add_argument("--loss", type=float, default=0.0, metavar="P", help="message loss probability, each way")
    p.add_argument("--latency-ms", type=float, default=0.0, metavar="MS", help="one-way latency")
    p.add_argument("--drop-at-s", type=float, default=None, metavar="S",
                   help="all rovers fall silent this many wall-clock seconds after start")
    p.add_argument("--upload-commit", choices=("atomic", "in_place"), default=None,
                   help="in_place (ArduPilot's storage, its default): an unfinished upload leaves new and old "
                        "items mixed; atomic (PX4's default): it keeps the old mission")
    p.add_argument("--upload-item-ms", type=float, default=20.0, metavar="MS",
                   help="milliseconds between an item arriving and the next request (default 20, as SITL)")
    p.add_argument("--ekf-ready-s", type=float, default=0.0, metavar="S",
                   help="seconds until GPS fix and EKF position (default 0; ArduPilot SITL takes 10-40 s)")
    p.add_argument("--robot-radius", default="0.3", metavar="M[,M...]",
                   help="body radius of every rover, or one per rover comma-separated (default 0.3): two rovers "
                        "whose bodies touch collide: both stop in HOLD and say \"Collision with system N ...\" "
                        "(STATUSTEXT, CRITICAL) until disarmed")
    p.add_argument("--no-contact", action="store_true",
                   help="the rovers drive through each other (no collisions)")
    p.add_argument("--log-level", default="WARNING", metavar="LEVEL", help="log level of the rover processes (stderr)")
    p.set_defaults(func=run)


def _parse_home(text: str) -> tuple[float, float]:
    try:
        lat_s, lon_s = text.split(",")
        lat, lon = float(lat_s), float(lon_s)
    except ValueError:
        raise ValueError(f"--home {text!r}: expected LAT,LON in degrees") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(f"--home {text!r}: latitude must be in -90..90 and longitude in -180..180")
    return lat, lon


def _parse_radii(text: str, count: int) -> list[float]:
    try:
        radii = [float(part) for part in text.split(",")]
    except ValueError:
        raise ValueError(f"--robot-radius {text!r}: expected metres, one value or one per rover") from None
    if len(radii) == 1:
        radii *= count
    if len(radii) != count:
        raise ValueError(f"--robot-radius {text!r}: {len(radii)} values for {count} rovers (give one, or one per rover)")
    if not all(math.isfinite(r) and r > 0 for r in radii):
        raise ValueError(f"--robot-radius {text!r}: every radius must be a number > 0")
    return radii


def run(args: argparse.Namespace) -> int:
    from fleet.mock import MockFleet, RoverSpec, load_signing_key

    if args.count < 1:
        raise ValueError(f"--count {args.count}: need at least one rover")
    if not 1 <= args.sysid_base <= 251 - args.count:
        raise ValueError(f"--sysid-base {args.sysid_base}: sysids must stay within 1..250")
    if args.base_port != 0 and not 1024 <= args.base_port <= 65535 - args.count:
        raise ValueError(f"--base-port {args.base_port}: must be in 1024..{65535 - args.count} (or 0)")
    lat, lon = _parse_home(args.home)
    radii = _parse_radii(args.robot_radius, args.count)
    key = load_signing_key(args.signing_key) if args.signing_key else None
    specs = []
    for i in range(args.count):
        east_m = i * args.spacing_m
        lon_i = lon + math.degrees(east_m / (6378137.0 * max(math.cos(math.radians(lat)), 0.01)))
        specs.append(RoverSpec(
            sysid=args.sysid_base + i, home_lat_deg=lat, home_lon_deg=lon_i, flavour=args.flavour,
            speed_m_s=args.speed if args.speed is not None or args.frame else 2.0, time_scale=args.time_scale,
            acceptance_radius_m=(args.acceptance_radius_m if args.acceptance_radius_m is not None or args.frame
                                 else 1.0), frame=args.frame,
            battery_s=args.battery_s, drain_fast_at_s=args.drain_fast_at, loss=args.loss, latency_ms=args.latency_ms, drop_at_s=args.drop_at_s,
            upload_commit=args.upload_commit, upload_item_interval_ms=args.upload_item_ms,
            ekf_ready_s=args.ekf_ready_s, loss_seed=i, robot_radius_m=radii[i]))
    transport = "serial" if args.serial else ("tcp" if args.tcp else "udp")
    fleet = MockFleet.spawn(specs, transport=transport, shared_port=args.shared_port,
                            signing_key=key, base_port=args.base_port or None, log_level=args.log_level,
                            contact=not args.no_contact)
    previous = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    try:
        for r in fleet.rovers:
            print(f"ugv{r.sysid} sysid={r.sysid} url={r.url} mavsdk_url={r.mavsdk_url} pid={r.pid}", flush=True)
        contact = "drive through each other" if args.no_contact else "collide where their bodies touch"
        print(f"{len(fleet.rovers)} mock rover(s) running ({args.flavour}; they {contact}); Ctrl-C stops them",
              file=sys.stderr)
        while any(r.alive() for r in fleet.rovers):
            time.sleep(0.5)
        print("mtusp mock-fleet: every rover process has exited", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
        fleet.close()
