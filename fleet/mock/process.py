"""One rover process: a link, the rovers behind it, and one asyncio loop.

The loop sleeps until the earliest deadline any rover reported (next stream
message, upload re-request) or until a message arrives, so idle rovers cost
almost nothing. Signals: SIGTERM/SIGINT stop cleanly; SIGUSR1 drops every rover
(output stops, input ignored, simulation frozen), SIGUSR2 brings them back.
When ready, one JSON line goes to stdout: ``{"ready": true, "port": P, "pid": ..., "sysids": [...]}``
(on a serial line also ``"serial": PATH``, the device clients open: the pty's other end).
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import signal
import sys
import time

from fleet.mock import commands
from fleet.mock.collision import ContactWatch
from fleet.mock.errors import MockSpecError
from fleet.mock.link import Link, Sink, configure_signing, mavlink
from fleet.mock.spec import RoverSpec
from fleet.mock.vehicle import Rover
from fleet.mock.world import World

log = logging.getLogger(__name__)


class _RoverSink(Sink):
    """Per-rover output that a drop silences without touching the other rovers on the port."""

    def __init__(self, link: Link) -> None:
        super().__init__(link)
        self.dropped = False

    def write(self, buf: bytes) -> None:
        if not self.dropped:
            self.link.send(buf)


class RoverGroup:
    """The rovers sharing one port (usually one), served by the running asyncio loop.

    Build it inside a running loop (its events belong to that loop).
    """

    def __init__(self, specs: list[RoverSpec], *, transport: str, host: str, port: int,
                 signing_key: bytes | None, serial_device: str | None = None, baud: int = 57600,
                 world: str | None = None) -> None:
        if not specs:
            raise MockSpecError("a rover process needs at least one RoverSpec")
        sysids = [s.sysid for s in specs]
        if len(set(sysids)) != len(sysids):
            raise MockSpecError(f"sysids on one port must differ, got {sysids}")
        first = specs[0]
        for s in specs[1:]:
            if (s.loss, s.latency_ms) != (first.loss, first.latency_ms):
                raise MockSpecError("rovers sharing a port must share loss and latency_ms")
        self.link = Link(transport=transport, host=host, port=port, on_message=self._on_message,
                         loss=first.loss, loss_seed=first.loss_seed, latency_ms=first.latency_ms,
                         signing_key=signing_key, serial_device=serial_device, baud=baud)
        self.start_s = time.monotonic()
        self.rovers: dict[int, Rover] = {}
        self.sinks: dict[int, _RoverSink] = {}
        for spec in specs:
            sink = _RoverSink(self.link)
            mav = mavlink.MAVLink(sink, spec.sysid, 1)
            configure_signing(mav, signing_key, link_id=0)
            self.sinks[spec.sysid] = sink
            self.rovers[spec.sysid] = Rover(spec, mav, start_s=self.start_s)
        self.world = None if world is None else World(world)   # the floor shared with other processes
        for sysid, rover in self.rovers.items():
            if self.world is not None:
                rover.contact = ContactWatch(self.world, sysid, rover.spec.robot_radius_m)
        self._drop_fired: set[int] = set()
        self.parent_pid: int | None = None   # stop when the parent process is gone (rover processes)
        self._bound = asyncio.Event()
        self._wake = asyncio.Event()
        self._stop = asyncio.Event()

    # ---------------------------------------------------------------- routing
    def _on_message(self, msg) -> None:
        if msg.get_srcSystem() in self.rovers:
            return  # our own output coming back (or a GCS using a rover's id)
        target = getattr(msg, "target_system", 0)
        component = getattr(msg, "target_component", 0)
        if component not in (0, 1):
            return
        now = time.monotonic()
        for sysid, rover in self.rovers.items():
            if target not in (0, sysid) or self.sinks[sysid].dropped:
                continue
            try:
                rover.step(now)
                commands.handle(rover, msg, now)
                rover.flush_texts()
            except Exception:  # a bad message must not kill the vehicle
                log.exception("sysid %d: error handling %s", sysid, msg.get_type())
        self._wake.set()

    # ------------------------------------------------------------------ faults
    def drop(self, sysids=None) -> None:
        for sysid in sysids or self.rovers:
            self.sinks[sysid].dropped = True
        log.warning("dropped %s", sorted(sysids or self.rovers))

    def undrop(self) -> None:
        for sysid, sink in self.sinks.items():
            sink.dropped = False
            self.rovers[sysid].resync(time.monotonic())
        self._wake.set()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()

    # -------------------------------------------------------------------- loop
    async def started(self, timeout_s: float = 10.0) -> int:
        """The bound port, once :meth:`run` (in another task) listens."""
        await asyncio.wait_for(self._bound.wait(), timeout_s)
        return self.link.port

    async def run(self, ready_stream=None, handle_signals: bool = False) -> None:
        """Serve until :meth:`stop`. In-process use: ``asyncio.create_task(group.run())``,
        then ``await group.started()`` for the port. ``handle_signals``: SIGTERM/SIGINT stop,
        SIGUSR1/SIGUSR2 drop/undrop (what the rover process does)."""
        port = await self.link.start()
        self._bound.set()
        loop = asyncio.get_running_loop()
        for sig, handler in ((signal.SIGTERM, self.stop), (signal.SIGINT, self.stop),
                             (signal.SIGUSR1, self.drop), (signal.SIGUSR2, self.undrop)):
            if not handle_signals:
                break
            try:
                loop.add_signal_handler(sig, handler)
            except (NotImplementedError, RuntimeError):  # pragma: no cover - non-main thread
                pass
        if ready_stream is not None:
            line = {"ready": True, "port": port, "pid": os.getpid(), "sysids": sorted(self.rovers)}
            if self.link.serial_path is not None:
                line["serial"] = self.link.serial_path
            ready_stream.write(json.dumps(line) + "\n")
            ready_stream.flush()
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                next_s = now + 1.0
                for sysid, rover in self.rovers.items():
                    sink = self.sinks[sysid]
                    drop_at = rover.spec.drop_at_s
                    if drop_at is not None and sysid not in self._drop_fired and now - self.start_s >= drop_at:
                        self._drop_fired.add(sysid)
                        self.drop([sysid])
                    if sink.dropped:
                        continue
                    try:
                        next_s = min(next_s, rover.service(now))
                    except Exception:  # a simulation bug must not silence the rover for good
                        log.exception("sysid %d: error in the simulation step", sysid)
                        next_s = min(next_s, now + 0.2)
                if self.parent_pid is not None and os.getppid() != self.parent_pid:
                    log.warning("parent process %d is gone: stopping", self.parent_pid)
                    break
                self._wake.clear()
                timeout = max(next_s - time.monotonic(), 0.0)
                try:
                    await asyncio.wait_for(self._wake.wait(), timeout)
                except asyncio.TimeoutError:
                    pass
        finally:
            self.link.close()
            if self.world is not None:
                for rover in self.rovers.values():
                    rover.contact.leave()
                self.world.close()
            if handle_signals:
                for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1, signal.SIGUSR2):
                    loop.remove_signal_handler(sig)


def main(specs: list[RoverSpec], *, transport: str, host: str, port: int, signing_key: bytes | None,
         watch_parent: bool = True, serial_device: str | None = None, baud: int = 57600,
         world: str | None = None) -> int:
    """Serve until a signal stops it or (``watch_parent``) the parent process goes away, so no
    rover outlives a crashed test. (Not PR_SET_PDEATHSIG: that fires when the *thread* that
    started the process ends.)"""
    group = RoverGroup(specs, transport=transport, host=host, port=port, signing_key=signing_key,
                       serial_device=serial_device, baud=baud, world=world)
    if watch_parent:
        group.parent_pid = os.getppid()
    try:
        asyncio.run(group.run(sys.stdout, handle_signals=True))
    except (OSError, ValueError) as exc:  # a busy or forbidden port, a bad device: one line, not a traceback
        ids = ", ".join(str(s.sysid) for s in specs)
        where = f"serial {serial_device}" if serial_device is not None else f"{transport} {host}:{port}"
        print(f"mock rover (system {ids}): cannot listen on {where}: {getattr(exc, 'strerror', None) or exc}",
              file=sys.stderr, flush=True)
        return 2
    return 0
