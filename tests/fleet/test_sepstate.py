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


def test_the_command_lag_is_the_longest_of_its_memory_and_at_least_its_floor():
    from fleet.sepstate import CommandLag

    lag = CommandLag(0.1, 10.0)
    assert lag.s(0) == 0.1
    lag.seen(0, int(0.4e9))
    lag.seen(int(5e9), int(5.2e9))
    assert lag.s(int(6e9)) == 0.4
    assert abs(lag.s(int(11e9)) - 0.2) < 1e-9      # the 0.4 s answer is over 10 s old
    assert lag.s(int(16e9)) == 0.1


def test_a_rover_let_go_is_starting_until_it_is_seen_moving():
    import time

    from fleet.records import VehicleStatus
    from fleet.sepstate import KeeperState

    s = KeeperState()
    at = lambda x, v=0.0: VehicleStatus(vehicle="ugv1", sysid=1, time_ns=time.time_ns(), x_m=x, y_m=0.0,  # noqa: E731
                                        ground_speed_m_s=v)
    assert not s.still_starting("ugv1", at(0.0), 0)
    s.let_go("ugv1", 0)
    assert s.still_starting("ugv1", at(0.05), int(1e9))
    assert not s.still_starting("ugv1", at(0.5), int(1.1e9)) and "ugv1" not in s.starting
    s.let_go("ugv1", int(2e9))
    assert s.still_starting("ugv1", at(0.5), int(3e9)) and not s.still_starting("ugv1", at(0.5), int(8e9))
