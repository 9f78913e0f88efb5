"""Reading maps into an :class:`~mtusp.area.Area`, and the paper's generated cases.

Readers (:data:`READERS`, one entry per format): Moving AI ``.map`` grids, ROS
``map_server`` YAML + PGM, NumPy boolean arrays. Generators: a random matrix with obstacle density rho, and a
"Manhattan" street grid (the paper's Figures 3 and 8). Preprocessing: inflating
obstacles by the robot's radius and planning on a coarser grid.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from mtusp.area import Area
from mtusp.errors import MapError

log = logging.getLogger(__name__)

_MOVINGAI_FREE = frozenset(".GS")


def bundled_map(name: str) -> Path:
    """Path of a map shipped with the package (``random-64-64-20``, ``turtlebot3_world``...)."""
    root = Path(str(resources.files("mtusp") / "data" / "maps"))
    for candidate in (root / name, root / f"{name}.map", root / name / "map.yaml"):
        if candidate.is_file():
            return candidate
    names = sorted(p.stem if p.suffix == ".map" else p.name for p in root.iterdir() if p.suffix != ".md")
    raise MapError(f"no bundled map named {name!r}; bundled maps: {', '.join(names)}")


def read_map(path: str | Path, resolution: float | None = None) -> Area:
    """Read a map file; the format is chosen by its extension (one of :data:`READERS`).

    ``resolution`` (metres per cell) is required meaning for Moving AI maps,
    which do not store one (default 1 m); a ROS map carries its own and a
    different ``resolution`` given here is an error.
    """
    path = Path(path)
    if path.is_dir() and (path / "map.yaml").is_file():
        path = path / "map.yaml"
    if not path.exists():
        raise MapError(f"map file {str(path)!r} does not exist")
    if not path.is_file():
        raise MapError(f"map {str(path)!r} is not a file")
    suffix = path.suffix.lower()
    for reader in READERS:
        if suffix in reader.suffixes:
            return reader.read(path, resolution)
    *head, last = (reader.suffixes[0] for reader in READERS)
    raise MapError(f"unknown map format {suffix or '(no extension)'!r} for {path}: "
                   f"expected {', '.join(head)} or {last}")


def _read_movingai_file(path: Path, resolution: float | None) -> Area:
    return read_movingai(path, 1.0 if resolution is None else resolution)


def _read_ros_file(path: Path, resolution: float | None) -> Area:
    area = read_ros_yaml(path)
    if resolution is not None and not np.isclose(resolution, area.resolution):
        raise MapError(
            f"--resolution {resolution:g} contradicts the ROS map's own resolution {area.resolution:g} in {path}"
        )
    return area


def _read_npy_file(path: Path, resolution: float | None) -> Area:
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError):
        raise MapError(f"{path}: not a NumPy .npy file of a plain array (object arrays are never loaded)") from None
    if not isinstance(arr, np.ndarray) or arr.ndim != 2 or arr.dtype != bool:
        what = f"a {arr.ndim}-D {arr.dtype} array" if isinstance(arr, np.ndarray) else type(arr).__name__
        raise MapError(f"{path}: a .npy map must be a 2-D boolean array (True = free), got {what}")
    return from_array(arr, 1.0 if resolution is None else resolution, name=path.stem)


def read_movingai(path: str | Path, resolution: float = 1.0) -> Area:
    """A Moving AI benchmark grid: ``type``, ``height H``, ``width W``, ``map``, then H rows."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="ascii", errors="strict").splitlines()
    except (UnicodeDecodeError, OSError) as exc:
        raise MapError(f"cannot read Moving AI map {path}: {exc}") from exc
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise MapError(f"{path}:{i + 1}: unexpected header line {lines[i]!r} in a Moving AI map")
        i += 1
    if i == len(lines):
        raise MapError(f"{path}: no 'map' line; not a Moving AI map")
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError) as exc:
        raise MapError(f"{path}: the header needs integer 'height' and 'width' lines") from exc
    rows = [line.rstrip("\r\n") for line in lines[i + 1 : i + 1 + height]]
    if len(rows) != height:
        raise MapError(f"{path}: header says height {height} but {len(rows)} rows follow")
    for k, row in enumerate(rows):
        if len(row) != width:
            raise MapError(f"{path}:{i + 2 + k}: row has {len(row)} cells, header says width {width}")
    free = np.array([[ch in _MOVINGAI_FREE for ch in row] for row in rows], dtype=bool).reshape(height, width)
    return Area(free, resolution, (0.0, 0.0), name=path.stem)


def read_ros_yaml(path: str | Path) -> Area:
    """A ROS ``map_server`` map: YAML metadata and its PGM/PNG image (trinary mode).

    Honours ``resolution``, ``origin``, ``negate``, ``occupied_thresh`` and
    ``free_thresh``; cells between the thresholds (unknown) count as blocked.
    """
    import yaml  # local: only this reader needs it
    from PIL import Image

    path = Path(path)
    try:
        meta = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise MapError(f"cannot read ROS map metadata {path}: {exc}") from exc
    if not isinstance(meta, dict):
        raise MapError(f"{path}: not a ROS map_server YAML (expected a mapping)")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise MapError(f"{path}: ROS map YAML lacks the {key!r} key")
    image_path = (path.parent / str(meta["image"])).resolve()
    try:
        with Image.open(image_path) as img:
            if img.mode not in ("L", "I;16", "I", "P", "RGB", "RGBA", "LA"):
                raise MapError(f"{image_path}: unsupported image mode {img.mode}")
            if img.mode in ("RGB", "RGBA", "P", "LA"):
                pixels = np.asarray(img.convert("RGB"), dtype=float).mean(axis=2)
                scale = 255.0
            else:
                pixels = np.asarray(img, dtype=float)
                scale = 65535.0 if img.mode.startswith("I") and pixels.max() > 255 else 255.0
    except FileNotFoundError as exc:
        raise MapError(f"{path}: its image {str(image_path)!r} does not exist") from exc
    except OSError as exc:
        raise MapError(f"cannot read ROS map image {image_path}: {exc}") from exc
    negate = int(meta.get("negate", 0))
    occ_thresh = float(meta.get("occupied_thresh", 0.65))
    free_thresh = float(meta.get("free_thresh", 0.196))
    if not 0 <= free_thresh <= occ_thresh <= 1:
        raise MapError(f"{path}: need 0 <= free_thresh ({free_thresh}) <= occupied_thresh ({occ_thresh}) <= 1")
    occupancy = pixels / scale if negate else (scale - pixels) / scale
    free = occupancy < free_thresh
    origin = meta["origin"]
    if not (isinstance(origin, (list, tuple)) and len(origin) >= 2):
        raise MapError(f"{path}: 'origin' must be [x, y, yaw]")
    if len(origin) > 2 and abs(float(origin[2])) > 1e-9:
        log.warning("%s: origin yaw %s ignored (rotated map origins are not supported)", path, origin[2])
    # a map_server pair is often map.yaml in a folder named after the place; else the file's own name
    name = path.parent.resolve().name if path.stem == "map" and path.parent.resolve().name else path.stem
    return Area(free, float(meta["resolution"]), (float(origin[0]), float(origin[1])), name=name)


def from_array(free, resolution: float = 1.0, origin=(0.0, 0.0), name: str = "array") -> Area:
    """An Area from a boolean array (True = free, row 0 = north)."""
    arr = np.asarray(free)
    if arr.dtype != bool:
        raise MapError(f"map array must be boolean (True = free), got dtype {arr.dtype}")
    return Area(arr, resolution, origin, name=name)


@dataclass(frozen=True)
class MapReader:
    """One map file format: its name, the suffixes that select it, how the CLI's help names it."""

    name: str
    suffixes: tuple[str, ...]
    description: str
    read: Callable[[Path, float | None], Area]


#: Every map file format :func:`read_map` reads, first suffix the usual one. Add a reader here:
#: read_map's error and ``mtusp plan``'s MAP help are drawn from this list.
READERS: tuple[MapReader, ...] = (
    MapReader("movingai", (".map",), "Moving AI .map", _read_movingai_file),
    MapReader("ros", (".yaml", ".yml"), "ROS map_server .yaml", _read_ros_file),
    MapReader("npy", (".npy",), ".npy boolean array", _read_npy_file),
)


def random_area(shape: tuple[int, int], rho: float, seed: int, resolution: float = 1.0) -> Area:
    """The paper's random matrix: each cell blocked with probability ``rho``."""
    if not 0 <= rho < 1:
        raise MapError(f"obstacle density rho={rho} must be in [0, 1)")
    rng = np.random.default_rng(seed)
    return Area(rng.random(shape) >= rho, resolution, name=f"random-rho{rho:g}-seed{seed}")


def manhattan(blocks: tuple[int, int] = (4, 4), block_cells: int = 6, street_cells: int = 2,
              resolution: float = 1.0) -> Area:
    """A street grid: ``blocks`` rows x columns of square buildings between streets."""
    if min(blocks) < 1 or block_cells < 1 or street_cells < 1:
        raise MapError("manhattan needs at least one block and positive block and street widths")
    period = block_cells + street_cells
    h = blocks[0] * period + street_cells
    w = blocks[1] * period + street_cells
    rr = np.arange(h)[:, None] % period
    cc = np.arange(w)[None, :] % period
    free = (rr < street_cells) | (cc < street_cells)
    return Area(free, resolution, name=f"manhattan-{blocks[0]}x{blocks[1]}")


def inflate(area: Area, radius_m: float) -> Area:
    """Block every cell whose centre is closer than ``radius_m`` to an obstacle cell (or the map edge)."""
    if radius_m < 0:
        raise MapError(f"robot radius {radius_m:g} m must not be negative")
    if radius_m == 0:
        return area
    from scipy import ndimage  # here, not at import: most plans inflate nothing

    padded = np.pad(area.free, 1, constant_values=False)
    dist_cells = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    # distance_transform_edt gives the distance to the nearest obstacle centre;
    # the obstacle's square reaches half a cell closer.
    free = area.free & ((dist_cells - 0.5) * area.resolution >= radius_m)
    return area.with_free(free)


def coarsen(area: Area, cell_m: float) -> Area:
    """Plan on cells of ``cell_m`` metres; a coarse cell is free only when all its fine cells are."""
    if cell_m <= 0:
        raise MapError(f"--cell {cell_m:g} must be positive")
    k = cell_m / area.resolution
    if k < 1 - 1e-9:
        raise MapError(f"--cell {cell_m:g} m is finer than the map's {area.resolution:g} m cells")
    factor = int(round(k))
    if abs(factor - k) > 1e-6:
        log.warning("--cell %.4g m is not a multiple of the map's %.4g m cells; using %d x %.4g = %.4g m",
                    cell_m, area.resolution, factor, area.resolution, factor * area.resolution)
    if factor == 1:
        return area
    h, w = area.shape
    hh, ww = -(-h // factor), -(-w // factor)
    padded = np.zeros((hh * factor, ww * factor), dtype=bool)
    padded[:h, :w] = area.free
    coarse = padded.reshape(hh, factor, ww, factor).all(axis=(1, 3))
    # Padding went below the map (south), so the lower-left corner moves down.
    origin = (area.origin[0], area.origin[1] - (hh * factor - h) * area.resolution)
    return Area(coarse, factor * area.resolution, origin, name=area.name)


GENERATED_SPECS = "random:HxW:RHO[:SEED] or manhattan:ROWSxCOLS[:BLOCK_CELLS[:STREET_CELLS]]"


def map_spec_help() -> str:
    """What a user may give as a map (``mtusp plan MAP``): the :data:`READERS`, a bundled map, a generated case."""
    readers = ", ".join(reader.description for reader in READERS)
    return f"{readers}, the name of a bundled map (e.g. random-64-64-20), or a generated case: {GENERATED_SPECS}"


def load_map(spec: str, *, resolution_m: float | None = None, robot_radius_m: float = 0.0,
             cell_m: float | None = None, keep_out=None, keep_out_margin_m: float = 0.0) -> Area:
    """The map as planned, from what a user types: a file, a bundled map's name or a generated case.

    The area is then inflated by ``robot_radius_m``, has the ``keep_out`` zones
    (:class:`mtusp.zones.KeepOut`) burnt in with ``keep_out_margin_m`` (:mod:`mtusp.keepout`)
    and is coarsened to ``cell_m`` cells where asked.
    """
    if spec.startswith(("random:", "manhattan:")):
        area = generated_area(spec, 1.0 if resolution_m is None else resolution_m)
    else:
        path = Path(spec)
        if not path.exists() and not any(sep in spec for sep in "/\\"):
            try:
                path = bundled_map(spec)
            except MapError:
                raise MapError(f"map file {spec!r} does not exist (and no bundled map has that name)") from None
        area = read_map(path, resolution_m)
    if robot_radius_m:
        area = inflate(area, robot_radius_m)
    if keep_out:
        from mtusp.keepout import burn_keep_out

        area = burn_keep_out(area, keep_out, keep_out_margin_m)
    if cell_m:
        area = coarsen(area, cell_m)
    return area


def generated_area(spec: str, resolution_m: float) -> Area:
    """The paper's generated cases: ``random:HxW:RHO[:SEED]`` or ``manhattan:RxC[:BLOCK[:STREET]]``."""
    kind, _, rest = spec.partition(":")
    parts = rest.split(":")
    try:
        if kind == "random":
            h, w = (int(t) for t in parts[0].lower().split("x"))
            rho = float(parts[1])
            seed = int(parts[2]) if len(parts) > 2 else 1
            return random_area((h, w), rho, seed, resolution_m)
        if kind == "manhattan":
            rows, cols = (int(t) for t in parts[0].lower().split("x"))
            block = int(parts[1]) if len(parts) > 1 and parts[1] else 6
            street = int(parts[2]) if len(parts) > 2 else 2
            return manhattan((rows, cols), block, street, resolution_m)
    except (ValueError, IndexError):
        pass
    raise MapError(f"map spec {spec!r} not understood: use {GENERATED_SPECS}")
