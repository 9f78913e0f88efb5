"""mtusp.planstats: the objective, the stats and the verification block, through JSON and back."""

import pytest

from mtusp.planfields import PlanDocumentError
from mtusp.planstats import Objective, PlanStats, Verification


def test_objective_writes_makespan_seconds_only_when_timed():
    assert Objective(makespan_m=2.0, total_m=3.0).to_json() == {"makespan": 2.0, "total": 3.0}
    assert Objective(makespan_m=2.0, total_m=3.0, makespan_s=4.5).to_json()["makespan_s"] == 4.5


def test_stats_round_trip_with_extras_kept():
    stats = PlanStats(sets=4, elapsed_s=1.5, iterations=10, seed=3, method="views", grid=(8, 9),
                      resolution_m=0.5, extra={"version": 2})
    data = stats.to_json()
    assert data["seconds"] == 1.5 and data["grid"] == [8, 9] and data["version"] == 2 and "cover" not in data
    assert PlanStats.from_json(data) == stats
    with pytest.raises(PlanDocumentError) as exc:
        PlanStats(sets=1, elapsed_s=0.0, iterations=0, seed=0, extra={"seconds": 1})
    assert exc.value.path == "seconds"


@pytest.mark.parametrize("data, field", [
    ({"sets": 1, "seconds": 0.1, "iterations": 0}, "seed"),
    ({"sets": -1, "seconds": 0.1, "iterations": 0, "seed": 1}, "sets"),
    ({"sets": 1, "seconds": 0.1, "iterations": 0, "seed": 1, "grid": [1]}, "grid"),
    ({"sets": 1, "seconds": 0.1, "iterations": 0, "seed": 1, "resolution": 0}, "resolution"),
])
def test_bad_stats_name_the_field(data, field):
    with pytest.raises(PlanDocumentError) as exc:
        PlanStats.from_json(data)
    assert exc.value.path == field


def test_verification_round_trip_and_its_checks():
    ver = Verification(ok=False, coverage=0.5, target_cells=10, covered_cells=5, blocked_segments=(("r1", 2),),
                       extra={"note": "x"})
    data = ver.to_json()
    assert data["blocked_segments"] == [["r1", 2]] and data["note"] == "x"
    assert Verification.from_json(data) == ver
    for bad, field in (({**data, "ok": 1}, "ok"), ({**data, "coverage": 1.5}, "coverage"),
                       ({**data, "points_outside": [["r1"]]}, "points_outside[0]")):
        with pytest.raises(PlanDocumentError) as exc:
            Verification.from_json(bad)
        assert exc.value.path == field
