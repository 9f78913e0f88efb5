"""mtusp.skid: the skid path keeps its clearance where there is room, viewpoints exactly where they were."""

import numpy as np
import pytest

import mtusp
from mtusp.skid import clear_path
from mtusp.swept import Clearance, chords_free
from mtusp.visibility import padded_blocked

FREE = np.ones((20, 20), dtype=bool)
FREE[8:12, 8:12] = False  # a 4 m block in the middle (1 m cells)


def _clearance_along(area, wps):
    cl = Clearance(area.free, 3.0)
    u, v = area.to_grid(wps[:, 0], wps[:, 1])
    uv = np.stack([u, v], axis=1)
    return min(cl.chord(uv[i], uv[i + 1])[0] for i in range(len(uv) - 1)) * area.resolution


def test_a_leg_grazing_the_block_is_pushed_off_it():
    area = mtusp.from_array(FREE)
    wps = np.array([[2.5, 12.2], [17.5, 12.2]])  # 0.2 m above the block's top edge (y = 12)
    assert _clearance_along(area, wps) == pytest.approx(0.2, abs=1e-6)
    out, surv = clear_path(area, wps, (0, 1), 1.0)
    assert out[0].tolist() == wps[0].tolist() and out[-1].tolist() == wps[-1].tolist()
    assert surv == (0, len(out) - 1)
    assert len(out) > 2 and _clearance_along(area, out) > 0.2 + 0.5
    u, v = area.to_grid(out[:, 0], out[:, 1])
    assert chords_free(padded_blocked(area.free), np.stack([u, v], axis=1)).all()


def test_no_clearance_or_a_single_point_comes_back_unchanged():
    area = mtusp.from_array(FREE)
    wps = np.array([[2.5, 12.2], [17.5, 12.2]])
    out, surv = clear_path(area, wps, (1,), 0.0)
    assert out.tolist() == wps.tolist() and surv == (1,)
    out, surv = clear_path(area, wps[:1], (0,), 1.0)
    assert out.tolist() == wps[:1].tolist() and surv == (0,)


def test_viewpoints_keep_their_places_and_order():
    area = mtusp.from_array(FREE)
    wps = np.array([[2.5, 2.5], [7.8, 6.0], [12.2, 6.0], [17.5, 2.5], [17.5, 17.5]])
    out, surv = clear_path(area, wps, (1, 2, 4), 0.5)
    assert [out[i].tolist() for i in surv] == [wps[i].tolist() for i in (1, 2, 4)]
    assert list(surv) == sorted(surv)
