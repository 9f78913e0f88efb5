"""``mtusp demo``: the whole job on one machine.

A bundled map, N mock rovers (subprocesses speaking MAVLink over UDP), one
bridge process per rover, the coordinator: plan, upload, drive at a time
scale, one rover killed part way (SIGKILL of its autopilot and its bridge),
the replan, the finish; then a summary, a PNG of the paths before and after
the dropout, the plans and the MCAP log in ``out_dir``.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fleet.coordinator import CoordinatorConfig
from fleet.errors import ScenarioError
from fleet.events import AssignmentHeld
from mtusp.app.demoevent import FaultInjected
from mtusp.app.launch import Survey, SurveyOutputs
from fleet.result import RunResult
from fleet.scenario import VehicleEntry
from fleet.separation import SeparationConfig
from fleet.zconfig import ZenohSettings
from mtusp.vehicle import VehicleModel, rover_model

log = logging.getLogger(__name__)

DEFAULT_ORIGIN = (47.397742, 8.545594, 488.0)  # lat, lon, alt of the map's lower-left corner



def demo_endpoint(port: int = 37447) -> str:
    """Where the demo's coordinator listens: ``port`` on loopback if it is free (so ``mtusp status``
    finds it without being told), else any free loopback port."""
    import socket

    from fleet.zconfig import loopback_endpoint

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return loopback_endpoint()
    return loopback_endpoint(port)


def choose_victim(kill: str, count: int) -> str | None:
    """The rover ``--kill`` names: ``auto`` is ugv2 (none with a single rover), ``none`` is none."""
    if kill.lower() == "none" or (kill == "auto" and count < 2):
        return None
    return "ugv2" if kill == "auto" else kill


@dataclass(frozen=True)
class DemoSettings:
    """Everything ``mtusp demo`` can be told; defaults finish in well under a minute."""

    map: str = "random-32-32-10"
    count: int = 3
    sensor_range_m: float = 8.0
    alpha: float = 1.0
    speed_m_s: float = 2.0
    time_scale: float = 5.0
    kill: str | None = "ugv2"
    kill_at: float = 0.33
    hang: bool = False
    seed: int = 1
    plan_seconds: float = 2.0
    replan_seconds: float = 0.5
    run_timeout_s: float | None = None  # None: from the plans (three times the longest route, plus 60 s)
    status_timeout_s: float = 1.5
    flavour: str = "ardupilot"
    zenoh_listen: str | None = None   # where the coordinator listens (None: a free loopback port)
    contact: bool = True   # the mock rovers collide where their bodies touch (fleet.mock.collision)
    robot_radius_m: float = 0.3   # the mock rovers' bodies (RoverSpec.robot_radius_m): the plans are made for them
    separation_m: float = 0.3     # gap kept between the bodies, planned in and live (as a scenario's [vehicle])
    live_separation: bool = True   # the coordinator holds rovers before their bodies come too close (fleet.livesep)
    spacing_m: float | None = None   # the rovers parked in a row this far apart (None: the depot, 2 cells apart)

    def __post_init__(self) -> None:
        # the messages name the demo's own flags: these settings are what mtusp demo was told
        if not 1 <= self.count <= 20:
            raise ScenarioError(f"--count {self.count} must be 1..20")
        if not 0.0 < self.kill_at < 1.0:
            raise ScenarioError(f"--kill-at {self.kill_at:g} must be a fraction in (0, 1)")
        if self.kill is not None and self.kill not in vehicle_ids(self.count):
            raise ScenarioError(f"--kill {self.kill!r} is not one of {', '.join(vehicle_ids(self.count))} (or none)")
        flags = {"sensor_range_m": "--range", "speed_m_s": "--speed", "time_scale": "--time-scale",
                 "plan_seconds": "--seconds", "replan_seconds": "--replan-seconds"}
        for name, flag in flags.items():
            value = getattr(self, name)
            if not (value > 0 and (math.isfinite(value) or name == "sensor_range_m")):
                raise ScenarioError(f"{flag} {value:g} must be a positive number")


def vehicle_ids(count: int) -> list[str]:
    return [f"ugv{i + 1}" for i in range(count)]


def row_starts(area, count: int, spacing_m: float) -> list[tuple[float, float]]:
    """``count`` starts ``spacing_m`` apart along the first row of free cells from the lower-left
    corner that holds them all (rovers parked side by side)."""
    from mtusp.grid import largest_component

    if not spacing_m > 0:
        raise ScenarioError(f"--spacing {spacing_m:g} must be > 0")
    main = largest_component(area.free)
    x0 = area.extent[0]
    for r in range(area.shape[0] - 1, -1, -1):          # rows from the south edge up
        y = float(area.cell_center(r, 0)[1])
        for start in np.arange(x0 + area.resolution / 2, x0 + area.shape[1] * area.resolution, area.resolution):
            pts = [(float(start + k * spacing_m), y) for k in range(count)]
            try:
                cells = [area.cell_of(*p) for p in pts]
            except ValueError:
                break
            if all(main[c] for c in cells):
                return pts
    raise ScenarioError(f"no row of the map holds {count} rovers {spacing_m:g} m apart")


def depot_starts(area, count: int) -> list[tuple[float, float]]:
    """``count`` free cells of the largest region nearest the lower-left corner (a depot)."""
    from mtusp.grid import largest_component

    main = largest_component(area.free)
    if not main.any():
        raise ScenarioError("the map has no free cell")
    rr, cc = np.nonzero(main)
    if len(rr) < count:
        raise ScenarioError(f"the map's largest free region has {len(rr)} cells, fewer than {count} rovers")
    xs, ys = area.cell_center(rr, cc)
    x0, _, y0, _ = area.extent
    order = np.argsort((xs - x0) ** 2 + (ys - y0) ** 2, kind="stable")
    # Spread them two cells apart where possible.
    picked: list[tuple[float, float]] = []
    for k in order:
        p = (float(xs[k]), float(ys[k]))
        if all((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 >= (2 * area.resolution) ** 2 for q in picked):
            picked.append(p)
        if len(picked) == count:
            return picked
    return [(float(xs[k]), float(ys[k])) for k in order[:count]]


def _route_length(waypoints) -> float:
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum()) if len(w) > 1 else 0.0


class _Killer:
    """Kills (or hangs) one rover once it has driven ``kill_at`` of its planned route's time."""

    def __init__(self, settings: DemoSettings, survey: Survey, rovers: dict) -> None:
        self.s = settings
        self.survey = survey
        self.rovers = rovers
        self.timer: threading.Timer | None = None
        self.fired_ns: int | None = None

    def on_event(self, ev) -> None:
        if (self.s.kill is None or self.timer is not None or not isinstance(ev, AssignmentHeld)
                or ev.vehicle != self.s.kill or ev.version != 1):
            return
        plan = self.survey.coordinator.plans[0].plan
        veh = next((v for v in plan.vehicles if v.id == self.s.kill), None)
        if veh is None:
            return
        wall_s = _route_length(veh.waypoints) / (self.s.speed_m_s * self.s.time_scale)
        self.timer = threading.Timer(self.s.kill_at * wall_s, self.fire)
        self.timer.daemon = True
        self.timer.start()

    def fire(self) -> None:
        v = self.s.kill
        self.fired_ns = time.monotonic_ns()
        bridge = self.survey.bridges.get(v)
        rover = self.rovers.get(v)
        if self.s.hang:
            if rover is not None:
                rover.hang()
            if bridge is not None:
                bridge.hang()
        else:
            if rover is not None:
                rover.kill()
            if bridge is not None:
                bridge.kill()
        log.info("demo: %s %s", "hung" if self.s.hang else "killed", v)
        if self.survey.on_event is not None:
            self.survey.on_event(FaultInjected(vehicle=v, hang=self.s.hang))

    def cancel(self) -> None:
        if self.timer is not None:
            self.timer.cancel()


def demo_inputs(settings: DemoSettings):
    """What the demo plans and spawns: (area, frame, rover specs, coordinator config). The plans are
    made for the mock rovers' bodies (``robot_radius_m``: the map inflated by it, the vehicle model's
    and every RoverSpec's radius) and keep ``separation_m`` between them, planned in and live."""
    import mtusp.maps
    from fleet.mock import RoverSpec
    from mission_io.geodesy import GeoFrame

    model = rover_model(speed_m_s=settings.speed_m_s, robot_radius_m=settings.robot_radius_m)
    # the map inflated by the bodies' radius, as a scenario's [vehicle] has it (fleet.scenario.load_area)
    area = mtusp.maps.load_map(settings.map, robot_radius_m=model.robot_radius_m)
    frame = GeoFrame(*DEFAULT_ORIGIN)
    starts = depot_starts(area, settings.count) if settings.spacing_m is None else \
        row_starts(area, settings.count, settings.spacing_m)
    specs = []
    for i, (x, y) in enumerate(starts):
        lat, lon, alt = frame.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                               flavour=settings.flavour, speed_m_s=settings.speed_m_s,
                               time_scale=settings.time_scale, robot_radius_m=model.robot_radius_m))
    config = CoordinatorConfig(sensor_range_m=settings.sensor_range_m, alpha=settings.alpha,
                               plan_seconds=settings.plan_seconds, replan_seconds=settings.replan_seconds,
                               seed=settings.seed, status_timeout_s=settings.status_timeout_s,
                               run_timeout_s=settings.run_timeout_s, time_scale=settings.time_scale,
                               vehicle_model=model, separation_m=settings.separation_m,
                               separation=SeparationConfig(separation_m=settings.separation_m,
                                                           enabled=settings.live_separation))
    return area, frame, specs, config


def run_demo(settings: DemoSettings, out_dir: str | Path, on_event=None,
             on_survey=None) -> tuple[RunResult, SurveyOutputs]:
    """Run the demo; returns the result and where the files are. ``on_survey(survey)`` is called once
    its coordinator listens, before the bridges start (``--web`` and ``--foxglove`` attach there)."""
    from fleet.errors import FleetError
    from fleet.mock import MockFleet
    from fleet.zconfig import loopback_endpoint

    area, frame, specs, config = demo_inputs(settings)
    ids = vehicle_ids(settings.count)
    with MockFleet.spawn(specs, transport="udp", contact=settings.contact) as fleet:
        vehicles = [VehicleEntry(vid, r.url, r.sysid, settings.flavour) for vid, r in zip(ids, fleet.rovers)]
        zenoh = ZenohSettings(listen=(settings.zenoh_listen,)) if settings.zenoh_listen else None
        survey = Survey(area, frame, vehicles, config, out_dir, zenoh=zenoh)
        try:
            survey.coordinator.open()
        except FleetError as exc:
            survey.close()
            # The port was free when it was chosen; another program (a second demo) took it since.
            if zenoh is None or "Address already in use" not in str(exc):
                raise
            zenoh = ZenohSettings(listen=(loopback_endpoint(),))
            log.warning("%s was taken since it was chosen: the coordinator listens on %s instead",
                        settings.zenoh_listen, zenoh.listen[0])
            survey = Survey(area, frame, vehicles, config, out_dir, zenoh=zenoh)
        killer = _Killer(settings, survey, dict(zip(ids, fleet.rovers)))

        def relay(ev):
            killer.on_event(ev)
            if on_event is not None:
                on_event(ev)

        survey.on_event = relay
        survey.coordinator.bus.subscribe(relay)
        try:
            if on_survey is not None:
                on_survey(survey)
            survey.start_bridges()
            result = survey.run()
        finally:
            killer.cancel()
            survey.close()
        title = (f"{settings.map}: {settings.count} rovers, R = {settings.sensor_range_m:g} m, "
                 f"{'hung' if settings.hang else 'killed'} {settings.kill or '-'}; {result.outcome}, "
                 f"coverage {100 * result.coverage:.1f}%")
        outputs = survey.write_outputs(title)
    return result, outputs
