"""The ``mtusp`` command line: one sub-command per capability.

Each sub-command lives in its own module under :mod:`mtusp.app` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` on it. A
module is imported only when the command line is built, and heavy imports
(Zenoh, MAVLink) happen inside the command functions, so ``mtusp --help``
stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import re
import sys

# Sub-command modules, in the order ``mtusp --help`` lists them.
_MODULES = ("plan", "mock_fleet", "mission", "download", "params", "fleet", "status", "log", "operator")


from mtusp.app.errors import CliError  # noqa: E402  (re-exported: sub-commands raise it)


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line naming the problem (``mtusp plan: error: ...``), exit code 2."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # "--start -2.5,-1" is a point with negative coordinates, not an option
        self._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.eE+-]*(,[-\d.eE+]+)+$")

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mtusp",
        description="Minimum-time multi-rover surveillance: plan, upload, fly a fleet, log and replay.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output on stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _MODULES:
        try:
            module = importlib.import_module(f"mtusp.app.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"mtusp.app.{name}":
                continue  # that capability is not built in this checkout
            raise
        module.register(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return " ".join(text.split())


_last_signal: list[int] = []


def _interrupt(signum, frame) -> None:
    _last_signal.append(int(signum))
    raise KeyboardInterrupt(signum)


def interrupted_exit_code() -> int:
    """128 + the signal that interrupted the command (SIGTERM 143, SIGHUP 129; Ctrl-C 130)."""
    import signal

    return 128 + (_last_signal[-1] if _last_signal else int(signal.SIGINT))


def _signal_of(exc: KeyboardInterrupt) -> int:
    """The signal that ended the command: SIGTERM/SIGHUP as mapped, else SIGINT (Ctrl-C)."""
    import signal

    return exc.args[0] if exc.args and isinstance(exc.args[0], int) else int(signal.SIGINT)


def _sigterm_is_ctrl_c() -> None:
    """SIGTERM (systemd, supervisors, CI timeouts) and SIGHUP end a command as Ctrl-C does: cleanly,
    with the files of what happened so far written and every child stopped."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, _interrupt)


def main(argv: list[str] | None = None, *, started: float | None = None) -> int:
    """Run one command line. ``started`` (a ``time.monotonic()`` reading; default now) is when the
    command began: budgets such as ``mtusp plan --seconds`` count from it."""
    import time

    started = time.monotonic() if started is None else started
    parser = build_parser()
    args = parser.parse_args(argv)
    args.started = started
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    _sigterm_is_ctrl_c()
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt as exc:
        summary = getattr(exc, "summary", "")  # what an interrupted command left behind, one line
        print(f"mtusp {args.command}: {summary}" if summary else "mtusp: interrupted", file=sys.stderr)
        return 128 + _signal_of(exc)
    except MemoryError:
        print(f"mtusp {args.command}: error: out of memory: the map (or --cell, or the search) is too large "
              "for this machine; plan on coarser cells (--cell) or a smaller map", file=sys.stderr)
        return 2
    except (CliError, ValueError, OSError, LookupError, RuntimeError, TimeoutError) as exc:
        # Every package's exception tree derives from one of these; the user
        # gets one line naming the problem, never a traceback.
        if args.verbose >= 2:
            raise
        print(f"mtusp {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2


def console_main() -> int:
    """The ``mtusp`` program: :func:`main` with the process's start as the command's start."""
    import gc

    from mtusp.app.clock import process_started

    code = main(started=process_started())
    gc.freeze()  # the command is done: spare the exit a collection of every object (0.15 s after a plan)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(console_main())
