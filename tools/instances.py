"""Benchmark instances for the peer comparison (issue 10): maps, vehicles, sensor range, starts.

Every instance is deterministic: generated maps come from fixed seeds, the rest are the bundled
maps. They span 32 x 32 to 256 x 256 cells, 2 to 8 vehicles and R = 6 to 25 m (1 m cells).
All vehicles start on the distinct free cells nearest the map's lower-left corner, taken in the
largest connected free component (so a random map's corner pocket cannot strand the fleet).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import ndimage

import mtusp
from mtusp import Area

_FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]])  # moves without corner cutting connect like 4-neighbours


@dataclass(frozen=True)
class BenchInstance:
    """One benchmark problem: the map, the vehicles' start points (metres) and the sensor range."""

    name: str
    area: Area
    starts: tuple[tuple[float, float], ...]
    sensor_range_m: float

    @property
    def vehicles(self) -> int:
        return len(self.starts)


def largest_component(free: np.ndarray) -> np.ndarray:
    """Bool mask of the largest connected set of free cells (ties: the lowest label)."""
    labels, count = ndimage.label(free, structure=_FOUR)
    if count == 0:
        raise ValueError("the map has no free cell")
    sizes = np.bincount(labels.ravel())[1:]
    return labels == (1 + int(np.argmax(sizes)))


def corner_starts(area: Area, count: int) -> tuple[tuple[float, float], ...]:
    """Centres of the ``count`` distinct cells of the largest free component nearest the lower-left corner."""
    rr, cc = np.nonzero(largest_component(area.free))
    x, y = area.cell_center(rr, cc)
    x0, y0 = area.origin
    order = np.lexsort((cc, -rr, np.hypot(x - x0, y - y0)))[:count]
    if len(order) < count:
        raise ValueError(f"map {area.name} has only {len(order)} connected free cells for {count} vehicles")
    return tuple((float(x[i]), float(y[i])) for i in order)


def office(shape: tuple[int, int], seed: int, *, corridor_cells: int = 4) -> Area:
    """Rooms either side of a corridor: walls 1 cell thick, a 2-cell door from each room to the corridor,
    some doors between neighbouring rooms, and a few desks (2 x 3 blocks) in the rooms."""
    h, w = shape
    if h < 2 * 8 + corridor_cells + 4 or w < 12:
        raise ValueError(f"office shape {shape} is too small for rooms either side of a corridor")
    rng = np.random.default_rng(seed)
    free = np.zeros((h, w), dtype=bool)
    free[1:-1, 1:-1] = True
    top = (h - corridor_cells) // 2 - 1  # wall row above the corridor
    bottom = top + corridor_cells + 1  # wall row below it
    free[top, :] = False
    free[bottom, :] = False
    for lo_row, hi_row, door_row in ((1, top - 1, top), (bottom + 1, h - 2, bottom)):
        c = 1
        while c < w - 1:
            width = int(rng.integers(8, 15))
            end = min(c + width, w - 2)  # last column of this room
            if w - 2 - end < 6:  # too little left for another room: this one takes it
                end = w - 2
            door = int(rng.integers(c, end))  # door columns door, door + 1
            free[door_row, door:door + 2] = True
            for _ in range(int(rng.integers(1, 4))):  # desks, clear of the walls by 2 cells
                dr = int(rng.integers(lo_row + 2, max(lo_row + 3, hi_row - 3)))
                dc = int(rng.integers(c + 2, max(c + 3, end - 3)))
                free[dr:dr + 2, dc:dc + 3] = False
            if end < w - 2:
                free[lo_row:hi_row + 1, end + 1] = False  # wall to the next room
                if rng.random() < 0.5:
                    r = int(rng.integers(lo_row, hi_row))
                    free[r:r + 2, end + 1] = True  # door between the two rooms
            c = end + 2
    return mtusp.from_array(free, 1.0, name=f"office-{h}x{w}-s{seed}")


def blobs(shape: tuple[int, int], seed: int, *, blocked_share: float = 0.22, sigma_cells: float = 3.0) -> Area:
    """Smooth random obstacles: Gaussian-filtered noise, the highest ``blocked_share`` of it blocked."""
    rng = np.random.default_rng(seed)
    field = ndimage.gaussian_filter(rng.random(shape), sigma_cells)
    free = field < np.quantile(field, 1.0 - blocked_share)
    return mtusp.from_array(free, 1.0, name=f"blobs-{shape[0]}x{shape[1]}-s{seed}")


def warehouse(width_m: float, height_m: float, *, resolution_m: float = 0.5, rack_m: float = 1.0,
              aisle_m: float = 1.5, bay_m: float = 10.0, cross_m: float = 3.0, parking_m: float = 4.0) -> Area:
    """A warehouse floor: racks ``rack_m`` deep in rows along y, ``aisle_m`` apart (one rover wide once
    inflated by a 0.3 m robot), cut every ``bay_m`` by cross aisles ``cross_m`` wide, a parking strip
    ``parking_m`` deep along the bottom wall; walls one cell thick. ``resolution_m`` cells."""
    rows, cols = int(round(height_m / resolution_m)), int(round(width_m / resolution_m))
    up = np.zeros((rows, cols), dtype=bool)  # row 0 at the bottom (y up) while building
    up[1:-1, 1:-1] = True
    cell = lambda metres: int(round(metres / resolution_m))  # noqa: E731
    x = cell(aisle_m) + 1
    while x + cell(rack_m) < cols - 1 - cell(aisle_m):
        y = cell(parking_m)
        while y + cell(bay_m) < rows - 1 - cell(cross_m):
            up[y:y + cell(bay_m), x:x + cell(rack_m)] = False
            y += cell(bay_m) + cell(cross_m)
        x += cell(rack_m) + cell(aisle_m)
    return mtusp.from_array(up[::-1].copy(), resolution_m, name=f"warehouse-{width_m:g}x{height_m:g}")


def depot_starts(area: Area, count: int, *, spacing_m: float = 1.0, y_m: float = 1.25,
                 x0_m: float = 1.25) -> tuple[tuple[float, float], ...]:
    """``count`` rovers parked side by side ``spacing_m`` apart along a row (a warehouse's parking strip)."""
    starts = tuple((x0_m + k * spacing_m, y_m) for k in range(count))
    for x, y in starts:
        r, c = area.cell_of(x, y)
        if not area.free[r, c]:
            raise ValueError(f"parking place ({x:g}, {y:g}) of {area.name} is not free")
    return starts


def _bundled(name: str) -> Callable[[], Area]:
    return lambda: mtusp.read_map(mtusp.bundled_map(name))


# name: (map builder, sensor range R in metres, vehicles); ordered by map size
SPECS: dict[str, tuple[Callable[[], Area], float, int]] = {
    "random-32-s1": (lambda: mtusp.random_area((32, 32), 0.1, seed=1), 6.0, 2),
    "random-32-32-10": (_bundled("random-32-32-10"), 8.0, 2),
    "random-48-s2": (lambda: mtusp.random_area((48, 48), 0.15, seed=2), 8.0, 3),
    "office-48x64-s3": (lambda: office((48, 64), seed=3), 10.0, 3),
    "random-64-64-20": (_bundled("random-64-64-20"), 10.0, 4),
    "manhattan-5x5": (lambda: mtusp.manhattan((5, 5), block_cells=10, street_cells=3), 12.0, 4),
    "lak307d": (_bundled("lak307d"), 12.0, 3),
    "office-96x128-s5": (lambda: office((96, 128), seed=5, corridor_cells=5), 15.0, 5),
    "blobs-128-s6": (lambda: blobs((128, 128), seed=6), 15.0, 6),
    "Berlin_1_256": (_bundled("Berlin_1_256"), 25.0, 8),
}
QUICK = ("random-32-s1", "random-32-32-10")


def load(name: str) -> BenchInstance:
    """Build the named instance (deterministic)."""
    if name not in SPECS:
        raise ValueError(f"unknown instance {name!r}; choose from {', '.join(SPECS)}")
    build, sensor_range, vehicles = SPECS[name]
    area = build()
    return BenchInstance(name, area, corner_starts(area, vehicles), sensor_range)
