"""The MAVLink options of every command that talks to a vehicle (upload, download, params restore)."""

from __future__ import annotations

import argparse

from mtusp.app.argtypes import positive

__all__ = ["link_options", "signing_key"]


def _count(text: str) -> int:
    """A whole number >= 0 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be 0 or more")
    return value


_seconds = positive("seconds")


def link_options(p: argparse.ArgumentParser) -> None:
    """The MAVLink options every command that talks to a vehicle has."""
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key: 32 bytes, 64 hex digits, or a passphrase (SHA-256)")
    p.add_argument("--timeout", type=_seconds, default=1.0, metavar="S",
                   help="seconds without progress before a protocol step is resent (default 1)")
    p.add_argument("--retries", type=_count, default=5, metavar="N",
                   help="resends per step before giving up (default 5)")
    p.add_argument("--heartbeat-timeout", type=_seconds, default=5.0, metavar="S",
                   help="seconds to wait for a vehicle's first heartbeat (default 5)")


def signing_key(args) -> bytes | None:
    """The ``--signing-key`` read (None: not given)."""
    if not args.signing_key:
        return None
    from mission_io.signing import load_signing_key

    return load_signing_key(args.signing_key)
