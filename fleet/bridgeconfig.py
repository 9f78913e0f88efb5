"""What one vehicle bridge needs (:class:`BridgeConfig`), checked when it is made."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from fleet import keys
from fleet.onend import DEFAULT_GRACE_S
from fleet.zconfig import ZenohSettings
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour

if TYPE_CHECKING:
    from mtusp.vehicle import VehicleModel

__all__ = ["BridgeConfig"]


@dataclass(frozen=True)
class BridgeConfig:
    """Everything one bridge needs. ``url`` is a pymavlink connection string."""

    vehicle: str
    url: str
    sysid: int
    origin_lat_deg: float
    origin_lon_deg: float
    origin_alt_m: float = 0.0
    bearing_deg: float = 90.0
    flavour: Flavour = DEFAULT_FLAVOUR
    status_hz: float = 5.0
    heartbeat_timeout_s: float = 1.5
    upload_timeout_s: float = 0.5  # per protocol step (mission_io resends up to 3 times)
    forward_mavlink: bool = True
    zenoh: ZenohSettings = ZenohSettings()
    vehicle_model: "VehicleModel | None" = None
    """The plans' :class:`mtusp.vehicle.VehicleModel`, told at the start: with one, before an upload the
    rover's navigation parameters are set as the assignment's plan needs (``mission_io.navsettings``), by the
    vehicle model the assignment carries, or by this one when it carries none (an older coordinator);
    None leaves them alone."""
    keep_params: bool = False
    """With a vehicle model: change no parameter, log a warning for each one that differs."""
    on_end: str = "hold"
    """What the rover does when its run ends (:mod:`fleet.onend`, :class:`mission_io.endings.OnEnd`)."""
    on_end_grace_s: float = DEFAULT_GRACE_S
    """How long the coordinator's liveliness token may be gone before the run counts as ended."""
    first_window: bool = True
    """A long mission of an ArduPilot rover (skid or car) goes up as a first window and the rest while it
    drives (:mod:`fleet.window`); False: every mission goes up whole before the start."""

    def __post_init__(self) -> None:
        keys.check_vehicle_id(self.vehicle)
        object.__setattr__(self, "flavour", Flavour(self.flavour))
        if not 1 <= int(self.sysid) <= 255:
            raise ValueError(f"sysid {self.sysid} must be 1..255")
        if not 0.5 <= self.status_hz <= 100:
            raise ValueError(f"status_hz {self.status_hz} must be between 0.5 and 100")
        if not self.heartbeat_timeout_s > 0:
            raise ValueError(f"heartbeat_timeout_s {self.heartbeat_timeout_s} must be > 0")
