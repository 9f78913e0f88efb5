"""How often a rover sends each telemetry message: stream groups and per-message intervals.

ArduPilot sends telemetry in stream groups whose rates a ground station sets with
REQUEST_DATA_STREAM (the SRn_* parameters); SET_MESSAGE_INTERVAL overrides one message,
and interval 0 hands it back to its group's rate. Rover 4.7 SITL streams every group at
1 Hz until asked otherwise, so a client that needs faster positions must ask. PX4 ignores
REQUEST_DATA_STREAM and streams positions at 5 Hz on its own (BATTERY_STATUS at 0.5 Hz). The
heartbeat is not a stream: 1 Hz always. Measured on Rover 4.7 SITL: SYS_STATUS and GPS_RAW_INT
follow EXTENDED_STATUS, BATTERY_STATUS and EKF_STATUS_REPORT follow EXTRA3 (REQUEST_DATA_STREAM
of either at 4 Hz quickens exactly those), each at 1 Hz on a fresh link.
"""

from __future__ import annotations

from fleet.mock.personality import Personality

HEARTBEAT = 0
MAV_DATA_STREAM_ALL = 0
MIN_INTERVAL_S = 0.02

# MAV_DATA_STREAM id -> the message ids the mock sends in it (Rover's GCS_MAVLINK stream lists)
STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    2: (1, 24, 42, 62),     # EXTENDED_STATUS: SYS_STATUS, GPS_RAW_INT, MISSION_CURRENT, NAV_CONTROLLER_OUTPUT
    6: (32, 33),            # POSITION: LOCAL_POSITION_NED, GLOBAL_POSITION_INT
    10: (30,),              # EXTRA1: ATTITUDE
    12: (147, 193),         # EXTRA3: BATTERY_STATUS, EKF_STATUS_REPORT (PX4: BATTERY_STATUS alone)
}
_GROUP_OF = {msg_id: group for group, ids in STREAM_GROUPS.items() for msg_id in ids}



class Streams:
    """Stream rates and due times of one rover (wall clock)."""

    def __init__(self, personality: Personality, now_s: float) -> None:
        self.personality = personality
        self.flavour = self.personality.flavour
        self.group_hz: dict[int, float] = dict(self.personality.stream_rates_hz)
        self.override: dict[int, float | None] = {}     # msg id -> interval s (None: off)
        self._due: dict[int, float] = {msg_id: now_s for msg_id in self.messages()}

    def messages(self) -> list[int]:
        return [HEARTBEAT, *_GROUP_OF, *(m for m in self.override if m not in _GROUP_OF)]

    def interval_s(self, msg_id: int) -> float | None:
        """Seconds between two sends of ``msg_id``; None when it is not sent unprompted."""
        if msg_id == HEARTBEAT:
            return 1.0
        if msg_id in self.override:
            return self.override[msg_id]
        group = _GROUP_OF.get(msg_id)
        hz = self.group_hz.get(group, 0.0) if group is not None else 0.0
        return 1.0 / hz if hz > 0 else None

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> None:
        """SET_MESSAGE_INTERVAL: < 0 off, 0 back to the group's rate, else that interval."""
        if interval_us < 0:
            self.override[msg_id] = None
        elif interval_us == 0:
            self.override.pop(msg_id, None)
        else:
            self.override[msg_id] = max(interval_us / 1e6, MIN_INTERVAL_S)
        self._due[msg_id] = now_s

    def request_data_stream(self, stream_id: int, rate_hz: float, start: bool, now_s: float) -> None:
        """REQUEST_DATA_STREAM (ArduPilot only): set a group's rate (0 or stop: off)."""
        if not self.personality.obeys_request_data_stream:
            return
        groups = list(STREAM_GROUPS) if stream_id == MAV_DATA_STREAM_ALL else (
            [stream_id] if stream_id in STREAM_GROUPS else [])
        for group in groups:
            self.group_hz[group] = float(rate_hz) if start and rate_hz > 0 else 0.0
            for msg_id in STREAM_GROUPS[group]:
                self._due[msg_id] = now_s

    def due(self, now_s: float, slow: float) -> tuple[list[int], float]:
        """(messages to send now, next due time); stream intervals are ``slow`` times longer."""
        send: list[int] = []
        next_s = now_s + 1.0
        for msg_id in self.messages():
            interval = self.interval_s(msg_id)
            if interval is None:
                continue
            if msg_id != HEARTBEAT:
                interval *= slow
            due = self._due.get(msg_id, now_s)
            if due <= now_s + 1e-4:
                send.append(msg_id)
                due = max(due + interval, now_s + interval * 0.5)
                self._due[msg_id] = due
            next_s = min(next_s, due)
        return send, next_s
