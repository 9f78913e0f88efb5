import numpy as np
import pytest

import mtusp
from mtusp.errors import MapError


def test_movingai_reads_cells_rows_from_the_top(data_dir):
    area = mtusp.read_map(data_dir / "cross.map", resolution=2.0)
    assert area.shape == (11, 11)
    assert area.resolution == 2.0
    assert area.free[5].all() and not area.free[0, 0] and area.free[0, 5]
    # frame: cell (r, c) centre at ((c + .5) res, (H - r - .5) res)
    assert area.cell_center(10, 0) == (1.0, 1.0)
    assert area.cell_of(1.0, 1.0) == (10, 0)


def test_bundled_maps_load_with_their_sizes():
    assert mtusp.read_map(mtusp.bundled_map("random-64-64-20")).shape == (64, 64)
    berlin = mtusp.read_map(mtusp.bundled_map("Berlin_1_256"))
    assert berlin.shape == (256, 256) and 0.6 < berlin.free.mean() < 0.8
    ros = mtusp.read_map(mtusp.bundled_map("turtlebot3_world"))
    assert ros.resolution == pytest.approx(0.05) and ros.origin == (-10.0, -10.0)
    with pytest.raises(MapError, match="no bundled map"):
        mtusp.bundled_map("atlantis")


@pytest.mark.parametrize("text, message", [
    ("type octile\nheight 2\nwidth 3\nmap\n...\n", "height 2 but 1 rows"),
    ("type octile\nheight 1\nwidth 3\nmap\n..\n", "row has 2 cells"),
    ("type octile\nwidth 3\nmap\n...\n", "height"),
    ("hello\n", "no 'map' line|unexpected header"),
])
def test_broken_movingai_files_name_the_problem(tmp_path, text, message):
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(MapError, match=message):
        mtusp.read_map(path)


def _write_ros(tmp_path, pixels, negate=0, origin=(-1.0, -2.0, 0.0)):
    from PIL import Image

    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode="L").save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(
        f"image: m.pgm\nresolution: 0.5\norigin: [{origin[0]}, {origin[1]}, {origin[2]}]\nnegate: {negate}\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return tmp_path / "m.yaml"


def test_ros_map_server_thresholds_origin_and_unknown(tmp_path):
    # 254 free, 0 occupied, 205 unknown (blocked)
    path = _write_ros(tmp_path, [[254, 0, 205], [254, 254, 254]])
    area = mtusp.read_map(path)
    assert area.free.tolist() == [[True, False, False], [True, True, True]]
    assert area.resolution == 0.5 and area.origin == (-1.0, -2.0)
    # lower-left cell centre sits half a cell from the origin
    assert area.cell_center(1, 0) == (-0.75, -1.75)


def test_ros_negate_inverts_the_pixel_meaning(tmp_path):
    path = _write_ros(tmp_path, [[254, 0]], negate=1)
    assert mtusp.read_map(path).free.tolist() == [[False, True]]


def test_ros_resolution_conflict_and_missing_image(tmp_path):
    path = _write_ros(tmp_path, [[254]])
    with pytest.raises(MapError, match="contradicts"):
        mtusp.read_map(path, resolution=1.0)
    (tmp_path / "m.pgm").unlink()
    with pytest.raises(MapError, match="does not exist"):
        mtusp.read_map(path)


def test_coarsen_is_conservative_and_keeps_the_frame():
    free = np.ones((5, 4), dtype=bool)
    free[0, 0] = False
    area = mtusp.from_array(free, 1.0)
    coarse = mtusp.coarsen(area, 2.0)
    assert coarse.shape == (3, 2) and coarse.resolution == 2.0
    assert coarse.free.tolist() == [[False, True], [True, True], [False, False]]  # bottom row padded: blocked
    # the top-left corner of the map stays where it was
    assert coarse.extent[3] == area.extent[3] and coarse.extent[0] == area.extent[0]


def test_inflate_blocks_cells_near_obstacles_and_edges():
    free = np.ones((7, 7), dtype=bool)
    free[3, 3] = False
    area = mtusp.from_array(free)
    grown = mtusp.inflate(area, 0.6)
    assert not grown.free[3, 2] and not grown.free[2, 3] and not grown.free[0, 0]
    assert grown.free[1, 1] and grown.free[1, 5]
    assert mtusp.inflate(area, 0.0).free.sum() == 48


def test_generators():
    grid = mtusp.manhattan(blocks=(2, 3), block_cells=4, street_cells=2)
    assert grid.shape == (14, 20) and grid.free[0].all() and not grid.free[2, 2]
    a = mtusp.random_area((20, 20), 0.3, seed=4)
    b = mtusp.random_area((20, 20), 0.3, seed=4)
    assert (a.free == b.free).all() and 0.15 < 1 - a.free.mean() < 0.45


def test_npy_maps_must_be_2d_boolean_and_plain(tmp_path):
    from mtusp.errors import MapError
    from mtusp.maps import load_map

    good = tmp_path / "good.npy"
    np.save(good, np.ones((3, 4), dtype=bool))
    assert load_map(str(good)).shape == (3, 4)
    for name, arr in (("flat", np.ones(5, dtype=bool)), ("floats", np.ones((3, 3)))):
        np.save(tmp_path / f"{name}.npy", arr)
        with pytest.raises(MapError, match="must be a 2-D boolean array"):
            load_map(str(tmp_path / f"{name}.npy"))
    (tmp_path / "junk.npy").write_text("not numpy\n")
    with pytest.raises(MapError, match="not a NumPy .npy file"):
        load_map(str(tmp_path / "junk.npy"))


def test_every_reader_is_chosen_by_each_of_its_suffixes_and_the_error_names_them_all(tmp_path):
    from mtusp.maps import READERS

    free = np.array([[True, False], [True, True]])
    writers = {"movingai": lambda p: p.write_text("type octile\nheight 2\nwidth 2\nmap\n.@\n..\n"),
               "ros": lambda p: p.write_text(_write_ros(tmp_path, [[254, 0], [254, 254]]).read_text()),
               "npy": lambda p: np.save(p.open("wb"), free)}
    assert {reader.name for reader in READERS} == set(writers)
    for reader in READERS:
        for suffix in reader.suffixes:
            path = tmp_path / f"map-{reader.name}{suffix}"
            writers[reader.name](path)
            assert mtusp.read_map(path).free.tolist() == free.tolist(), path
    (tmp_path / "m.txt").write_text("")
    with pytest.raises(MapError, match="unknown map format '.txt'") as info:
        mtusp.read_map(tmp_path / "m.txt")
    assert str(info.value).endswith("expected .map, .yaml or .npy")
    for reader in READERS:
        assert reader.suffixes[0] in str(info.value)
