"""Scenario files for ``mtusp run``: the map, its place on Earth, the planner, the vehicles.

TOML, for example (``fleet/examples/three-mock-rovers.toml``)::

    map = "random-32-32-10"        # a bundled map name or a path
    resolution_m = 1.0             # a Moving AI map's cell size (default 1; a ROS map has its own)
    # keep_out = "zones.geojson"   # keep-out zones (docs/fences.md): planned around, and each
    # fence = "hold"               # rover's fence (FENCE_ACTION hold, rtl, report; off: none)
    [origin]                       # WGS84 of the map's lower-left corner
    lat_deg = 47.397742
    lon_deg = 8.545594
    alt_m = 488.0
    bearing_deg = 90.0             # compass bearing of the map's x axis
    [planner]
    sensor_range_m = 8.0
    alpha = 1.0
    plan_seconds = 3.0
    replan_seconds = 0.5
    seed = 1
    # cell_m = 0.24                # plan a fine ROS map on coarser cells (as mtusp plan --cell)
    # time_scale = 5.0             # simulated s per wall s of the rovers (mock-fleet --time-scale, SITL SPEEDUP)
    # run_timeout_s = 1800.0       # end "timeout" then (default: 3 x the newest plan's longest route + 60 s)
    [vehicle]                      # what the paths are made for; the upload sets the autopilot for it
    steering = "skid"              # skid (turns in place) or car (then turn_radius_m)
    speed_m_s = 1.0
    robot_radius_m = 0.0           # obstacles are inflated by this
    clearance_m = 0.2              # kept beyond the radius wherever the space allows
    separation_m = 0.3             # gap kept between the rovers' bodies, planned in (docs/separation.md)
    # turn_radius_m = 0.9
    # view_margin_m = 0.25         # cells seen from anywhere this close to their waypoint (default: WP_RADIUS)
    # keep_params = false          # true: leave the autopilots' navigation parameters alone
    [zenoh]                            # see docs/deployment.md for what overrides what
    listen = ["tcp/127.0.0.1:37447"]   # where the coordinator listens (bridges connect); [] for nowhere
    # connect = ["tcp/192.168.1.10:7447"]  # routers: bridges started by mtusp run connect there too
    # mode = "client"                  # peer (default) or client (everything through the routers)
    # config = "fleet.json5"           # a Zenoh config file (routers, TLS, user/password)
    # namespace = "site-a"             # keys travel as site-a/mtusp/...: fleets on one router apart
    # lease_ms = 1000                  # given: overrides the config file's (else ours, or the file's)
    [[vehicles]]
    id = "ugv1"
    url = "udpin:127.0.0.1:14550"      # the coordinator starts a bridge for it ...
    sysid = 1
    [[vehicles]]
    id = "ugv2"
    bridge = "remote"                  # ... or a bridge already runs elsewhere (mtusp bridge)


Unknown keys, at any level, are an error naming the key and the nearest known one.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from fleet import keys
from fleet.coordinator_config import CoordinatorConfig
from fleet.errors import ScenarioError
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour
from mtusp.errors import PlanInputError
from mtusp.separation import DEFAULT_SEPARATION_M
from mtusp.variants import Steering
from mtusp.vehicle import VehicleModel, rover_model


@dataclass(frozen=True)
class VehicleEntry:
    """One vehicle of a scenario; ``url`` None means its bridge runs elsewhere."""

    id: str
    url: str | None = None
    sysid: int = 1
    flavour: Flavour = DEFAULT_FLAVOUR


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A survey as a scenario file describes it (validated when read)."""

    map: str
    resolution_m: float | None          # None: the map's own (a ROS map), 1 m for a Moving AI map
    origin_lat_deg: float
    origin_lon_deg: float
    origin_alt_m: float
    bearing_deg: float
    sensor_range_m: float
    vehicles: tuple[VehicleEntry, ...]
    # the [planner] table's defaults are the coordinator's (and through it the planner's: mtusp.params)
    alpha: float = CoordinatorConfig.alpha
    plan_seconds: float = CoordinatorConfig.plan_seconds
    replan_seconds: float = CoordinatorConfig.replan_seconds
    seed: int = CoordinatorConfig.seed
    status_timeout_s: float = CoordinatorConfig.status_timeout_s
    startup_timeout_s: float = CoordinatorConfig.startup_timeout_s
    """How long the run waits for every vehicle to come up."""
    run_timeout_s: float | None = None  # None: from the plans (fleet.coordinator.CoordinatorConfig)
    time_scale: float = CoordinatorConfig.time_scale  # simulated s per wall s of the rovers (progress windows)
    zenoh_listen: tuple[str, ...] | None = None  # None: not given (a default applies); (): listen nowhere
    zenoh_connect: tuple[str, ...] = ()
    zenoh_config: str | None = None
    zenoh_lease_ms: int | None = None   # None: the config file's, else the Zenoh settings' default
    zenoh_mode: str | None = None       # None: the config file's, else peer
    zenoh_namespace: str | None = None
    cell_m: float | None = None         # plan on coarser cells (as mtusp plan --cell)
    vehicle_model: VehicleModel = VehicleModel()
    keep_params: bool = False           # leave the autopilots' navigation parameters alone
    separation_m: float = DEFAULT_SEPARATION_M  # gap between the bodies every plan keeps (first plan and replans)
    keep_out: str | None = None         # a keep-out file (docs/fences.md), relative to the scenario
    fence: str = "hold"                 # FENCE_ACTION of the autopilots' fence from it; "off": no fence
    base_dir: Path = field(default=Path("."), compare=False)

    def coordinator_config(self):
        """The coordinator's tuning from the ``[planner]`` table; ``[vehicle] separation_m`` is the gap both the
        plans (holds) and the live separation keep."""
        from fleet.separation import SeparationConfig

        return CoordinatorConfig(sensor_range_m=self.sensor_range_m, alpha=self.alpha,
                                 plan_seconds=self.plan_seconds, replan_seconds=self.replan_seconds,
                                 seed=self.seed, status_timeout_s=self.status_timeout_s,
                                 startup_timeout_s=self.startup_timeout_s, run_timeout_s=self.run_timeout_s,
                                 time_scale=self.time_scale, separation_m=self.separation_m,
                                 separation=SeparationConfig(separation_m=self.separation_m),
                                 keep_out=self.keep_out_zones(), fence=self.fence if self.keep_out else "off")

    def zenoh_settings(self, *, listen: tuple[str, ...] = (), connect: tuple[str, ...] = (),
                       config_file: str | None = None, lease_ms: int | None = None, mode: str | None = None,
                       namespace: str | None = None, keep_alive: int | None = None,
                       default_listen: tuple[str, ...] = ()):
        """The coordinator's Zenoh settings: the command line overrides the ``[zenoh]`` table, which
        overrides the config file it names. ``default_listen`` applies only when neither gives a
        listen list and no router is configured (no ``connect``, no config file): a coordinator
        behind routers listens on nothing unless told."""
        from fleet.zconfig import ZenohSettings

        connect = tuple(connect) or self.zenoh_connect
        config = config_file or self.zenoh_config
        if config and not Path(config).is_absolute() and (self.base_dir / config).exists():
            config = str(self.base_dir / config)
        if listen:
            chosen = tuple(listen)
        elif self.zenoh_listen is not None:
            chosen = self.zenoh_listen
        else:
            chosen = () if (connect or config) else tuple(default_listen)
        return ZenohSettings(listen=chosen, connect=connect, config_file=config,
                             lease_ms=lease_ms if lease_ms is not None else self.zenoh_lease_ms,
                             keep_alive=keep_alive, mode=mode or self.zenoh_mode,
                             namespace=namespace or self.zenoh_namespace)

    def load_area(self):
        """The map as planned: read, inflated by the robot radius, coarsened to ``cell_m``."""
        import mtusp.maps

        m = self.vehicle_model
        return mtusp.maps.load_map(str(self.map_path()), resolution_m=self.resolution_m,
                                   robot_radius_m=m.robot_radius_m, cell_m=self.cell_m, keep_out=self.keep_out_zones(),
                                   keep_out_margin_m=m.robot_radius_m + m.clearance_m)

    def keep_out_zones(self):
        """The ``keep_out`` file's zones in map metres (lat/lon placed by ``[origin]``); none without one."""
        from mtusp.zones import KeepOut

        if not self.keep_out:
            return KeepOut()
        from mission_io.errors import MissionFileError
        from mission_io.geodesy import GeoFrame
        from mission_io.keepout_file import read_keep_out

        path = Path(self.keep_out)
        if not path.is_absolute() and (self.base_dir / path).exists():
            path = self.base_dir / path
        frame = GeoFrame(self.origin_lat_deg, self.origin_lon_deg, self.origin_alt_m, self.bearing_deg)
        try:
            return read_keep_out(path, frame)
        except MissionFileError as exc:
            raise ScenarioError(f"scenario: keep_out: {exc}") from None

    def map_path(self) -> Path:
        import mtusp.maps

        p = Path(self.map)
        if not p.is_absolute():
            q = self.base_dir / p
            if q.exists():
                return q
        if p.exists():
            return p
        try:
            return mtusp.maps.bundled_map(self.map)
        except (ValueError, LookupError, OSError):
            raise ScenarioError(f"scenario map {self.map!r} is neither a file nor a bundled map") from None


# Every key a scenario may hold, table by table: anything else is a typo, and an error.
_KNOWN = {
    "": ("map", "resolution_m", "origin", "planner", "vehicle", "zenoh", "vehicles", "keep_out", "fence"),
    "origin.": ("lat_deg", "lon_deg", "alt_m", "bearing_deg"),
    "planner.": ("sensor_range_m", "alpha", "plan_seconds", "replan_seconds", "seed", "status_timeout_s",
                 "startup_timeout_s",
                 "run_timeout_s", "cell_m", "time_scale"),
    "vehicle.": ("steering", "turn_radius_m", "speed_m_s", "robot_radius_m", "clearance_m", "view_margin_m",
                 "keep_params", "max_speed_m_s", "separation_m"),
    "zenoh.": ("listen", "connect", "config", "lease_ms", "mode", "namespace"),
    "vehicles[].": ("id", "url", "sysid", "flavour", "bridge"),
}



def _flavour(text: str, where: str) -> Flavour:
    """A vehicle's ``flavour`` (mission_io.flavour), an unknown one refused naming the vehicle."""
    from mission_io.errors import MissionInputError

    try:
        return Flavour(text)
    except MissionInputError as exc:
        raise ScenarioError(f"scenario: {where}{exc}") from None

def _check_keys(table, where: str) -> None:
    import difflib

    if not isinstance(table, dict):
        raise ScenarioError(f"scenario: {where.rstrip('.') or 'the file'} must be a table")
    known = _KNOWN[re.sub(r"\[\d+\]", "[]", where)]
    for key in table:
        if key not in known:
            near = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else f" (known: {', '.join(known)})"
            raise ScenarioError(f"scenario: unknown key {where}{key}{hint}")


def _get(table: dict, name: str, kind, where: str, default=...):
    if name not in table:
        if default is ...:
            raise ScenarioError(f"scenario: {where}{name} is missing")
        return default
    value = table[name]
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise ScenarioError(f"scenario: {where}{name} = {value!r} is not a {kind.__name__}")
    return value


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; errors name the field."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {str(path)!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {str(path)!r} is not valid TOML: {exc}") from None
    return scenario_from_dict(data, path.parent)


def scenario_from_dict(data: dict, base_dir: Path = Path(".")) -> Scenario:
    _check_keys(data, "")
    origin = data.get("origin")
    if not isinstance(origin, dict):
        raise ScenarioError("scenario: [origin] table with lat_deg, lon_deg is missing")
    planner = data.get("planner", {})
    zen = data.get("zenoh", {})
    veh = data.get("vehicle", {})
    for table, where in ((origin, "origin."), (planner, "planner."), (zen, "zenoh."), (veh, "vehicle.")):
        _check_keys(table, where)
    vehicles = _vehicles(data.get("vehicles"))
    return Scenario(
        map=_get(data, "map", str, ""),
        resolution_m=_get(data, "resolution_m", float, "", None),
        cell_m=_get(planner, "cell_m", float, "planner.", None),
        vehicle_model=_vehicle_model(veh),
        keep_params=_get(veh, "keep_params", bool, "vehicle.", False),
        separation_m=_separation(veh),
        origin_lat_deg=_get(origin, "lat_deg", float, "origin."),
        origin_lon_deg=_get(origin, "lon_deg", float, "origin."),
        origin_alt_m=_get(origin, "alt_m", float, "origin.", 0.0),
        bearing_deg=_get(origin, "bearing_deg", float, "origin.", 90.0),
        sensor_range_m=_get(planner, "sensor_range_m", float, "planner."),
        alpha=_get(planner, "alpha", float, "planner.", getattr(Scenario, "alpha")),
        plan_seconds=_get(planner, "plan_seconds", float, "planner.", getattr(Scenario, "plan_seconds")),
        replan_seconds=_get(planner, "replan_seconds", float, "planner.", getattr(Scenario, "replan_seconds")),
        seed=_get(planner, "seed", int, "planner.", getattr(Scenario, "seed")),
        status_timeout_s=_get(planner, "status_timeout_s", float, "planner.", getattr(Scenario, "status_timeout_s")),
        startup_timeout_s=_get(planner, "startup_timeout_s", float, "planner.", getattr(Scenario, "startup_timeout_s")),
        run_timeout_s=_get(planner, "run_timeout_s", float, "planner.", None),
        time_scale=_get(planner, "time_scale", float, "planner.", getattr(Scenario, "time_scale")),
        zenoh_listen=_opt_tuple(_get(zen, "listen", list, "zenoh.", None)),
        zenoh_connect=tuple(_get(zen, "connect", list, "zenoh.", [])),
        zenoh_config=_get(zen, "config", str, "zenoh.", None),
        zenoh_lease_ms=_get(zen, "lease_ms", int, "zenoh.", None),
        zenoh_mode=_zenoh_choice(zen, "mode", ("peer", "client")),
        zenoh_namespace=_namespace(zen),
        vehicles=vehicles, base_dir=Path(base_dir),
        keep_out=_get(data, "keep_out", str, "", None), fence=_fence(data),
    )


def _vehicles(raw_vehicles) -> tuple[VehicleEntry, ...]:
    """The ``[[vehicles]]`` entries, checked."""
    if not isinstance(raw_vehicles, list) or not raw_vehicles:
        raise ScenarioError("scenario: at least one [[vehicles]] entry is needed")
    vehicles = []
    for i, v in enumerate(raw_vehicles):
        where = f"vehicles[{i}]."
        _check_keys(v, where)
        vid = _get(v, "id", str, where)
        try:
            keys.check_vehicle_id(vid)
        except ValueError as exc:
            raise ScenarioError(f"scenario: {where}id: {exc}") from None
        bridge = _get(v, "bridge", str, where, "local")
        if bridge not in ("local", "remote"):
            raise ScenarioError(f"scenario: {where}bridge = {bridge!r} must be 'local' or 'remote'")
        url = _get(v, "url", str, where, None)
        if url is not None:
            from mission_io.errors import LinkError
            from mission_io.link import normalize_url

            try:
                url = normalize_url(url)
            except LinkError as exc:
                raise ScenarioError(f"scenario: {where}url: {exc}") from None
        if bridge == "local" and url is None:
            raise ScenarioError(f"scenario: {where}url is missing (or set bridge = 'remote')")
        vehicles.append(VehicleEntry(vid, url if bridge == "local" else None, _get(v, "sysid", int, where, 1),
                                     _flavour(_get(v, "flavour", str, where, DEFAULT_FLAVOUR.value), where)))
    ids = [v.id for v in vehicles]
    if len(set(ids)) != len(ids):
        raise ScenarioError(f"scenario: vehicle ids {ids} are not distinct")
    return tuple(vehicles)


def _fence(data: dict) -> str:
    value = _get(data, "fence", str, "", "hold")
    if value not in ("hold", "rtl", "report", "off"):
        raise ScenarioError(f"scenario: fence = {value!r} must be 'hold', 'rtl', 'report' or 'off'")
    return value


def _opt_tuple(value):
    return None if value is None else tuple(str(v) for v in value)


def _zenoh_choice(table: dict, name: str, choices: tuple[str, ...]):
    value = _get(table, name, str, "zenoh.", None)
    if value is not None and value not in choices:
        raise ScenarioError(f"scenario: zenoh.{name} = {value!r} must be one of {', '.join(choices)}")
    return value


def _namespace(table: dict):
    value = _get(table, "namespace", str, "zenoh.", None)
    if value is not None:
        try:
            keys.check_namespace(value)
        except ValueError as exc:
            raise ScenarioError(f"scenario: zenoh.namespace: {exc}") from None
    return value


def _separation(table: dict) -> float:
    value = _get(table, "separation_m", float, "vehicle.", DEFAULT_SEPARATION_M)
    if not (math.isfinite(value) and value >= 0):
        raise ScenarioError(f"scenario: vehicle.separation_m = {value!r} must be a finite number >= 0")
    return value


def _vehicle_model(table: dict) -> VehicleModel:
    """The ``[vehicle]`` table: what the paths are made for (the plan's vehicle block)."""
    where = "vehicle."
    kwargs = {"steering": _get(table, "steering", str, where, Steering.SKID.value),
              "turn_radius_m": _get(table, "turn_radius_m", float, where, None),
              "speed_m_s": _get(table, "speed_m_s", float, where, VehicleModel().speed_m_s),
              "robot_radius_m": _get(table, "robot_radius_m", float, where, VehicleModel().robot_radius_m),
              "clearance_m": _get(table, "clearance_m", float, where, VehicleModel().clearance_m),
              "view_margin_m": _get(table, "view_margin_m", float, where, None)}   # None: the waypoint radius
    from mtusp.limits import check_vehicle_limits

    try:
        model = rover_model(**kwargs)
        check_vehicle_limits(model, _get(table, "max_speed_m_s", float, where, None))
        return model
    except PlanInputError as exc:
        raise ScenarioError(f"scenario: [vehicle]: {exc}") from None
