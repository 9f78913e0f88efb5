"""Helpers of the SITL drive and fleet tests: a generated ROS map, the frame that puts a plan's
start on the SITL's home, a recorder of what the autopilot reports, and the figures of a drive.

Nothing here talks to a network except :class:`TrackRecorder` (a ``mission_io.MavLink`` on a
SITL TCP port, loopback).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# A 24 x 16 m hall on 0.1 m cells: walls round it and three free-standing boxes with passages of
# at least 3.5 m, so a car with a 1.2 m turning radius can drive round every one of them.
HALL_M = (24.0, 16.0)
HALL_RES_M = 0.1
BOXES_M = ((5.0, 4.0, 8.0, 10.0), (13.0, 8.0, 16.0, 12.5), (18.5, 2.0, 21.0, 5.5))  # x0, y0, x1, y1
WALL_M = 0.3


def hall_blocked() -> np.ndarray:
    """The hall's occupancy (True = obstacle), row 0 at the top as in the image."""
    return boxes_blocked(HALL_M, HALL_RES_M, BOXES_M, WALL_M)


def boxes_blocked(size_m: tuple[float, float], res_m: float, boxes_m, wall_m: float) -> np.ndarray:
    """A walled room of ``size_m`` with free-standing boxes (x0, y0, x1, y1) as an occupancy grid
    (True = obstacle), row 0 at the top as in the image."""
    w, h = (int(round(v / res_m)) for v in size_m)
    ys, xs = np.mgrid[0:h, 0:w]
    x = (xs + 0.5) * res_m
    y = (h - 1 - ys + 0.5) * res_m               # image row 0 is the top (largest y)
    blocked = (x < wall_m) | (x > size_m[0] - wall_m) | (y < wall_m) | (y > size_m[1] - wall_m)
    for x0, y0, x1, y1 in boxes_m:
        blocked |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return blocked


def write_hall(directory: Path) -> Path:
    """The hall as a ROS ``map_server`` map (PGM + YAML, origin 0,0); returns the YAML path."""
    return write_ros_map(directory, "hall", hall_blocked(), HALL_RES_M)


# A 50 x 30 m warehouse (issue 21): outer walls, a 4 m staging strip along the south wall, two
# blocks of north-south shelves (1 m deep, 2.5 m aisles) with a 3 m cross aisle between them; the
# northern block's aisles are dead ends (its shelves reach the north wall), two southern aisles are
# closed at the cross aisle (dead ends from the south), a pocket in the east wall and a column
# block. With a 0.3 m robot radius an aisle is 1.9 m wide for the robot's centre: a car with a
# 1 m turning radius cannot turn round in it.
WAREHOUSE_M = (50.0, 30.0)
WAREHOUSE_ORIGIN_M = (-1.0, -1.0)


def warehouse_blocked(resolution_m: float = 0.03) -> np.ndarray:
    """The warehouse's occupancy (True = obstacle), row 0 at the top; coordinates from its lower-left corner."""
    w, h = (int(round(v / resolution_m)) for v in WAREHOUSE_M)
    ys, xs = np.mgrid[0:h, 0:w]
    x = (xs + 0.5) * resolution_m
    y = (h - 1 - ys + 0.5) * resolution_m
    wall = 0.2
    blocked = (x < wall) | (x > WAREHOUSE_M[0] - wall) | (y < wall) | (y > WAREHOUSE_M[1] - wall)
    boxes = []
    for k in range(12):                          # shelves every 3.5 m from x = 4
        x0 = 4.0 + 3.5 * k
        boxes.append((x0, 5.0, x0 + 1.0, 14.5))   # southern block
        boxes.append((x0, 17.5, x0 + 1.0, WAREHOUSE_M[1]))  # northern block: up to the wall, dead ends
    boxes += [(12.0, 14.5, 15.5, 15.0), (33.0, 14.5, 36.5, 15.0)]  # two southern aisles closed at the top
    boxes += [(46.5, 4.0, WAREHOUSE_M[0], 12.0), (46.5, 14.5, WAREHOUSE_M[0], 22.0)]  # a pocket in the east wall
    boxes += [(24.0, 1.5, 25.0, 2.5)]            # a column in the staging strip
    for x0, y0, x1, y1 in boxes:
        blocked |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return blocked


def write_ros_map(directory: Path, name: str, blocked: np.ndarray, resolution_m: float,
                  origin_m: tuple[float, float] = (0.0, 0.0)) -> Path:
    """``blocked`` as a ROS ``map_server`` map (PGM + YAML); returns the YAML path."""
    directory.mkdir(parents=True, exist_ok=True)
    h, w = blocked.shape
    pixels = np.where(blocked, 0, 254).astype(np.uint8)
    (directory / f"{name}.pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + pixels.tobytes())
    yaml = directory / f"{name}.yaml"
    yaml.write_text(f"image: {name}.pgm\nresolution: {resolution_m}\norigin: [{origin_m[0]}, {origin_m[1]}, 0.0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml


def write_warehouse(directory: Path, resolution_m: float = 0.03) -> Path:
    """The warehouse as a ROS map (origin -1, -1: the map frame's (0, 0) is 1 m in from the corner)."""
    return write_ros_map(Path(directory), "warehouse", warehouse_blocked(resolution_m), resolution_m,
                         WAREHOUSE_ORIGIN_M)


def origin_for(home_lat_deg: float, home_lon_deg: float, alt_m: float, start_xy: tuple[float, float]):
    """The ``GeoFrame`` (x east) whose map point ``start_xy`` is the SITL home."""
    from mission_io.geodesy import GeoFrame

    here = GeoFrame(home_lat_deg, home_lon_deg, alt_m)
    lat, lon, _ = here.to_wgs84(-start_xy[0], -start_xy[1])
    return GeoFrame(float(lat), float(lon), alt_m)


def heading_deg(waypoints) -> float:
    """Compass heading of the first leg that has a length (map x east, y north)."""
    w = np.asarray(waypoints, dtype=float)
    for a, b in zip(w[:-1], w[1:]):
        d = b - a
        if np.hypot(*d) > 1e-6:
            return float(math.degrees(math.atan2(d[0], d[1])) % 360.0)
    return 0.0


@dataclass(frozen=True)
class Drive:
    """What one rover reported while it drove: positions (map frame), the last item reached, texts."""

    track_xy: np.ndarray
    reached: tuple[int, ...]
    texts: tuple[str, ...]
    complete: bool
    wall_s: float


class TrackRecorder:
    """Records GLOBAL_POSITION_INT, MISSION_ITEM_REACHED and STATUSTEXT of one autopilot."""

    def __init__(self, url: str, sysid: int, frame, rate_hz: float = 10.0) -> None:
        from mission_io.link import MavLink
        from mission_io.streams import MSG_GLOBAL_POSITION_INT, request_rates

        self.frame = frame
        self.sysid = sysid
        self.link = MavLink(url)
        self.link.wait_heartbeat(sysid, 10.0)
        self._lock = threading.Lock()
        self.latlon: list[tuple[float, float]] = []
        self.fixes: list[tuple[float, float, float, float]] = []
        """(monotonic s when it came, lat, lon, ground speed m/s from vx, vy) per GLOBAL_POSITION_INT."""
        self.modes: list[tuple[float, int]] = []
        """(monotonic s when it came, custom_mode) per autopilot HEARTBEAT."""
        self.reached: list[int] = []
        self.texts: list[str] = []
        self.complete = threading.Event()
        self._handle = self.link.subscribe(sysid, self._on)
        request_rates(self.link, sysid, {MSG_GLOBAL_POSITION_INT: rate_hz})
        self.t0 = time.monotonic()

    def _on(self, msg) -> None:
        kind = msg.get_type()
        with self._lock:
            if kind == "GLOBAL_POSITION_INT":
                self.latlon.append((msg.lat * 1e-7, msg.lon * 1e-7))
                self.fixes.append((time.monotonic(), msg.lat * 1e-7, msg.lon * 1e-7, math.hypot(msg.vx, msg.vy) / 100.0))
            elif kind == "HEARTBEAT" and msg.autopilot != 8:      # not MAV_AUTOPILOT_INVALID (a GCS)
                self.modes.append((time.monotonic(), int(msg.custom_mode)))
            elif kind == "MISSION_ITEM_REACHED":
                self.reached.append(int(msg.seq))
            elif kind == "STATUSTEXT":
                text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
                self.texts.append(text.rstrip("\x00"))
                if "Mission Complete" in text:
                    self.complete.set()

    def wait_reached(self, seq: int, timeout_s: float) -> bool:
        """Wait (wall seconds) until MISSION_ITEM_REACHED of ``seq`` or a later item came."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if self.reached and max(self.reached) >= seq:
                    return True
            time.sleep(0.02)
        return False

    def position_xy(self) -> tuple[float, float] | None:
        with self._lock:
            if not self.latlon:
                return None
            lat, lon = self.latlon[-1]
        x, y = self.frame.from_wgs84(lat, lon)
        return float(x), float(y)

    def fixes_xy(self, since_s: float = 0.0) -> list[tuple[float, float, float, float]]:
        """(monotonic s, x, y, ground speed m/s) of each position that came at or after ``since_s``."""
        with self._lock:
            got = [f for f in self.fixes if f[0] >= since_s]
        out = []
        for t, lat, lon, speed in got:
            x, y = self.frame.from_wgs84(lat, lon)
            out.append((t, float(x), float(y), speed))
        return out

    def mark(self) -> int:
        """How many positions are recorded so far (to cut the track later)."""
        with self._lock:
            return len(self.latlon)

    def result(self, since: int = 0) -> Drive:
        with self._lock:
            ll = np.asarray(self.latlon[since:], dtype=float).reshape(-1, 2)
            reached, texts = tuple(self.reached), tuple(self.texts)
        if len(ll):
            x, y = self.frame.from_wgs84(ll[:, 0], ll[:, 1])
            track = np.column_stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)])
        else:
            track = np.zeros((0, 2))
        return Drive(track, reached, texts, self.complete.is_set(), time.monotonic() - self.t0)

    def close(self) -> None:
        self.link.unsubscribe(self._handle)
        self.link.close()


def length_m(points) -> float:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def distance_to_polyline(points, polyline) -> np.ndarray:
    """Each point's distance (m) to the nearest point of the polyline (a single point: to it)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    poly = np.asarray(polyline, dtype=float).reshape(-1, 2)
    if len(poly) == 1:
        return np.hypot(pts[:, 0] - poly[0, 0], pts[:, 1] - poly[0, 1])
    a, b = poly[:-1], poly[1:]
    ab = b - a
    length2 = (ab ** 2).sum(axis=1)
    length2[length2 == 0] = 1e-12
    t = np.clip(((pts[:, None, :] - a[None]) * ab[None]).sum(axis=2) / length2[None], 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.sqrt(((pts[:, None, :] - nearest) ** 2).sum(axis=2)).min(axis=1)


def share_in_obstacles(area, track_xy: np.ndarray) -> float:
    """The share of positions whose cell of ``area`` is blocked (or outside the map)."""
    if len(track_xy) == 0:
        return 0.0
    bad = 0
    for x, y in track_xy:
        try:
            r, c = area.cell_of(float(x), float(y))
            bad += not bool(area.free[r, c])
        except ValueError:
            bad += 1
    return bad / len(track_xy)


def save_drive_png(path: Path, area, planned, track_xy, title: str) -> Path:
    """The map, the planned path (dashed) and the reported track."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x0, x1, y0, y1 = area.extent
    fig, ax = plt.subplots(figsize=(8, 5.6), dpi=110)
    ax.imshow(~area.free, cmap="Greys", origin="upper", extent=(x0, x1, y0, y1), vmin=0, vmax=1.6,
              interpolation="nearest")
    p = np.asarray(planned, dtype=float)
    ax.plot(p[:, 0], p[:, 1], "--", color="tab:blue", lw=1.2, label="planned")
    if len(track_xy):
        ax.plot(track_xy[:, 0], track_xy[:, 1], "-", color="tab:red", lw=0.9, alpha=0.85, label="reported (SITL)")
    ax.plot(p[0, 0], p[0, 1], "s", color="k", ms=6)
    ax.set_aspect("equal")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def fleet_scenario(path: Path, yaml: Path, frame, vehicles, listen: str, *, sensor_range_m: float,
                   time_scale: float, robot_radius_m: float = 0.3, run_timeout_s: float = 300.0,
                   plan_seconds: float = 4.0) -> Path:
    """The scenario TOML of a SITL (or mock) fleet test: ``vehicles`` are (id, rover) pairs, each rover
    with a ``url`` and a ``sysid``; skid rovers at 1 m/s planned on 0.5 m cells, the coordinator
    listening on ``listen``."""
    entries = "".join(f'\n[[vehicles]]\nid = "{v}"\nurl = "{s.url}"\nsysid = {s.sysid}\n' for v, s in vehicles)
    path.write_text(f"""map = "{yaml}"

[origin]
lat_deg = {frame.lat_deg!r}
lon_deg = {frame.lon_deg!r}
alt_m = {frame.alt_m!r}

[planner]
sensor_range_m = {sensor_range_m}
plan_seconds = {plan_seconds}
replan_seconds = 1.0
seed = 1
cell_m = 0.5
status_timeout_s = 3.0
time_scale = {time_scale}
run_timeout_s = {run_timeout_s}

[vehicle]
steering = "skid"
speed_m_s = 1.0
robot_radius_m = {robot_radius_m}
clearance_m = 0.2

[zenoh]
listen = ["{listen}"]
{entries}""")
    return path


def wait_for(predicate, timeout_s: float, what: str, step_s: float = 0.1) -> None:
    """Poll ``predicate`` until true; AssertionError naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(step_s)


def start_run(stack, scenario: Path, out_dir: Path, stdout_path: Path):
    """``mtusp run SCENARIO`` as a child process (output to ``stdout_path``), ended by PID when
    ``stack`` (an ExitStack) closes: SIGINT, then SIGKILL after 10 s."""
    import signal
    import subprocess
    import sys

    from fleet.childenv import child_env

    out = open(stdout_path, "w")
    stack.callback(out.close)
    proc = subprocess.Popen([sys.executable, "-m", "mtusp", "run", str(scenario), "--out-dir", str(out_dir)],
                            stdout=out, stderr=subprocess.STDOUT, env=child_env(), cwd=stdout_path.parent)

    def end_run() -> None:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
    stack.callback(end_run)
    return proc


def boot_skid_fleet(stack, instances, starts, frame, alt_m: float, speedup: float) -> list:
    """Skid SITL rovers (MODEL=rover-skid) at the map points ``starts``, system ids 1, 2, ...: all
    booted and ready, or none left running; each stopped when ``stack`` (an ExitStack) closes."""
    from tests.sitl.harness import boot_many, stop_sitl

    specs = []
    for k, (inst, (x, y)) in enumerate(zip(instances, starts)):
        lat, lon, _ = frame.to_wgs84(x, y)
        specs.append(dict(instance=inst, sysid=k + 1, model="rover-skid", speedup=speedup,
                          home=(float(lat), float(lon), alt_m, 0.0)))
    sitls = boot_many(specs)
    for s in sitls:
        stack.callback(stop_sitl, s)
    return sitls
