"""A small pymavlink ground station for tests that run on the mock rover and on SITL alike.

Every message it receives is kept (``seen``), so a test can look at the STATUSTEXTs that
arrived while it waited for something else; every wait is bounded.
"""

from __future__ import annotations

import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")

from tests.sitl.harness import connect  # noqa: E402

GCS_SYSID = 245
REQUEST_TYPES = ("MISSION_REQUEST", "MISSION_REQUEST_INT")


class Gcs:
    """A ground station talking to one vehicle (system ``target``, component 1) on ``url``."""

    def __init__(self, url: str, target: int = 1, sysid: int = GCS_SYSID) -> None:
        self.conn = connect(url, source_system=sysid)
        self.mav = self.conn.mav
        self.target = target
        self.seen: list = []
        self.mav.heartbeat_send(6, 8, 0, 0, 0)

    def close(self) -> None:
        self.conn.close()

    # ------------------------------------------------------------------ receive
    def recv(self, types, timeout: float = 3.0, cond=None):
        """The next message of ``types`` from the vehicle satisfying ``cond``; None after ``timeout``."""
        types = (types,) if isinstance(types, str) else tuple(types)
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=min(left, 0.1))
            if msg is None:
                continue
            self.seen.append(msg)
            if msg.get_srcSystem() != self.target or msg.get_type() not in types:
                continue
            if cond is None or cond(msg):
                return msg

    def collect(self, types, seconds: float) -> list:
        out, deadline = [], time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return out
            msg = self.recv(types, left)
            if msg is not None:
                out.append(msg)

    def mark(self) -> int:
        """A position in ``seen``, for :meth:`texts`."""
        return len(self.seen)

    def texts(self, since: int = 0) -> list[str]:
        return [m.text for m in self.seen[since:] if m.get_type() == "STATUSTEXT"
                and m.get_srcSystem() == self.target]

    def drain(self, seconds: float = 0.05) -> None:
        self.collect((), seconds)

    # ------------------------------------------------------------------ commands
    def command(self, command: int, *params: float, timeout: float = 3.0):
        """COMMAND_LONG; its COMMAND_ACK or None."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self.mav.command_long_send(self.target, 1, command, 0, *p)
        return self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command)

    def result(self, command: int, *params: float, timeout: float = 3.0) -> int | None:
        ack = self.command(command, *params, timeout=timeout)
        return None if ack is None else ack.result

    def set_mode(self, custom_mode: int) -> int | None:
        return self.result(176, 1, custom_mode)

    def heartbeat_in(self, custom_mode: int, timeout: float = 5.0):
        return self.recv("HEARTBEAT", timeout, cond=lambda m: m.custom_mode == custom_mode)

    def param(self, name: str, timeout: float = 3.0):
        self.mav.param_request_read_send(self.target, 1, name.encode(), -1)
        return self.recv("PARAM_VALUE", timeout, cond=lambda m: m.param_id == name)

    def set_param(self, name: str, value: float, kind: int = 9, timeout: float = 3.0):
        self.mav.param_set_send(self.target, 1, name.encode(), value, kind)
        return self.recv("PARAM_VALUE", timeout, cond=lambda m: m.param_id == name)

    # ------------------------------------------------------------------ missions
    def item(self, seq: int, lat_deg: float, lon_deg: float, *, frame: int = 6, command: int = 16,
             params=(0.0, 0.0, 0.0, 0.0), z: float = 0.0):
        return self.mav.mission_item_int_encode(self.target, 1, seq, frame, command, 0, 1, *params,
                                                int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), z, 0)

    def waypoints(self, home: tuple[float, float], n: int, *, north_m: float = 5.0, east_m: float = 0.0) -> list:
        """Item 0 (home placeholder) and n - 1 waypoints ``north_m`` / ``east_m`` apart from home."""
        lat, lon = home
        dlat = north_m / 111_195.0
        dlon = east_m / (111_195.0 * math.cos(math.radians(lat)))
        return [self.item(i, lat + i * dlat, lon + i * dlon) for i in range(n)]

    def upload(self, items: list, timeout: float = 10.0, answer=None) -> tuple[int | None, list]:
        """MISSION_COUNT, then answer every request (``answer(seq)`` may pick another item);
        (MISSION_ACK type or None on timeout, the requests seen)."""
        self.mav.mission_count_send(self.target, 1, len(items), 0)
        requests: list = []
        deadline = time.monotonic() + timeout
        while True:
            msg = self.recv(REQUEST_TYPES + ("MISSION_ACK",), deadline - time.monotonic())
            if msg is None:
                return None, requests
            if msg.get_type() == "MISSION_ACK":
                return msg.type, requests
            requests.append(msg)
            seq = msg.seq if answer is None else answer(msg.seq)
            if seq is not None:
                self.mav.send(items[seq])

    def count(self, timeout: float = 3.0) -> int | None:
        self.mav.mission_request_list_send(self.target, 1, 0)
        msg = self.recv("MISSION_COUNT", timeout)
        return None if msg is None else msg.count

    def download(self, timeout: float = 3.0) -> list | None:
        n = self.count(timeout)
        if n is None:
            return None
        out = []
        for seq in range(n):
            self.mav.mission_request_int_send(self.target, 1, seq, 0)
            item = self.recv("MISSION_ITEM_INT", timeout, cond=lambda m, s=seq: m.seq == s)
            if item is None:
                return None
            out.append(item)
        self.mav.mission_ack_send(self.target, 1, 0, 0)
        return out

    def clear(self, timeout: float = 3.0) -> int | None:
        self.mav.mission_clear_all_send(self.target, 1, 0)
        msg = self.recv("MISSION_ACK", timeout)
        return None if msg is None else msg.type
