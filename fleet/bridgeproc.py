"""A bridge as a child process (``mtusp demo``, ``mtusp run``, the fleet's tests), as
:class:`fleet.router.RouterProcess` is a router and :meth:`fleet.mock.MockFleet.spawn` mock rovers.

Each bridge runs ``python -m fleet.bridge ...`` in its own process, so killing
it (SIGKILL) closes its Zenoh session at once and stopping it (SIGSTOP) lets
the lease run out: real dropouts.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from fleet.bridge import BridgeConfig, command_line
from fleet.childenv import child_env

log = logging.getLogger(__name__)

@dataclass
class BridgeProcess:
    """One running bridge process."""

    config: BridgeConfig
    popen: subprocess.Popen
    log_path: Path | None = None

    @classmethod
    def spawn(cls, config: BridgeConfig, log_path: str | Path | None = None, verbose: bool = False) -> "BridgeProcess":
        cmd = ([sys.executable, "-m", "fleet.bridge", "--exit-with-parent"] + (["-v"] if verbose else [])
               + command_line(config))
        out = open(log_path, "ab") if log_path else subprocess.DEVNULL
        try:
            popen = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                     env=child_env())
        finally:
            if log_path:
                out.close()
        log.info("bridge %s started, pid %d", config.vehicle, popen.pid)
        return cls(config, popen, Path(log_path) if log_path else None)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def kill(self) -> None:
        """SIGKILL: the session closes at once."""
        self._signal(signal.SIGKILL)

    def hang(self) -> None:
        """SIGSTOP: the process freezes; its peers notice when the lease runs out."""
        self._signal(signal.SIGSTOP)

    def resume(self) -> None:
        self._signal(signal.SIGCONT)

    def _signal(self, sig) -> None:
        if self.popen.poll() is None:
            os.kill(self.popen.pid, sig)

    def close(self, timeout_s: float = 3.0) -> None:
        """Stop the process: SIGTERM (after SIGCONT, in case it is stopped), then SIGKILL."""
        if self.popen.poll() is None:
            try:
                os.kill(self.popen.pid, signal.SIGCONT)
                self.popen.terminate()
                self.popen.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(timeout=timeout_s)
            except ProcessLookupError:
                pass
        else:
            self.popen.wait()
