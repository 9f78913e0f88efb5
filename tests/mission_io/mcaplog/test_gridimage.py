"""The seen-cells grid of a real run log at a time of the run, and its PNG."""

import numpy as np
import pytest
from PIL import Image

from mission_io.mcaplog import LogError, RunLog, layers, topics
from mission_io.mcaplog.gridimage import grid_at, write_png

T0 = 1_700_000_000_000_000_000


def seen_log(path):
    """A log whose seen cells grow: 1 cell at +0 s (with the map), 4 at +2 s, 9 at +4 s."""
    free = np.ones((5, 7), dtype=bool)
    free[4, 6] = False
    masks = []
    with RunLog(path) as log:
        log.layer(layers.map_layer(free, 1.0, (0.0, 0.0), T0), T0)
        for k, n in enumerate((1, 2, 3)):
            seen = np.zeros_like(free)
            seen[:n, :n] = True
            masks.append(seen)
            t = T0 + k * 2_000_000_000
            log.layer(layers.seen_layer(seen, free, 1.0, (0.0, 0.0), t), t)
    return free, masks


def test_the_grid_at_a_time_is_the_last_logged_by_then(tmp_path):
    path = tmp_path / "run.mcap"
    free, masks = seen_log(path)
    for at_s, k in ((0.0, 0), (1.9, 0), (2.0, 1), (3.5, 1), (100.0, 2), (None, 2)):
        g = grid_at(path, at_s)
        assert ((g.cells == layers.SEEN) == masks[k]).all(), at_s
        assert g.offset_s == 2.0 * k and g.resolution_m == 1.0
    assert grid_at(path, 0.0).counts() == {layers.NOT_TARGET: 1, layers.TO_SEE: 33, layers.SEEN: 1}
    occ = grid_at(path, topic=topics.MAP_OCCUPANCY)
    assert ((occ.cells == layers.FREE) == free).all()


def test_the_png_is_north_up_with_seen_cells_green(tmp_path):
    path = tmp_path / "run.mcap"
    seen_log(path)
    out = tmp_path / "seen.png"
    write_png(grid_at(path, 2.0), out, scale=3)
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (15, 21, 3)
    assert tuple(img[1, 1]) == (60, 170, 80) and tuple(img[4, 4]) == (60, 170, 80)     # seen, north-west
    assert tuple(img[7, 7]) == (210, 210, 210) and tuple(img[13, 19]) == (40, 40, 40)  # still to see; blocked SE


def test_bad_requests_name_what_is_wrong(tmp_path):
    path = tmp_path / "run.mcap"
    with RunLog(path) as log:
        log.event("start")
    with pytest.raises(LogError, match="no /seen grid"):
        grid_at(path, 1.0)
    with pytest.raises(LogError, match="--at"):
        grid_at(path, -1.0)
    with pytest.raises(LogError, match="grid topic"):
        grid_at(path, 1.0, topic="/plan")
