"""Upload missions to several vehicles at once: one thread per vehicle.

Vehicles are named ``ID=URL`` or ``ID=URL#SYSID``. Vehicles given the same URL share one
:class:`~mission_io.link.MavLink` (one socket, one reader thread, targets addressed by
system id; each then needs its ``#SYSID``); different URLs get a link each. Without
``#SYSID`` the vehicle is the first autopilot heard on its link. Each vehicle's thread
waits for its heartbeat, optionally re-encodes the mission for the autopilot the heartbeat
names, uploads and verifies, and optionally starts the mission. One vehicle failing does
not stop the others; the outcome of each is returned.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from mission_io.cancel import Cancel
from mission_io.errors import (LinkError, MissionError, MissionInputError, MissionIOError, MissionState,
                               NotReachedError, UploadInterrupted)
from mission_io.handover import Handover, StepTiming, hand_over
from mission_io.items import Mission

if TYPE_CHECKING:
    from mtusp.vehicle import VehicleModel

    from mission_io.link import MavLink
    from mission_io.navsettings import NavReport
    from mission_io.protocol import UploadResult

__all__ = ["VehicleTarget", "parse_vehicle", "FleetOutcome", "upload_fleet", "open_links", "resolve_sysid"]

log = logging.getLogger(__name__)
FleetProgress = Callable[[str, str, int, int], None]  # (vehicle, step, done, total)
Preflight = Callable[[str, "MavLink", int, str, Mission], "tuple[Mission, str]"]  # (vehicle, link, sysid, flavour, mission)
FenceStep = Callable[[str, "MavLink", int], str]  # (vehicle, link, sysid) -> what it did


@dataclass(frozen=True)
class VehicleTarget:
    vehicle_id: str
    url: str
    sysid: int | None = None


def parse_vehicle(text: str) -> VehicleTarget:
    """``ID=URL`` or ``ID=URL#SYSID`` -> :class:`VehicleTarget`."""
    vid, sep, url = text.partition("=")
    if not sep or not vid or not url:
        raise MissionInputError(f"--vehicle {text!r} is not ID=URL or ID=URL#SYSID")
    sysid = None
    if "#" in url:
        url, _, sid = url.rpartition("#")
        if not sid.isdigit() or not 1 <= int(sid) <= 255:
            raise MissionInputError(f"--vehicle {text!r}: system id {sid!r} is not 1..255")
        sysid = int(sid)
    return VehicleTarget(vid, url, sysid)


@dataclass(frozen=True)
class FleetOutcome:
    """What happened on one vehicle. ``error`` is None when everything asked worked;
    ``result`` is the upload's result when the upload worked (even if the start then failed)."""

    vehicle_id: str
    sysid: int | None
    result: "UploadResult | None"
    error: MissionIOError | None
    started: bool = False
    nav: "NavReport | None" = None  # when navigation settings were applied (or kept)
    held: bool = False
    """The rover was driving in AUTO: held before the upload; started from item 1 with ``start``,
    else left holding."""
    preflight: str = ""
    """What the ``preflight`` check said (e.g. how far the rover stands from its start)."""
    fence: str = ""
    """What the ``fence`` step did (fence and rally uploaded, FENCE_* set)."""

    @property
    def ok(self) -> bool:
        return self.error is None


def open_links(targets: list[VehicleTarget], signing_key: bytes | None = None, *,
               unreached: dict[str, LinkError] | None = None) -> "dict[str, MavLink]":
    """One MavLink per distinct URL.

    A link that cannot be opened raises (closing what was opened), unless ``unreached`` is
    given: then its error is put there under the URL and the other links are still opened.
    """
    from mission_io.link import MavLink, normalize_url

    targets = [dataclasses.replace(t, url=normalize_url(t.url)) for t in targets]
    by_url: dict[str, list[VehicleTarget]] = {}
    for t in targets:
        by_url.setdefault(t.url, []).append(t)
    for url, group in by_url.items():
        if len(group) > 1 and any(t.sysid is None for t in group):
            names = ", ".join(t.vehicle_id for t in group)
            raise MissionInputError(f"vehicles {names} share {url}: give each its system id as ID=URL#SYSID")
    links: dict[str, MavLink] = {}
    try:
        for url in by_url:
            try:
                links[url] = MavLink(url, signing_key=signing_key)
            except NotReachedError as exc:
                if unreached is None:
                    raise
                unreached[url] = exc
    except LinkError:
        for link in links.values():
            link.close()
        raise
    return links


def resolve_sysid(link: "MavLink", target: VehicleTarget, timeout_s: float, step: str = "upload") -> int:
    """The target's system id: given, or the first autopilot heard on its link."""
    from mission_io.errors import MissionTimeoutError, NoHeartbeatError

    if target.sysid is not None:
        return target.sysid
    try:
        return link.wait_heartbeat(None, timeout_s).sysid
    except NoHeartbeatError:
        hint = link.silence_hint(None).strip(" ()")
        raise MissionTimeoutError(target.vehicle_id, step, "not reached: no heartbeat from any autopilot",
                                  mission_state=MissionState.UNCHANGED,
                                  detail=f"within {timeout_s:g} s on {target.url}" + (f"; {hint}" if hint else "")) from None


def upload_fleet(missions: dict[str, Mission], targets: list[VehicleTarget], *, links: dict[str, MavLink] | None = None,
                 signing_key: bytes | None = None, timeout_s: float = 1.0, retries: int = 5,
                 verify: bool = True, start: bool = False, match_flavour: bool = False,
                 heartbeat_timeout_s: float = 3.0, progress: FleetProgress | None = None,
                 on_done: Callable[[FleetOutcome], None] | None = None, nav_model: "VehicleModel | None" = None,
                 keep_params: bool = False, min_leg_m: dict[str, float] | None = None,
                 preflight: Preflight | None = None, cancel: Cancel | None = None,
                 fence: FenceStep | None = None) -> dict[str, FleetOutcome]:
    """Upload ``missions[t.vehicle_id]`` to every target concurrently; one outcome per target.

    ``links`` (URL -> MavLink) are used as given and left open; otherwise links are opened
    here and closed before returning. ``match_flavour`` re-encodes each mission for the
    autopilot its heartbeat names (ArduPilot: home at seq 0; PX4: none).

    Each vehicle gets :func:`mission_io.handover.hand_over`: ``nav_model`` (the plan's
    :class:`mtusp.vehicle.VehicleModel`): before the upload, each vehicle's navigation parameters
    are set as the plan needs (:func:`mission_io.navsettings.apply_nav_settings`, with
    ``min_leg_m[vehicle]``; ``keep_params`` only warns); a vehicle that cannot drive the plan fails
    with :class:`~mission_io.navsettings.SteeringMismatchError` and gets no mission. A rover driving
    in AUTO is held first (HOLD) and, with ``start``, started from item 1 after; without ``start`` it
    is left holding (``FleetOutcome.held``).

    ``preflight(vehicle, link, sysid, flavour, mission) -> (mission, note)`` runs first, once
    the vehicle is heard: it may refuse the vehicle (raise a :class:`MissionIOError`, e.g.
    :class:`~mission_io.position.StartRefusedError`; nothing is changed on it) or give the
    mission to upload instead (an approach leg in front); ``note`` goes to ``FleetOutcome.preflight``.

    ``fence(vehicle, link, sysid) -> note`` runs after the mission is up and before the start
    (:func:`mission_io.fence.apply_fence`): the fence must hold before the rover drives.
    """
    from mission_io.link import normalize_url

    _check_targets(missions, targets)
    targets = [dataclasses.replace(t, url=normalize_url(t.url)) for t in targets]
    own_links = links is None
    unreached: dict[str, LinkError] = {}
    if own_links:
        links = open_links(targets, signing_key, unreached=unreached)
    job = _Job(missions, links, unreached, StepTiming(timeout_s, retries, heartbeat_timeout_s), verify, start,
               match_flavour, progress, nav_model, keep_params, min_leg_m or {}, preflight, fence,
               cancel if cancel is not None else Cancel())
    try:
        outcomes = _run_all(job, targets, on_done)
    finally:
        if own_links:
            for link in links.values():
                link.close()
    return outcomes


def _check_targets(missions: dict[str, Mission], targets: list[VehicleTarget]) -> None:
    ids = [t.vehicle_id for t in targets]
    if len(set(ids)) != len(ids):
        raise MissionInputError(f"a vehicle is named twice in {ids}")
    missing = [v for v in ids if v not in missions]
    if missing:
        raise MissionInputError(f"no mission in the plan for vehicle(s) {', '.join(missing)}; "
                                f"the plan has {', '.join(missions) or 'none'}")


@dataclass(frozen=True)
class _Job:
    """What every vehicle's thread of one :func:`upload_fleet` shares."""

    missions: dict[str, Mission]
    links: dict[str, MavLink]
    unreached: dict[str, LinkError]
    timing: StepTiming
    verify: bool
    start: bool
    match_flavour: bool
    progress: FleetProgress | None
    nav_model: "VehicleModel | None"
    keep_params: bool
    min_leg_m: dict[str, float]
    preflight: Preflight | None
    fence: FenceStep | None
    cancel: Cancel


def _upload_one(job: _Job, target: VehicleTarget) -> FleetOutcome:
    """One vehicle: heard, preflight, then :func:`~mission_io.handover.hand_over`."""
    vid = target.vehicle_id
    if target.url in job.unreached:  # the same outcome as a silent vehicle: not reached, mission unchanged
        exc = MissionError(vid, "upload", f"not reached: {job.unreached[target.url]}", mission_state=MissionState.UNCHANGED)
        return FleetOutcome(vid, target.sysid, None, exc)
    link, timing = job.links[target.url], job.timing
    sysid, note, done = target.sysid, "", Handover()
    try:
        sysid = resolve_sysid(link, target, timing.heartbeat_timeout_s)
        mission = job.missions[vid]
        hb = link.wait_heartbeat(sysid, timing.heartbeat_timeout_s)
        if job.preflight is not None:  # refuses (before anything is changed) or gives the mission to upload
            mission, note = job.preflight(vid, link, sysid, hb.flavour or mission.flavour, mission)
        cb = (lambda step, n, total: job.progress(vid, step, n, total)) if job.progress else None
        hand_over(link, sysid, mission, vehicle=vid, timing=timing, done=done, match_flavour=job.match_flavour,
                  settings=_settings(job, link, sysid, vid), start=job.start, verify=job.verify, progress=cb,
                  fence=(lambda: job.fence(vid, link, sysid)) if job.fence is not None else None, cancel=job.cancel)
        error = None
    except (MissionError, MissionIOError) as exc:
        log.info("%s: %s", vid, exc)  # the caller reports it
        error = exc
    return FleetOutcome(vid, sysid, done.result, error, done.started, done.nav, done.held, note, done.fence)


def _settings(job: _Job, link: MavLink, sysid: int, vid: str) -> "Callable[[], NavReport] | None":
    """The navigation settings step of one vehicle (None: no vehicle model, nothing to set)."""
    if job.nav_model is None:
        return None
    from mission_io.navsettings import apply_nav_settings
    from mission_io.params import VehicleParams

    t = job.timing
    params = VehicleParams(link, sysid, vehicle=vid, timeout_s=min(t.timeout_s, 0.5), retries=min(t.retries, 3),
                           heartbeat_timeout_s=t.heartbeat_timeout_s)
    return lambda: apply_nav_settings(params, job.nav_model, vehicle=vid, min_leg_m=job.min_leg_m.get(vid),
                                      keep_params=job.keep_params)


def _run_all(job: _Job, targets: list[VehicleTarget],
             on_done: Callable[[FleetOutcome], None] | None) -> dict[str, FleetOutcome]:
    """One thread a vehicle; every outcome, in the targets' order (raises UploadInterrupted on a signal)."""
    outcomes: dict[str, FleetOutcome] = {}
    lock = threading.Lock()
    cancel = job.cancel
    ended = {t.vehicle_id: threading.Event() for t in targets}

    def run(target: VehicleTarget) -> None:
        try:
            outcome = _upload_one(job, target)
        except Exception as exc:  # a bug must not lose the vehicle's outcome: it failed, and says why
            log.exception("%s: upload thread failed", target.vehicle_id)
            outcome = FleetOutcome(target.vehicle_id, target.sysid, None,
                                   MissionError(target.vehicle_id, "upload", f"internal error: {exc!r}"))
        with lock:
            outcomes[outcome.vehicle_id] = outcome
        try:
            if on_done is not None and not cancel.cancelled:  # an interrupt is reported once, by the caller
                on_done(outcome)
        finally:
            ended[target.vehicle_id].set()

    t0 = time.monotonic()
    for t in targets:
        threading.Thread(target=run, args=(t,), name=f"upload-{t.vehicle_id}", daemon=True).start()
    try:
        # Polled, not joined: a process signal may be delivered to any thread, and its Python
        # handler runs only when the main thread executes; a blocked join would hold it off
        # until the upload ended. A sleep cut short by KeyboardInterrupt breaks no lock.
        while not all(ev.is_set() for ev in ended.values()):
            time.sleep(0.02)
    except KeyboardInterrupt as exc:  # no handler turned the signal into a cancel
        _wind_down(cancel, list(ended.values()))
        raise _interrupted(_signal_of(exc), targets, outcomes) from None
    if cancel.cancelled:  # a signal handler cancelled (mtusp upload): the vehicles are left whole
        raise _interrupted(cancel.signum, targets, outcomes)
    log.info("fleet upload of %d vehicle(s) took %.1f ms", len(targets), (time.monotonic() - t0) * 1e3)
    return {t.vehicle_id: outcomes[t.vehicle_id] for t in targets}


def _wind_down(cancel: Cancel, ended: list[threading.Event]) -> None:
    """A signal landed: stop every exchange and wait until each vehicle is left whole (a second
    Ctrl-C does not cut that short: the cleanup is bounded by the protocol's own timeouts).
    Events, not ``Thread.join``: a join cut short by KeyboardInterrupt can leave the thread
    marked as ended while it still runs (CPython 3.11)."""
    while True:
        try:
            cancel.cancel()
            break
        except KeyboardInterrupt:
            continue
    for event in ended:  # polled: a wait cut short by a second signal can break a Condition's lock
        while not event.is_set():
            try:
                time.sleep(0.02)
            except KeyboardInterrupt:
                log.warning("interrupted again: still leaving the vehicles with no partial mission")


def _signal_of(exc: KeyboardInterrupt) -> int:
    import signal

    return exc.args[0] if exc.args and isinstance(exc.args[0], int) else int(signal.SIGINT)


def _interrupted(signum: int | None, targets: list[VehicleTarget],
                 outcomes: dict[str, FleetOutcome]) -> UploadInterrupted:
    import signal

    signum = int(signal.SIGINT) if signum is None else int(signum)
    states: dict[str, str] = {}
    for t in targets:
        o = outcomes.get(t.vehicle_id)
        if o is None:
            states[t.vehicle_id] = MissionState.UNKNOWN
        elif o.ok:
            states[t.vehicle_id] = "uploaded" + (", started" if o.started else "")
        else:
            states[t.vehicle_id] = getattr(o.error, "mission_state", MissionState.UNKNOWN)
    words = {MissionState.CLEARED: "partial mission cleared", MissionState.UNCHANGED: "mission unchanged",
             MissionState.UNKNOWN: "mission unknown (clear it or re-upload)"}
    parts = [f"{v} {words.get(s, s)}" for v, s in states.items()]
    summary = f"upload interrupted by {signal.Signals(signum).name}: " + "; ".join(parts)
    return UploadInterrupted(signum, summary, states, dict(outcomes))
