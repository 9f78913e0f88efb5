"""What one mock rover is: identity, link, driving model and faults.

A :class:`RoverSpec` is validated once, when built, and travels to the rover
process as JSON (``python -m fleet.mock --spec ...``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

from fleet.mock.errors import MockSpecError
from fleet.mock.flavours import personality_of
from fleet.mock.personality import Flavour, Personality

UPLOAD_COMMITS = ("atomic", "in_place")
FRAMES = (None, "car", "skid")
# Environment variable carrying the hex signing key to a rover process (not in argv).
KEY_ENV = "MTUSP_MOCK_SIGNING_KEY"


@dataclass(frozen=True)
class RoverSpec:
    """One simulated ground rover.

    Times ending in ``_s`` are simulated seconds unless the field says "wall".
    """

    sysid: int
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float = 0.0
    flavour: Flavour = Flavour.ARDUPILOT
    """The autopilot it plays (a :class:`~fleet.mock.personality.Flavour` or its string)."""
    speed_m_s: float | None = None
    """WP_SPEED and CRUISE_SPEED; None: the frame's default (see ``frame``)."""
    time_scale: float = 1.0
    acceptance_radius_m: float | None = None
    """WP_RADIUS; None: the frame's default."""
    frame: str | None = None
    """"car" (SITL MODEL=rover: car steering, WP_SPEED 5, WP_RADIUS 3), "skid" (MODEL=rover-skid:
    SERVO1/3_FUNCTION 73/74, WP_SPEED 3, WP_RADIUS 3) or None: skid steering, 2 m/s, 1 m."""
    battery_s: float = 3600.0
    """Seconds of driving (simulated time) from full to empty."""
    heading_deg: float = 0.0
    max_items: int = 700
    """Largest mission (items incl. home) the rover stores; larger counts get MAV_MISSION_NO_SPACE."""
    upload_commit: str | None = None
    """None: the flavour's own (ArduPilot "in_place", PX4 "atomic").
    "in_place": ArduPilot's storage: MISSION_COUNT truncates and items overwrite as they arrive, so an
    abandoned or refused upload leaves a mix of new and old items.
    "atomic": an unfinished upload keeps the previous mission whole (PX4)."""
    upload_item_interval_ms: float = 20.0
    """Simulated milliseconds between an item arriving and the request for the next (ArduPilot asks
    for one item per GCS loop, about 20 ms an item). The wall pace is this over ``time_scale``, as
    ArduPilot SITL's is at SPEEDUP (measured, 71 items: 40.6, 10.9 and 5.7 ms an item at SPEEDUP
    1, 5 and 10 on a loaded 2-core machine). Tests not about pace set it lower."""
    ekf_ready_s: float = 0.0
    """Wall seconds after start until GPS fix and EKF position (SITL: 10-40 s after boot). Before
    that: mode INITIALISING for the first part (at most 2.5 s), uploads refused NO_SPACE, AUTO and
    arming refused, the SYS_STATUS prearm bit unhealthy, no HOME_POSITION. 0: ready at once."""
    mission_start_restarts: bool = False
    """Not ArduPilot: MAV_CMD_MISSION_START restarts the mission at item 1 even when already in AUTO.
    ArduPilot Rover treats MISSION_START as "set mode AUTO", which changes nothing in AUTO (also
    after "Mission Complete" or a new upload). For clients not yet doing HOLD, set current, AUTO."""
    # --- faults -------------------------------------------------------------
    drop_at_s: float | None = None
    """Wall-clock seconds after start at which all output stops (a power loss the host survives)."""
    loss: float = 0.0
    """Probability that a message is lost, each direction independently."""
    loss_seed: int = 0
    latency_ms: float = 0.0
    """One-way delay added to every message, each direction (wall clock)."""
    refuse_next_upload: bool = False
    """The next MISSION_COUNT is answered with MISSION_ACK MAV_MISSION_DENIED."""
    robot_radius_m: float = 0.3
    """The rover's body, a disc of this radius: two rovers of one fleet whose discs touch collide
    (:mod:`fleet.mock.collision`; only rovers started together with contact on, as ``mtusp mock-fleet``)."""
    stuck_at_s: float | None = None
    """Wall-clock seconds after start from which the rover makes no progress (wheels stuck): it
    stays armed, in its mode and heartbeating, the mission stays active, the position stays put."""
    drain_fast_at_s: float | None = None
    """A battery fault: from this many wall-clock seconds after start the battery drains
    ``drain_fast_factor`` times as fast while driving (a failing cell); None: never."""
    drain_fast_factor: float = 10.0
    speed_factor: float = 1.0
    """A slow rover (a dragging wheel, a worn drive): it drives at this fraction (0 < f <= 1) of the
    speed it is set to, and so arrives late wherever it goes; 1: as set."""

    def __post_init__(self) -> None:
        if not isinstance(self.sysid, int) or not 1 <= self.sysid <= 250:
            raise MockSpecError(f"sysid={self.sysid!r} must be an integer in 1..250")
        if not (math.isfinite(self.home_lat_deg) and -90.0 <= self.home_lat_deg <= 90.0):
            raise MockSpecError(f"home_lat_deg={self.home_lat_deg!r} must be in -90..90")
        if not (math.isfinite(self.home_lon_deg) and -180.0 <= self.home_lon_deg <= 180.0):
            raise MockSpecError(f"home_lon_deg={self.home_lon_deg!r} must be in -180..180")
        if not math.isfinite(self.home_alt_m):
            raise MockSpecError(f"home_alt_m={self.home_alt_m!r} must be finite")
        personality = personality_of(self.flavour)   # unknown: MockSpecError; resolved here, once
        object.__setattr__(self, "flavour", personality.flavour)
        object.__setattr__(self, "_personality", personality)   # not a field: not in the spec's JSON
        if self.upload_commit is not None and self.upload_commit not in UPLOAD_COMMITS:
            raise MockSpecError(f"upload_commit={self.upload_commit!r} must be None or one of "
                                f"{', '.join(UPLOAD_COMMITS)}")
        if self.upload_commit is not None and self.upload_commit not in self.personality.upload_commits:
            raise MockSpecError(f"upload_commit={self.upload_commit!r} is not {self.flavour}'s storage; it commits "
                                f"{' or '.join(self.personality.upload_commits)}")
        if self.frame not in FRAMES:
            raise MockSpecError(f"frame={self.frame!r} must be one of {', '.join(map(str, FRAMES))}")
        for name in ("speed_m_s", "time_scale", "acceptance_radius_m", "battery_s", "robot_radius_m"):
            value = getattr(self, name)
            if value is None and name in ("speed_m_s", "acceptance_radius_m"):
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise MockSpecError(f"{name}={value!r} must be a finite number > 0")
        if not isinstance(self.max_items, int) or self.max_items < 1:
            raise MockSpecError(f"max_items={self.max_items!r} must be an integer >= 1")
        if not (math.isfinite(self.speed_factor) and 0.0 < self.speed_factor <= 1.0):
            raise MockSpecError(f"speed_factor={self.speed_factor!r} must be in (0, 1]")
        if self.drain_fast_at_s is not None and not (math.isfinite(self.drain_fast_at_s) and self.drain_fast_at_s >= 0):
            raise MockSpecError(f"drain_fast_at_s={self.drain_fast_at_s!r} must be None or >= 0")
        if not (math.isfinite(self.drain_fast_factor) and self.drain_fast_factor >= 1.0):
            raise MockSpecError(f"drain_fast_factor={self.drain_fast_factor!r} must be >= 1")
        if self.stuck_at_s is not None and not (math.isfinite(self.stuck_at_s) and self.stuck_at_s >= 0):
            raise MockSpecError(f"stuck_at_s={self.stuck_at_s!r} must be None or >= 0")
        if self.drop_at_s is not None and not (math.isfinite(self.drop_at_s) and self.drop_at_s >= 0):
            raise MockSpecError(f"drop_at_s={self.drop_at_s!r} must be None or >= 0")
        if not (0.0 <= self.loss < 1.0):
            raise MockSpecError(f"loss={self.loss!r} must be in [0, 1)")
        if not (math.isfinite(self.latency_ms) and self.latency_ms >= 0):
            raise MockSpecError(f"latency_ms={self.latency_ms!r} must be >= 0")
        for name in ("upload_item_interval_ms", "ekf_ready_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise MockSpecError(f"{name}={value!r} must be a finite number >= 0")

    @property
    def commit(self) -> str:
        """The upload commit in effect: ``upload_commit`` or the flavour's own."""
        if self.upload_commit is not None:
            return self.upload_commit
        return self.personality.upload_commit

    @property
    def personality(self) -> Personality:
        """What the rover does as its flavour's autopilot (resolved once, when the spec was made)."""
        return self._personality

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), separators=(",", ":"))

    @classmethod
    def from_dict(cls, data: dict) -> "RoverSpec":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise MockSpecError(f"unknown rover spec field(s): {', '.join(sorted(unknown))}")
        return cls(**data)


def load_signing_key(path: str | Path) -> bytes:
    """The 32-byte MAVLink 2 signing key stored in ``path``.

    Accepted forms: exactly 32 raw bytes; a 64-digit hex string; or any other
    text, taken as a passphrase whose SHA-256 is the key (what MAVProxy's
    ``signing setup <passphrase>`` does). Surrounding whitespace is ignored in
    the text forms.
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MockSpecError(f"signing key file {path}: {exc.strerror or exc}") from exc
    return signing_key_from_bytes(raw, name=str(path))


def signing_key_from_bytes(raw: bytes, name: str = "signing key") -> bytes:
    """See :func:`load_signing_key`; ``raw`` is the file's content."""
    if len(raw) == 32:
        return bytes(raw)
    try:
        text = raw.decode("utf-8").strip()
    except UnicodeDecodeError as exc:
        raise MockSpecError(f"{name}: neither 32 raw bytes nor UTF-8 text ({len(raw)} bytes)") from exc
    if not text:
        raise MockSpecError(f"{name}: empty key")
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode("utf-8")).digest()
