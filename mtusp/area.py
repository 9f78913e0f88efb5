"""The area to survey: an occupancy grid with its metric frame.

Frame (see docs/plan-format.md): metric ENU, x east along the columns, y north up the
rows. Cell (r, c), with r counted from the top row, has its centre at
``origin + ((c + 0.5) * res, (H - r - 0.5) * res)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mtusp.errors import MapError, PlanInputError


@dataclass(frozen=True)
class Area:
    """An occupancy grid: ``free[r, c]`` is True where a rover may be.

    ``resolution`` is the cell size in metres; ``origin`` is the map-frame
    position (metres) of the lower-left corner of the grid.
    """

    free: np.ndarray
    resolution: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    name: str = field(default="area", compare=False)

    def __post_init__(self) -> None:
        free = np.asarray(self.free)
        if free.ndim != 2 or free.shape[0] < 1 or free.shape[1] < 1:
            raise MapError(f"map must be a non-empty 2-D grid, got shape {free.shape}")
        if free.dtype != bool:
            raise MapError(f"map must be a boolean grid (True = free), got dtype {free.dtype}")
        if not np.isfinite(self.resolution) or self.resolution <= 0:
            raise MapError(f"resolution {self.resolution} must be a positive number of metres")
        free = free.copy()
        free.setflags(write=False)
        object.__setattr__(self, "free", free)
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))
        object.__setattr__(self, "resolution", float(self.resolution))

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    @property
    def height(self) -> int:
        return self.free.shape[0]

    @property
    def width(self) -> int:
        return self.free.shape[1]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the grid in metres."""
        x0, y0 = self.origin
        return (x0, x0 + self.width * self.resolution, y0, y0 + self.height * self.resolution)

    def cell_center(self, r, c):
        """Map-frame centre (x, y) in metres of cell (r, c); works on arrays."""
        x = self.origin[0] + (np.asarray(c) + 0.5) * self.resolution
        y = self.origin[1] + (self.height - np.asarray(r) - 0.5) * self.resolution
        return x, y

    def cells_bounds(self, r0: int, r1: int, c0: int, c1: int) -> tuple[float, float, float, float]:
        """Map-frame (xmin, ymin, xmax, ymax) in metres of cells r0..r1 x c0..c1 (inclusive, r from the top)."""
        half = 0.5 * self.resolution
        x0, y1 = self.cell_center(r0, c0)
        x1, y0 = self.cell_center(r1, c1)
        return float(x0) - half, float(y0) - half, float(x1) + half, float(y1) + half

    def to_grid(self, x, y):
        """Continuous grid coordinates (u along columns, v down the rows) of a point."""
        u = (np.asarray(x, dtype=float) - self.origin[0]) / self.resolution
        v = self.height - (np.asarray(y, dtype=float) - self.origin[1]) / self.resolution
        return u, v

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The cell (r, c) holding the map-frame point (x, y); raises if it is outside."""
        u, v = self.to_grid(x, y)
        c, r = int(np.floor(u)), int(np.floor(v))
        if not (0 <= r < self.height and 0 <= c < self.width):
            xmin, xmax, ymin, ymax = self.extent
            raise PlanInputError(
                f"point ({x:g}, {y:g}) is outside the map [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m"
            )
        return r, c

    def with_free(self, free: np.ndarray, resolution: float | None = None) -> "Area":
        """A copy with another grid (and optionally another cell size), same origin and name."""
        return Area(free, self.resolution if resolution is None else resolution, self.origin, self.name)
