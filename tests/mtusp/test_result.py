"""mtusp.result: what mtusp.plan returns (the plan with its check, cover and map)."""

from __future__ import annotations

import numpy as np
import pytest

import mtusp
from mtusp.cover import Cover


@pytest.fixture(scope="module")
def area():
    free = np.ones((12, 16), dtype=bool)
    free[3:9, 7] = False  # a wall the paths go round
    return mtusp.from_array(free, resolution=1.0)


@pytest.mark.parametrize("method", ["views", "tabu"])
def test_a_result_carries_its_plan_check_and_cover(area, method):
    result = mtusp.plan(area, [(0.5, 0.5), (15.5, 11.5)], 4.0, method=method, iterations=20, seed=3,
                        time_limit_s=None)
    lengths = [v.length_m for v in result.plan.vehicles]
    assert result.objective == pytest.approx(max(lengths))                     # alpha 1: the longest path
    assert result.objective == pytest.approx(result.plan.objective.makespan_m)
    check = result.plan.verification                    # set from the report: the file says what was checked
    assert check is not None and (check.covered_cells, check.target_cells) == (result.report.covered_cells,
                                                                               result.report.target_cells)
    assert check.coverage == pytest.approx(result.report.coverage) and result.report.coverage == 1.0
    assert result.area is area and result.targets.shape == area.shape
    if method == "views":
        assert result.cover is None and result.cover_rects == ()
    else:
        assert isinstance(result.cover, Cover) and result.cover_rects == result.cover.rects
        assert len(result.cover_rects) == result.stats.sets > 0
    text = result.summary()
    assert text.startswith("2 vehicles") and "(seed 3)" in text and f"objective {result.objective:.1f}" in text


def test_the_objective_weighs_the_total_with_alpha_zero(area):
    result = mtusp.plan(area, [(0.5, 0.5), (15.5, 11.5)], 4.0, alpha=0.0, iterations=10, seed=1,
                        time_limit_s=None)
    assert result.objective == pytest.approx(sum(v.length_m for v in result.plan.vehicles))
