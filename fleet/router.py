"""A Zenoh router as a process of its own: ``python -m fleet.router --listen tcp/0.0.0.0:7447``.

Where no ``zenohd`` binary is installed, this runs the router from the Python package (a
session in router mode, :func:`fleet.zconfig.start_router`). It prints one line when it is
up (``router <zid> listening on <endpoints>``) and runs until SIGTERM/SIGINT. Two routers
are linked by giving one ``--connect`` to the other. ``--config`` takes a Zenoh JSON5 file
(TLS certificates, user/password dictionary ...); ``--listen``/``--connect`` override its
endpoints.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading


class RouterProcess:
    """``python -m fleet.router`` as a child process that can be killed and started again on
    the same endpoints (a router restart). :meth:`start` returns once the router is up."""

    def __init__(self, listen: tuple[str, ...], *, connect: tuple[str, ...] = (), config_file: str | None = None,
                 ready_timeout_s: float = 20.0) -> None:
        self.listen = tuple(listen)
        self.connect = tuple(connect)
        self.config_file = config_file
        self.ready_timeout_s = ready_timeout_s
        self.popen = None
        self.line = ""

    def start(self) -> "RouterProcess":
        import subprocess

        from fleet.childenv import child_env

        argv = [sys.executable, "-m", "fleet.router"]
        for e in self.listen:
            argv += ["--listen", e]
        for e in self.connect:
            argv += ["--connect", e]
        if self.config_file:
            argv += ["--config", str(self.config_file)]
        self.popen = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                      stdin=subprocess.DEVNULL, env=child_env())
        result: list[str] = []
        reader = threading.Thread(target=lambda: result.append(self.popen.stdout.readline()), daemon=True)
        reader.start()
        reader.join(self.ready_timeout_s)
        if not result or not result[0].startswith("router "):
            err = ""
            if result:  # its stdout ended without the ready line: it is exiting; its error follows once it has
                try:
                    self.popen.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    pass
            if self.popen.poll() is not None:
                err = self.popen.stderr.read().strip()
            self.kill()
            raise RuntimeError(f"router on {', '.join(self.listen)} did not come up: {err or 'no ready line'}")
        self.line = result[0].strip()
        return self

    @property
    def pid(self) -> int | None:
        return self.popen.pid if self.popen is not None else None

    def kill(self) -> None:
        """SIGKILL (a crash or a power cut of the router's machine) and reap it."""
        if self.popen is not None and self.popen.poll() is None:
            self.popen.kill()
        if self.popen is not None:
            self.popen.wait(timeout=10)
            for stream in (self.popen.stdout, self.popen.stderr):
                stream.close()

    def restart(self) -> "RouterProcess":
        self.kill()
        return self.start()

    def __enter__(self) -> "RouterProcess":
        return self.start() if self.popen is None else self

    def __exit__(self, *exc) -> None:
        self.kill()


def main(argv: list[str] | None = None) -> int:
    from fleet.errors import FleetError
    from fleet.zconfig import ZenohSettings, effective, open_session

    p = argparse.ArgumentParser(prog="python -m fleet.router", description="A Zenoh router (no zenohd needed).")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on (repeatable; default tcp/0.0.0.0:7447 without --config)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="another router to link with (repeatable)")
    p.add_argument("--config", metavar="FILE.json5", help="a Zenoh config file (TLS, user/password ...)")
    args = p.parse_args(argv)
    listen = tuple(args.listen) or (() if args.config else ("tcp/0.0.0.0:7447",))
    settings = ZenohSettings(listen=listen, connect=tuple(args.connect), config_file=args.config, mode="router")
    try:
        session = open_session(settings)
    except (FleetError, ValueError) as exc:
        print(f"fleet.router: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, lambda *_: stop.set())
    eff = effective(settings)
    print(f"router {session.zid()} listening on {', '.join(eff.listen) or '-'}"
          + (f", linked to {', '.join(eff.connect)}" if eff.connect else ""), flush=True)
    try:
        while not stop.wait(0.5):
            pass
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
