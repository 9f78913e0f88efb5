"""What sets one autopilot flavour of the mock rover apart: its :class:`Flavour` and its :class:`Personality`.

The mock shares no code with ``mission_io`` (each checks the other), so it has its own flavour
type. A :class:`Personality` is a frozen record of everything the mock does differently per
autopilot: the numbers it reports, its mode tables, its mission storage and protocol, the
STATUSTEXT wordings, its parameter table and its stream rates. The rover and its parts read it
instead of comparing flavour strings. One module per flavour fills it in
(:mod:`fleet.mock.flavours.ardupilot`, :mod:`fleet.mock.flavours.px4`); the registry is
:mod:`fleet.mock.flavours`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Callable

from fleet.mock.errors import MockSpecError

# MAV_PARAM_TYPE: how a parameter's value travels (a flavour's table gives one per name)
MAV_PARAM_TYPE_INT8 = 2
MAV_PARAM_TYPE_INT16 = 4
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


class Flavour(StrEnum):
    """The autopilots the mock can be; a member equals its string ("ardupilot", "px4")."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"


def parse_flavour(value: object) -> Flavour:
    """``value`` as a :class:`Flavour`; an unknown one raises :class:`MockSpecError` naming it."""
    try:
        return Flavour(value)
    except ValueError:
        raise MockSpecError(f"flavour={value!r} must be one of {', '.join(Flavour)}") from None


@dataclass(frozen=True)
class Personality:
    """One autopilot as the mock plays it. Mode names are :mod:`fleet.mock.modes`'s."""

    flavour: Flavour
    # --- who it says it is
    autopilot_id: int
    """HEARTBEAT.autopilot (MAV_AUTOPILOT_*)."""
    sw_version: tuple[int, int, int, int]
    """AUTOPILOT_VERSION: (major, minor, patch, FIRMWARE_VERSION_TYPE)."""
    usb_product_id: int
    gps_fix_type: int
    """GPS_RAW_INT.fix_type once the rover has its position."""
    home_quaternion: tuple[float, float, float, float]
    sends_ekf_status: bool
    """EKF_STATUS_REPORT in the EXTRA3 stream."""
    system_status_by_mode: bool
    """HEARTBEAT.system_status from the mode (CALIBRATING booting, STANDBY in HOLD, else ACTIVE);
    False: STANDBY disarmed, ACTIVE armed."""
    # --- modes
    custom_mode: Callable[[str], int]
    """The HEARTBEAT custom_mode of an internal mode."""
    mode_from_custom: Callable[[int, int | None], str | None]
    """The internal mode of a custom_mode number (and a separate sub mode, if given); None: unknown."""
    base_mode: Callable[[str, bool], int]
    """The HEARTBEAT base_mode flags of (mode, armed)."""
    modes: tuple[str, ...]
    """The internal modes this autopilot has (a ground station can select all but boot_initialising)."""
    boot_mode: str
    boots_initialising: bool
    """Reports INITIALISING while it waits for its position (at most 2.5 s), then boot_mode."""
    set_mode_sub_mode: bool
    """MAV_CMD_DO_SET_MODE carries the sub mode in param3."""
    no_such_mode_text: str | None
    """STATUSTEXT (formatted with ``number``) and MAV_RESULT_FAILED for an unknown mode; None: UNSUPPORTED."""
    mode_change_failed_text: str | None
    armed_text: str
    disarmed_text: str
    home_at_arming: bool
    """Arming moves home to where the rover is."""
    # --- commands
    mission_start_is_auto: bool
    """MAV_CMD_MISSION_START is "set mode AUTO" and nothing more (else: AUTO and run from param1)."""
    change_speed_in_auto_only: bool
    """DO_CHANGE_SPEED refused (FAILED) outside AUTO and for a negative speed, 0 accepted unchanged;
    else accepted for a speed > 0 in any mode and DENIED otherwise."""
    guided_by_mission_item: bool
    """MISSION_ITEM(_INT) with current 2 (or 3) is a GUIDED target."""
    has_fence_and_rally: bool
    """Stores a geofence and rally points (mission types 1 and 2), and keeps to the fence."""
    fence_on: Callable[[Callable[[str], float]], bool]
    """Whether a stored fence acts, from its parameters (given as ``get(name) -> value``)."""
    fence_reaction: Callable[[Callable[[str], float]], tuple[str, ...] | None]
    """What a new breach does, from its parameters: the modes tried in turn (``()``: it only says so;
    None: it disarms)."""
    avoids_fence: bool
    """Keeps FENCE_MARGIN from a fence in the modes that drive themselves (ArduPilot's AC_Avoid with
    AVOID_ENABLE's fence bit)."""
    # --- mission storage and the mission protocol
    first_mission_index: int
    """The seq of the first mission item proper (MISSION_ITEM_REACHED, MISSION_CURRENT count from it)."""
    home_at_seq0: bool
    """Home is stored in slot 0, read back from there, and refused to be read past the end."""
    store_item: Callable
    """``items.store_*``: (result, stored item) for an uploaded item."""
    upload_commit: str
    """The storage's own upload commit: "in_place" or "atomic"."""
    upload_commits: tuple[str, ...]
    """The upload commits it can be given (``RoverSpec.upload_commit``)."""
    requests_items_as_int: bool
    """Requests items with MISSION_REQUEST_INT (else the deprecated float MISSION_REQUEST)."""
    upload_retry_s: float
    """Re-requests an item after this much silence."""
    upload_cancel_s: float
    """Cancels a stalled upload after this much silence."""
    upload_needs_position: bool
    """Refuses uploads (MAV_MISSION_NO_SPACE) before it has its position."""
    upload_done_text: str | None
    upload_timeout_text: str
    warns_float_request: bool
    """Once per sender: "got MISSION_REQUEST; use MISSION_REQUEST_INT!"."""
    clear_refused_while_running: bool
    current_skips_do_commands: bool
    """MISSION_CURRENT names the next nav command when the current item is a do-command."""
    mission_current_on_change: bool
    """Sends MISSION_CURRENT as soon as it changes (else on its stream tick only)."""
    # --- driving a mission
    nav_commands: frozenset[int]
    """The nav commands it executes; the others are skipped silently."""
    reports_do_items: bool
    """MISSION_ITEM_REACHED for do-commands too."""
    restarts_command_on_change: bool
    """A mission stored while driving restarts the command at the same index (with
    "Auto mission changed, restarted command"); else the mission restarts at the item uploaded current."""
    # --- parameters
    params: tuple[tuple[str, int], ...]
    """(name, MAV_PARAM_TYPE) in PARAM_REQUEST_LIST order."""
    params_bytewise: bool
    """An integer parameter's bytes travel in PARAM_VALUE's and PARAM_SET's float (PX4); else its value (ArduPilot)."""
    speed_params: tuple[str, ...]
    """The cruise speed: the first of these that is > 0 (the last at least 0.05 m/s)."""
    radius_param: str
    """The waypoint acceptance radius."""
    # --- telemetry streams
    stream_rates_hz: tuple[tuple[int, float], ...]
    """(MAV_DATA_STREAM group, Hz) on a fresh link."""
    obeys_request_data_stream: bool
