"""Start, wait for and stop an ArduPilot Rover SITL instance for tests (importable helpers).

The SITL is a test tool beside the project, not part of it: it is looked for in the
directory named by ``MTUSP_SITL_DIR``, else at ``<repo>/../shared/sitl/``; where it is
absent :func:`skip_reason` says why and tests skip.

Use from any test (the repository root is on ``sys.path`` under pytest)::

    from tests.sitl.harness import running_sitl, skip_reason
    pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")

    with running_sitl(instance=21, sysid=3) as sitl:    # started, booted, EKF ready
        link = MavLink(sitl.url)                         # tcp:127.0.0.1:5760+10N
    # stopped (process group killed) and its files removed, even if the test failed

Instance N listens on TCP 5760+10N (SERIAL0), 5762+10N and 5763+10N and uses UDP 5501+10N;
give every concurrently running test its own N (this project's SITL tests use 0-9).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import logging
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

os.environ.setdefault("MAVLINK20", "1")

log = logging.getLogger(__name__)

SITL_DIR_ENV = "MTUSP_SITL_DIR"
REPO = Path(__file__).resolve().parents[2]
LAUNCHER = "run_rover_sitl.sh"
HOST = "127.0.0.1"
DEFAULT_HOME = (-35.363262, 149.165237, 28.0, 0.0)   # lat, lon, alt m AMSL, heading deg
DEFAULT_SPEEDUP = 5.0
READY_TIMEOUT_S = 120.0

# EKF_STATUS_REPORT flags and SYS_STATUS bits used for readiness
EKF_POS_HORIZ_ABS = 16
EKF_PRED_POS_HORIZ_ABS = 512
SENSOR_PREARM_CHECK = 0x10000000


class SitlError(RuntimeError):
    """The SITL did not start, did not become ready, or its ports are taken."""


class SitlExited(SitlError):
    """The SITL process ended, or its SERIAL0 link kept failing, while it booted."""


def sitl_dir() -> Path | None:
    """Where ``ardurover`` and its launcher are, or None."""
    env = os.environ.get(SITL_DIR_ENV)
    candidates = [Path(env)] if env else [REPO.parent / "shared" / "sitl"]
    for d in candidates:
        if (d / LAUNCHER).is_file() and (d / "ardurover").is_file():
            return d
    return None


def skip_reason() -> str | None:
    """None when a SITL can be started here; otherwise why not (for ``pytest.skip``)."""
    if sitl_dir() is not None:
        return None
    where = os.environ.get(SITL_DIR_ENV) or str(REPO.parent / "shared" / "sitl")
    return (f"ArduPilot Rover SITL not found at {where} (set {SITL_DIR_ENV} to a directory with "
            f"ardurover and {LAUNCHER})")


def tcp_port(instance: int, serial: int = 0) -> int:
    """TCP port of SERIAL0 (5760+10N), SERIAL1 (5762+10N) or SERIAL2 (5763+10N)."""
    return 5760 + 10 * instance + {0: 0, 1: 2, 2: 3}[serial]


@dataclass(frozen=True)
class Sitl:
    """One running SITL instance."""

    instance: int
    sysid: int
    pid: int
    speedup: float
    model: str
    home: tuple[float, float, float, float]
    run_dir: Path
    readiness: "Readiness | None" = None
    """Set by :func:`running_sitl` once the instance is ready."""

    @property
    def url(self) -> str:
        """pymavlink / :class:`mission_io.link.MavLink` URL of SERIAL0."""
        return f"tcp:{HOST}:{tcp_port(self.instance, 0)}"

    @property
    def urls(self) -> tuple[str, str, str]:
        """SERIAL0, SERIAL1, SERIAL2 as pymavlink URLs."""
        return tuple(f"tcp:{HOST}:{tcp_port(self.instance, s)}" for s in (0, 1, 2))  # type: ignore[return-value]

    @property
    def mavsdk_url(self) -> str:
        """MAVSDK URL of SERIAL1 (MAVSDK and our own link may then run side by side)."""
        return f"tcpout://{HOST}:{tcp_port(self.instance, 1)}"

    def alive(self) -> bool:
        return _alive(self.pid)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie is dead for our purposes
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex((HOST, port)) == 0


LOCK_WAIT_S = 600.0
_locks: dict[int, int] = {}     # SITL pid -> fd of its instance lock


def _lock_instance(instance: int, wait_s: float) -> int:
    """An exclusive lock on instance N for this process (another test run using the same number
    waits here instead of colliding on its ports); returns the lock's file descriptor."""
    path = Path(tempfile.gettempdir()) / f"mtusp-sitl-instance-{instance}.lock"
    fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o666)
    deadline = time.monotonic() + wait_s
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
        except BlockingIOError:
            if time.monotonic() > deadline:
                os.close(fd)
                raise SitlError(f"SITL instance {instance} is still used by another test run after "
                                f"{wait_s:g} s ({path})") from None
            time.sleep(0.5)


def start_sitl(instance: int, *, sysid: int = 1, home: tuple[float, float, float, float] = DEFAULT_HOME,
               model: str = "rover", speedup: float = DEFAULT_SPEEDUP, run_dir: Path | None = None,
               lock_wait_s: float = LOCK_WAIT_S) -> Sitl:
    """Launch instance ``instance`` (not yet booted: it waits for a client on SERIAL0). Another
    test run holding the same instance number is waited for (up to ``lock_wait_s``)."""
    d = sitl_dir()
    if d is None:
        raise SitlError(skip_reason())
    if not 0 <= instance <= 99:
        raise SitlError(f"instance={instance!r} must be 0..99")
    lock_fd = _lock_instance(instance, lock_wait_s)
    try:
        sitl = _launch(d, instance, sysid=sysid, home=home, model=model, speedup=speedup, run_dir=run_dir)
    except BaseException:
        os.close(lock_fd)
        raise
    _locks[sitl.pid] = lock_fd
    _watch(sitl.pid, sitl.run_dir if run_dir is None else None)
    return sitl


# Kills the SITL's process group when the test process is gone (a SIGKILLed pytest runs no
# finally); exits by itself once the SITL is gone.
_WATCHDOG = """
import os, shutil, signal, sys, time
parent, pid, run_dir = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
def alive(p):
    try:
        os.kill(p, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{p}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
while alive(pid):
    if not alive(parent):
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(pid, sig) if os.getpgid(pid) == pid else os.kill(pid, sig)
            except (ProcessLookupError, PermissionError):
                break
            time.sleep(3)
        if run_dir:
            shutil.rmtree(run_dir, ignore_errors=True)
        break
    time.sleep(0.5)
"""


def _watch(pid: int, run_dir: Path | None) -> None:
    import sys

    subprocess.Popen([sys.executable, "-c", _WATCHDOG, str(os.getpid()), str(pid), str(run_dir or "")],
                     stdin=subprocess.DEVNULL,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def _launch(d: Path, instance: int, *, sysid: int, home: tuple[float, float, float, float], model: str,
            speedup: float, run_dir: Path | None) -> Sitl:
    for serial in (0, 1, 2):
        if _port_open(tcp_port(instance, serial)):
            raise SitlError(f"SITL instance {instance}: TCP port {tcp_port(instance, serial)} is in use "
                            "(another instance with the same number?)")
    own_dir = run_dir is None
    run_dir = Path(tempfile.mkdtemp(prefix=f"sitl{instance}-")) if own_dir else Path(run_dir)
    env = dict(os.environ, MODEL=model, SPEEDUP=f"{speedup:g}", SITL_RUN_DIR=str(run_dir))
    env.pop("KEEP_EEPROM", None)
    home_arg = ",".join(f"{v:.7f}".rstrip("0").rstrip(".") for v in home)
    try:
        out = subprocess.run([str(d / LAUNCHER), str(instance), home_arg, str(sysid)], env=env,
                             capture_output=True, text=True, timeout=20, check=True)
        pid = int(out.stdout.strip().splitlines()[-1])
    except (subprocess.SubprocessError, ValueError, IndexError) as exc:
        if own_dir:
            shutil.rmtree(run_dir, ignore_errors=True)
        raise SitlError(f"SITL instance {instance} did not start: {exc}") from exc
    log.info("SITL instance %d started, pid %d, speedup %g, model %s", instance, pid, speedup, model)
    return Sitl(instance, sysid, pid, float(speedup), model, tuple(home), run_dir)  # type: ignore[arg-type]


def stop_sitl(sitl: Sitl, *, remove_files: bool = True) -> None:
    """SIGTERM the instance's process group, SIGKILL after 3 s; remove its run directory."""
    pid = sitl.pid
    try:
        pgid = os.getpgid(pid)
    except ProcessLookupError:
        pgid = None
    # the launcher starts ardurover with setsid: its own group. Never signal ours.
    group = pgid if pgid is not None and pgid == pid and pgid != os.getpgrp() else None
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            if group is not None:
                os.killpg(group, sig)
            else:
                os.kill(pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + 3.0
        while _alive(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        if not _alive(pid):
            break
    if _alive(pid):
        log.warning("SITL pid %d still alive after SIGKILL", pid)
    if remove_files:
        shutil.rmtree(sitl.run_dir, ignore_errors=True)
    lock_fd = _locks.pop(pid, None)
    if lock_fd is not None:
        os.close(lock_fd)          # releases the instance for the next test run


def connect(url: str, *, source_system: int = 245, timeout_s: float = 20.0, sitl: "Sitl | None" = None):
    """A pymavlink connection to a SITL TCP port, retried until it accepts (or timeout); with
    ``sitl``, :class:`SitlExited` as soon as that process is gone.

    No probe connection goes first: SERIAL0 serves one client at a time, and a probe that it
    accepted and then saw close sends it back to ``accept`` while it boots."""
    from pymavlink import mavutil

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return mavutil.mavlink_connection(url, source_system=source_system, source_component=190,
                                              dialect="ardupilotmega", autoreconnect=False, retries=0)
        except OSError:
            if sitl is not None and not sitl.alive():
                raise _exited(sitl) from None
            if time.monotonic() > deadline:
                raise SitlError(f"nothing listens on {url} after {timeout_s:g} s") from None
            time.sleep(0.2)


def log_tail(sitl: Sitl, lines: int = 12) -> str:
    """The last lines of the instance's own output (``sitl.log`` in its run directory), or ''."""
    path = sitl.run_dir / str(sitl.instance) / "sitl.log"
    try:
        text = path.read_text(errors="replace").splitlines()[-lines:]
    except OSError:
        return ""
    return " | ".join(line.strip() for line in text if line.strip())


def _exited(sitl: Sitl) -> SitlExited:
    return SitlExited(f"SITL instance {sitl.instance} (pid {sitl.pid}) exited while booting: "
                      f"{log_tail(sitl) or 'no output'}")


@dataclass(frozen=True)
class Readiness:
    """What the SITL reported when it became ready, and how long it took (wall seconds)."""

    seconds: float
    fix_type: int
    ekf_flags: int
    reconnects: int = 0
    """How often the link to SERIAL0 was lost and opened again while it booted."""


SILENCE_S = 15.0        # wall seconds without a message from the SITL before the link is opened again
MAX_RECONNECTS = 3


def wait_ready(sitl: Sitl, *, timeout_s: float = READY_TIMEOUT_S, silence_s: float = SILENCE_S) -> Readiness:
    """Boot the instance (connect to SERIAL0) and wait until it can take and drive a mission:
    GPS fix >= 3, EKF_STATUS_REPORT with POS_HORIZ_ABS and PRED_POS_HORIZ_ABS, prearm healthy.

    A link that is reset, ends, or stays silent for ``silence_s`` while the process lives is
    opened again (at most :data:`MAX_RECONNECTS` times, each logged as a warning); a process
    that exits raises :class:`SitlExited` with the end of its own output."""
    t0 = time.monotonic()
    deadline = t0 + timeout_s
    conn = connect(sitl.url, timeout_s=timeout_s, sitl=sitl)
    fix = flags = 0
    prearm = False
    reconnects = 0
    heard = time.monotonic()
    try:
        while time.monotonic() < deadline:
            if not sitl.alive():
                raise _exited(sitl)
            try:
                conn.mav.heartbeat_send(6, 8, 0, 0, 0)
                end = time.monotonic() + 1.0
                while time.monotonic() < end:
                    msg = conn.recv_match(type=["HEARTBEAT", "GPS_RAW_INT", "EKF_STATUS_REPORT", "SYS_STATUS"],
                                          blocking=True, timeout=0.3)
                    if msg is None or msg.get_srcSystem() != sitl.sysid:
                        continue
                    heard = time.monotonic()
                    kind = msg.get_type()
                    if kind == "GPS_RAW_INT":
                        fix = msg.fix_type
                    elif kind == "EKF_STATUS_REPORT":
                        flags = msg.flags
                    elif kind == "SYS_STATUS":
                        prearm = bool(msg.onboard_control_sensors_health & SENSOR_PREARM_CHECK)
                    need = EKF_POS_HORIZ_ABS | EKF_PRED_POS_HORIZ_ABS
                    if fix >= 3 and flags & need == need and prearm:
                        ready = Readiness(time.monotonic() - t0, fix, flags, reconnects)
                        log.info("SITL instance %d ready after %.1f s", sitl.instance, ready.seconds)
                        return ready
            except OSError as exc:
                why = f"{type(exc).__name__}: {exc}"
            else:
                if time.monotonic() - heard < silence_s:
                    continue
                why = f"nothing heard for {silence_s:g} s"
            if not sitl.alive():
                continue                      # the check at the top names the exit
            if reconnects >= MAX_RECONNECTS:
                raise SitlExited(f"SITL instance {sitl.instance}: its SERIAL0 link failed {reconnects + 1} "
                                 f"times while booting (last: {why}); {log_tail(sitl) or 'no output'}")
            reconnects += 1
            log.warning("SITL instance %d: SERIAL0 link lost while booting (%s); connecting again (%d of %d)",
                        sitl.instance, why, reconnects, MAX_RECONNECTS)
            conn.close()
            conn = connect(sitl.url, timeout_s=max(1.0, deadline - time.monotonic()), sitl=sitl)
            heard = time.monotonic()
        raise SitlError(f"SITL instance {sitl.instance} not ready after {timeout_s:g} s "
                        f"(fix {fix}, EKF flags {flags:#x}, prearm {'ok' if prearm else 'failing'}); "
                        f"{log_tail(sitl) or 'no output'}")
    finally:
        conn.close()


BOOT_ATTEMPTS = 2


def boot_sitl(instance: int, *, ready_timeout_s: float = READY_TIMEOUT_S, attempts: int = BOOT_ATTEMPTS,
              **start_kw) -> Sitl:
    """Start instance ``instance`` and wait until it is ready; an instance that exits (or whose
    link keeps failing) while it boots is stopped and started again, up to ``attempts`` starts in
    all, each restart logged as a warning with the end of its output. The caller stops the
    returned :class:`Sitl` (:func:`stop_sitl`); on an error nothing is left running."""
    for attempt in range(1, attempts + 1):
        sitl = start_sitl(instance, **start_kw)
        try:
            ready = wait_ready(sitl, timeout_s=ready_timeout_s)
        except SitlExited as exc:
            stop_sitl(sitl)
            if attempt == attempts:
                raise
            log.warning("SITL instance %d did not boot (%s); starting it again (%d of %d)",
                        instance, exc, attempt + 1, attempts)
        except BaseException:
            stop_sitl(sitl)
            raise
        else:
            return dataclasses.replace(sitl, readiness=ready)
    raise AssertionError("unreachable")


def boot_many(specs: list[dict]) -> list[Sitl]:
    """:func:`boot_sitl` for each keyword set in ``specs``, all at once (a thread each); all ready,
    or every one that did start is stopped again and the first error raised."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max(1, len(specs))) as pool:
        futures = [pool.submit(boot_sitl, **kw) for kw in specs]
    ready, errors = [], []
    for f in futures:
        try:
            ready.append(f.result())
        except BaseException as exc:
            errors.append(exc)
    if errors:
        for s in ready:
            stop_sitl(s)
        raise errors[0]
    return ready


@contextlib.contextmanager
def running_sitl(instance: int, *, ready_timeout_s: float = READY_TIMEOUT_S, **start_kw) -> Iterator[Sitl]:
    """A started, booted and ready SITL; stopped by process group on exit, whatever happened."""
    sitl = boot_sitl(instance, ready_timeout_s=ready_timeout_s, **start_kw)
    try:
        yield sitl
    finally:
        stop_sitl(sitl)
