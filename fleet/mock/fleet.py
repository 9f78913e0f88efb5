"""Starting and stopping mock rovers as subprocesses: :class:`MockFleet`.

Each rover (or each group of rovers sharing a port) is its own
``python -m fleet.mock`` process, so a test can kill, stop or silence one by
PID. :meth:`MockFleet.spawn` returns once every process printed its ready line.
"""

from __future__ import annotations

import json
import logging
import os
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import Sequence

from fleet.mock.spec import KEY_ENV
from fleet.mock.errors import MockSpawnError, MockSpecError
from fleet.mock.spec import RoverSpec
from fleet.mock.world import World

log = logging.getLogger(__name__)

HOST = "127.0.0.1"
READY_TIMEOUT_S = 20.0
SERIAL_BAUD = 57600


@dataclass
class _Process:
    popen: subprocess.Popen
    port: int = 0
    stopped: bool = False
    serial: str | None = None  # the device clients open, on a serial line


@dataclass
class MockRover:
    """Handle on one running mock rover."""

    spec: RoverSpec
    transport: str
    port: int
    _proc: _Process = field(repr=False)

    @property
    def sysid(self) -> int:
        return self.spec.sysid

    @property
    def device(self) -> str | None:
        """The serial device a client opens (a pty's other end); None on UDP and TCP."""
        return self._proc.serial

    @property
    def url(self) -> str:
        """pymavlink connection string (``mavutil.mavlink_connection(url)``; a serial line: the device
        path, opened with ``baud=SERIAL_BAUD``)."""
        if self.transport == "serial":
            return str(self.device)
        return f"udpout:{HOST}:{self.port}" if self.transport == "udp" else f"tcp:{HOST}:{self.port}"

    @property
    def mavsdk_url(self) -> str:
        """MAVSDK 2.x+ connection URL (``Mavsdk.add_any_connection(url)``)."""
        if self.transport == "serial":
            return f"serial://{self.device}:{SERIAL_BAUD}"
        return f"udpout://{HOST}:{self.port}" if self.transport == "udp" else f"tcpout://{HOST}:{self.port}"

    @property
    def pid(self) -> int:
        return self._proc.popen.pid

    def alive(self) -> bool:
        return self._proc.popen.poll() is None

    def kill(self) -> None:
        """Power loss: SIGKILL the process (every rover sharing its port goes too) and reap it."""
        if self.alive():
            self._proc.popen.send_signal(signal.SIGKILL)
        self._proc.popen.wait(timeout=10)

    def hang(self) -> None:
        """SIGSTOP: the process stays alive but the link goes silent."""
        if self.alive():
            self._proc.popen.send_signal(signal.SIGSTOP)
            self._proc.stopped = True

    def resume(self) -> None:
        """SIGCONT after :meth:`hang`."""
        if self.alive():
            self._proc.popen.send_signal(signal.SIGCONT)
            self._proc.stopped = False

    def drop(self) -> None:
        """SIGUSR1: output stops and input is ignored (rovers sharing the port too)."""
        if self.alive():
            self._proc.popen.send_signal(signal.SIGUSR1)

    def undrop(self) -> None:
        """SIGUSR2: come back after :meth:`drop`."""
        if self.alive():
            self._proc.popen.send_signal(signal.SIGUSR2)


class MockFleet:
    """A set of running mock rovers; a context manager that stops them all on exit."""

    def __init__(self, rovers: list[MockRover], processes: list[_Process], world: World | None = None) -> None:
        self.rovers = rovers
        self._processes = processes
        self.world = world
        """The floor the rovers share when spawned with ``contact=True`` (:mod:`fleet.mock.world`)."""

    @classmethod
    def spawn(cls, specs: Sequence[RoverSpec], *, transport: str = "udp", shared_port: bool = False,
              signing_key: bytes | None = None, base_port: int | None = None,
              log_level: str = "WARNING", ready_timeout_s: float = READY_TIMEOUT_S,
              contact: bool = False) -> "MockFleet":
        """Start rovers and wait until all listen.

        ``base_port=None`` lets the OS pick free ports; otherwise rover ``i`` (or the
        shared group) listens on ``base_port + i``. ``signing_key``: 32 bytes. ``transport="serial"``:
        each process opens a pseudo-terminal at ``SERIAL_BAUD`` (``MockRover.device``). ``contact``:
        the rovers share one floor and collide where their bodies (``RoverSpec.robot_radius_m``)
        touch (:mod:`fleet.mock.collision`); without it they drive through each other.
        """
        specs = list(specs)
        if not specs:
            raise MockSpecError("spawn() needs at least one RoverSpec")
        if transport not in ("udp", "tcp", "serial"):
            raise MockSpecError(f"transport={transport!r} must be 'udp', 'tcp' or 'serial'")
        if signing_key is not None and len(signing_key) != 32:
            raise MockSpecError(f"signing_key must be 32 bytes, got {len(signing_key)}")
        sysids = [s.sysid for s in specs]
        if len(set(sysids)) != len(sysids):
            raise MockSpecError(f"sysids must differ, got {sysids}")
        groups = [specs] if shared_port else [[s] for s in specs]
        env = dict(os.environ)
        env.pop(KEY_ENV, None)
        if signing_key is not None:
            env[KEY_ENV] = signing_key.hex()
        processes: list[_Process] = []
        world = World.create() if contact else None
        try:
            for i, group in enumerate(groups):
                port = 0 if base_port is None else base_port + i
                argv = [sys.executable, "-m", "fleet.mock", "--transport", transport, "--host", HOST,
                        "--port", str(port), "--log-level", log_level]
                if transport == "serial":
                    argv += ["--serial", "pty", "--baud", str(SERIAL_BAUD)]
                for spec in group:
                    argv += ["--spec", spec.to_json()]
                if world is not None:
                    argv += ["--world", world.path]
                popen = subprocess.Popen(argv, stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, env=env,
                                         cwd=_repo_root())
                processes.append(_Process(popen))
            _wait_ready(processes, ready_timeout_s)
        except BaseException:
            _stop_all(processes)
            if world is not None:
                world.remove()
            raise
        rovers = [MockRover(spec, transport, proc.port, proc) for group, proc in zip(groups, processes)
                  for spec in group]
        return cls(rovers, processes, world)

    def rover(self, sysid: int) -> MockRover:
        for r in self.rovers:
            if r.sysid == sysid:
                return r
        raise LookupError(f"no mock rover with sysid {sysid}")

    def close(self) -> None:
        """Stop every process (SIGTERM, then SIGKILL after 3 s) and reap it."""
        _stop_all(self._processes)
        if self.world is not None:
            self.world.remove()
            self.world = None

    def __enter__(self) -> "MockFleet":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _repo_root() -> str:
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _wait_ready(processes: list[_Process], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    pending = {p.popen.stdout.fileno(): p for p in processes}
    buffers: dict[int, bytes] = {fd: b"" for fd in pending}
    while pending:
        left = deadline - time.monotonic()
        if left <= 0:
            raise MockSpawnError(f"{len(pending)} rover process(es) not ready after {timeout_s:.0f} s")
        readable, _, _ = select.select(list(pending), [], [], min(left, 0.5))
        for fd in readable:
            chunk = os.read(fd, 4096)
            proc = pending[fd]
            if not chunk:
                code = proc.popen.wait(timeout=5)
                raise MockSpawnError(f"rover process {proc.popen.pid} exited with code {code} before ready"
                                     + (" (its reason is above)" if code == 2 else ""))
            buffers[fd] += chunk
            if b"\n" in buffers[fd]:
                line = buffers[fd].split(b"\n", 1)[0]
                try:
                    info = json.loads(line)
                    proc.port = int(info["port"])
                    proc.serial = info.get("serial")
                except (ValueError, KeyError) as exc:
                    raise MockSpawnError(f"rover process {proc.popen.pid} said {line!r}") from exc
                del pending[fd]
        for fd, proc in list(pending.items()):
            if proc.popen.poll() is not None and fd not in readable:
                raise MockSpawnError(f"rover process {proc.popen.pid} exited with code "
                                     f"{proc.popen.returncode} before ready")


def _stop_all(processes: list[_Process]) -> None:
    for proc in processes:
        if proc.popen.poll() is None:
            try:
                proc.popen.send_signal(signal.SIGCONT)  # a hung process cannot handle SIGTERM
                proc.popen.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + 3.0
    for proc in processes:
        try:
            proc.popen.wait(timeout=max(deadline - time.monotonic(), 0.05))
        except subprocess.TimeoutExpired:
            proc.popen.kill()
            proc.popen.wait(timeout=5)
        if proc.popen.stdout is not None:
            proc.popen.stdout.close()
