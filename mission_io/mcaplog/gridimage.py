"""A layer grid of a run log at a time of the run, as cells and as a PNG (``mtusp log grid``).

The seen cells (``/seen``) or the occupancy grid (``/map/occupancy``) as they stood ``at_s``
seconds after the log's first message: the last grid message logged at or before then.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from . import layers, topics
from .errors import LogError
from .reader import iter_records, read_summary

GRID_TOPICS = (topics.SEEN, topics.MAP_OCCUPANCY)
# value -> RGB: /seen (0 not to see: dark, 1 still to see: light grey, 2 seen: green), /map/occupancy (0 free, 100 blocked)
_COLORS = {topics.SEEN: {layers.NOT_TARGET: (40, 40, 40), layers.TO_SEE: (210, 210, 210), layers.SEEN: (60, 170, 80)},
           topics.MAP_OCCUPANCY: {layers.FREE: (235, 235, 235), layers.BLOCKED: (40, 40, 40)}}


@dataclass(frozen=True)
class GridAt:
    """A layer grid as it stood: its ``cells`` (row 0 north), when it was logged (``t_ns``, and ``offset_s``
    after the log's first message) and the cell size."""

    topic: str
    cells: np.ndarray
    t_ns: int
    offset_s: float
    resolution_m: float

    def counts(self) -> dict[int, int]:
        values, n = np.unique(self.cells, return_counts=True)
        return {int(v): int(k) for v, k in zip(values, n)}


def grid_at(path: str | os.PathLike[str], at_s: float | None = None, topic: str = topics.SEEN) -> GridAt:
    """The last ``topic`` grid logged at or before ``at_s`` seconds into the run (None: the last of all)."""
    if topic not in GRID_TOPICS:
        raise LogError(f"grid topic {topic!r} not understood: one of {', '.join(GRID_TOPICS)}")
    if at_s is not None and not at_s >= 0:
        raise LogError(f"--at {at_s!r} not understood: seconds >= 0 into the run expected")
    start_ns = read_summary(path).statistics.message_start_time
    until_ns = None if at_s is None else start_ns + int(round(at_s * 1e9))
    last = None
    for rec in iter_records(path, [topic]):
        if until_ns is not None and rec.log_time_ns > until_ns:
            break
        last = rec
    if last is None:
        when = "in the log" if at_s is None else f"at or before {at_s:g} s"
        raise LogError(f"{os.fspath(path)} has no {topic} grid {when} (logs before the live layers have none)")
    msg = last.decoded()
    return GridAt(topic, layers.grid_cells(msg), last.log_time_ns, (last.log_time_ns - start_ns) / 1e9,
                  float(msg.get("cell_size", {}).get("x", 1.0)))


def write_png(grid: GridAt, path: str | os.PathLike[str], scale: int = 4) -> None:
    """The grid as a PNG, ``scale`` pixels per cell, north up."""
    from PIL import Image

    if not isinstance(scale, int) or not 1 <= scale <= 64:
        raise LogError(f"scale={scale!r} not understood: 1..64 pixels per cell expected")
    palette = _COLORS[grid.topic]
    rgb = np.full(grid.cells.shape + (3,), 255, dtype=np.uint8)  # an unknown value: white
    for value, color in palette.items():
        rgb[grid.cells == value] = color
    rgb = np.repeat(np.repeat(rgb, scale, axis=0), scale, axis=1)
    Image.fromarray(rgb, "RGB").save(os.fspath(path), format="PNG")
