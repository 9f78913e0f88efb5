"""tools/bench_view_margin.py: the offset drives count what a plan misses, and the table is printed."""

from __future__ import annotations

import numpy as np

import mtusp
from mtusp.vehicle import VehicleModel, rover_model
from tools import bench_view_margin


def test_offset_drives_miss_nothing_on_an_open_map_and_something_when_the_range_is_tight():
    area = mtusp.read_map(mtusp.bundled_map("empty-32-32"))
    # R 2: the plan's views end at the range, so a 0.25 m offset loses cells without the margin
    exact = mtusp.plan(area, [(0.5, 0.5)], 2.0, iterations=5, time_limit_s=None, seed=1, vehicle=VehicleModel())
    robust = mtusp.plan(area, [(0.5, 0.5)], 2.0, iterations=5, time_limit_s=None, seed=1, vehicle=rover_model())
    mean0, short0 = bench_view_margin.missed(exact, 5, np.random.default_rng(1))
    mean1, short1 = bench_view_margin.missed(robust, 5, np.random.default_rng(1))
    assert short0 > 0 and mean0 > 0          # the exact plan is fragile at the range's edge
    assert (mean1, short1) == (0.0, 0)       # with the margin no offset drive misses a cell (no obstacles)


def test_the_table_names_each_instance_and_the_geometric_mean(capsys):
    assert bench_view_margin.main(["--seconds", "0.5", "--drives", "2", "--only", "random-32-s1"]) == 0
    out = capsys.readouterr().out
    assert "random-32-s1" in out and "geometric mean of the makespan ratios" in out
