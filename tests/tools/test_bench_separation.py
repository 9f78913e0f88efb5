"""tools/bench_separation.py and the warehouse maps of tools/instances.py."""

from __future__ import annotations

import mtusp
from tools import bench_separation, instances


def test_a_warehouse_has_one_lane_aisles_for_a_0_3_m_robot_and_free_parking_places():
    area = mtusp.inflate(instances.warehouse(30, 50), 0.3)
    assert area.shape == (100, 60) and area.resolution == 0.5
    # across the racks at mid-height: free runs one cell wide (one rover) between the racks
    row = area.free[50]
    runs, n = [], 0
    for free in row:
        if free:
            n += 1
        elif n:
            runs.append(n)
            n = 0
    assert runs and min(runs) == 1 and runs.count(1) >= 5
    starts = instances.depot_starts(area, 10)
    assert starts[1][0] - starts[0][0] == 1.0 and all(area.free[area.cell_of(x, y)] for x, y in starts)


def test_a_case_is_kept_after_the_stage_and_the_table_prints(capsys):
    row = bench_separation.run_case("random-32-32-10", 3, 1, 0.5)
    assert row["kept"] and row["gap_w_after"] >= 0.3 and row["ratio"] >= 1.0
    assert bench_separation.main(["--seconds", "0.5", "--seeds", "1", "--sizes", "3", "--only", "warehouse-30x50",
                                  "--budget", "0"]) == 0
    out = capsys.readouterr().out
    assert "warehouse-30x50" in out and "median makespan ratio with/without" in out
