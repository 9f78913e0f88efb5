"""fleet.sepstate: the run's live-separation summary reads as one line and as JSON."""

from fleet.livesep import Snapshot as FromLivesep
from fleet.sepstate import KeeperState, SeparationSummary, Snapshot


def test_the_summary_line_and_json():
    s = SeparationSummary(least_gap_m=0.84, least_pair=("ugv1", "ugv2"), held_s=12.5, holds=3, deadlocks=1)
    assert s.line() == ("live separation: held 12.5 s in total (3 holds), 1 deadlock broken; least body gap "
                        "seen live 0.84 m (ugv1-ugv2)")
    assert s.to_json() == {"least_gap_m": 0.84, "least_pair": ["ugv1", "ugv2"], "held_s": 12.5, "holds": 3,
                           "deadlocks": 1}
    assert SeparationSummary().line().endswith("0 deadlocks broken; least body gap seen live -")


def test_snapshots_are_importable_from_livesep_and_the_state_starts_empty():
    assert FromLivesep is Snapshot and Snapshot("ugv1", None, None).track == ()
    state = KeeperState()
    assert state.held == {} and state.demoted == set() and state.held is not KeeperState().held
