import pytest

from fleet.dropout import DropoutDetector

S = 1_000_000_000


def test_first_signal_wins_and_later_ones_are_ignored():
    d = DropoutDetector(["a", "b", "c"], status_timeout_s=1.0)
    loss = d.declare("b", "liveliness", 5 * S, "token gone")
    assert loss is not None and loss.cause == "liveliness" and loss.detected_ns == 5 * S
    assert d.declare("b", "liveliness", 6 * S) is None  # duplicate DELETE
    assert d.declare("b", "heartbeat", 7 * S) is None   # late other signal
    assert d.alive() == ("a", "c")
    assert d.lost["b"].cause == "liveliness"
    assert d.ignored == [("b", "liveliness"), ("b", "heartbeat")]


def test_silence_declares_once_and_only_after_the_timeout():
    d = DropoutDetector(["a", "b"], status_timeout_s=1.0)
    d.status_seen("a", 0)
    d.status_seen("b", 0)
    assert d.check_silence(S) == []          # exactly at the timeout: not yet
    d.status_seen("a", int(1.5 * S))
    found = d.check_silence(int(1.6 * S))
    assert [l.vehicle for l in found] == ["b"] and found[0].cause == "silence"
    assert d.check_silence(10 * S) == [d.lost["a"]] or d.is_lost("a")
    assert d.check_silence(20 * S) == []     # nobody declared twice


def test_vehicle_without_any_status_is_not_judged_by_silence():
    d = DropoutDetector(["a"], status_timeout_s=0.5)
    assert d.check_silence(100 * S) == []


def test_status_after_loss_does_not_revive():
    d = DropoutDetector(["a"], status_timeout_s=0.5)
    d.declare("a", "heartbeat", 1)
    d.status_seen("a", 2)
    assert d.is_lost("a") and d.alive() == ()


def test_unknown_vehicle_and_bad_cause():
    d = DropoutDetector(["a"])
    assert d.declare("zz", "liveliness", 1) is None
    with pytest.raises(ValueError, match="cause"):
        d.declare("a", "gremlins", 1)
    with pytest.raises(ValueError):
        DropoutDetector(["a"], status_timeout_s=0)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SIGNALS = st.lists(st.tuples(st.sampled_from(["a", "b", "c", "x"]),
                             st.sampled_from(["liveliness", "silence", "heartbeat", "assignment", "status"]),
                             st.integers(0, 10 * S)), max_size=40)


@settings(max_examples=200, deadline=None)
@given(SIGNALS)
def test_any_signal_sequence_declares_each_vehicle_at_most_once_by_its_first_signal(signals):
    d = DropoutDetector(["a", "b", "c"], status_timeout_s=1.0)
    declared = []
    first = {}
    for v, cause, t in sorted(signals, key=lambda s: s[2]):
        if cause == "status":
            d.status_seen(v, t)
            declared += d.check_silence(t)
            continue
        if v in ("a", "b", "c") and v not in first:
            first[v] = cause
        loss = d.declare(v, cause, t)
        if loss:
            declared.append(loss)
    names = [l.vehicle for l in declared]
    assert len(names) == len(set(names))
    assert set(names) == set(d.lost) and "x" not in names
    for v, cause in first.items():
        assert d.lost[v].cause in (cause, "silence")
    assert set(d.alive()) == {"a", "b", "c"} - set(names)


# -- our own link: a router restart is not a dropout -------------------------------------------

def test_while_our_link_is_down_nobody_is_judged_and_the_grace_window_follows():
    d = DropoutDetector(["a", "b"], status_timeout_s=1.0, settle_s=0.1, grace_s=3.0)
    for v in "ab":
        d.status_seen(v, 0)
        d.presence(v, True, 0)
    d.link_down(int(0.5 * S))
    assert d.declare("a", "liveliness", int(0.5 * S), "token gone") is None
    d.presence("a", False, int(0.5 * S))
    d.presence("b", False, int(0.5 * S))
    assert d.check(20 * S) == []                        # silent for 20 s, but our link is down
    d.link_up(20 * S)
    assert d.check(int(21.5 * S)) == []                 # within the grace window
    d.presence("a", True, int(21 * S))                  # a came back within the grace
    d.status_seen("a", int(22.5 * S))
    found = d.check(23 * S)                             # the grace is over: b's token never came back
    assert [(l.vehicle, l.cause) for l in found] == [("b", "liveliness")]
    assert "not back" in found[0].detail
    assert d.alive() == ("a",)
    assert d.check(int(23.4 * S)) == []
    assert [l.vehicle for l in d.check(int(23.6 * S))] == ["a"]  # then the usual rules: a silent for 1 s
    assert d.outages[0].duration_s == 19.5
    assert ("a", "liveliness") in d.suppressed


def test_a_delete_just_before_the_link_goes_is_set_aside_after_the_settle_window():
    d = DropoutDetector(["a"], status_timeout_s=1.5, settle_s=0.2)
    d.status_seen("a", 0)
    assert d.declare("a", "liveliness", 1 * S) is None  # deferred: is it our link?
    assert d.next_due_s(1 * S) == pytest.approx(0.2)
    d.link_down(int(1.05 * S))                         # yes: the router's close came right after
    d.link_up(2 * S)
    assert d.check(int(1.3 * S)) == [] and d.check(3 * S) == []
    assert d.suppressed == [("a", "liveliness")] and d.alive() == ("a",)


def test_a_delete_with_our_link_up_is_a_loss_once_settled():
    d = DropoutDetector(["a"], status_timeout_s=1.5, settle_s=0.2)
    d.status_seen("a", 0)
    assert d.declare("a", "liveliness", 1 * S, "token gone") is None
    assert d.check(int(1.1 * S)) == []
    (loss,) = d.check(int(1.25 * S))
    assert loss.cause == "liveliness" and loss.detected_ns == 1 * S  # when it was observed


def test_a_token_back_within_the_settle_window_is_a_flap_not_a_loss():
    d = DropoutDetector(["a"], settle_s=0.2)
    d.declare("a", "liveliness", 1 * S)
    d.presence("a", True, int(1.1 * S))
    assert d.check(2 * S) == [] and d.alive() == ("a",)


def test_heartbeat_and_assignment_are_not_set_aside_by_a_blip_and_immediate_skips_the_settle():
    d = DropoutDetector(["a", "b", "c"], settle_s=0.2)
    d.link_down(1 * S)
    d.link_up(2 * S)
    assert d.declare("a", "heartbeat", int(2.1 * S)).cause == "heartbeat"  # a status said so: real
    assert d.declare("b", "assignment", int(2.1 * S)).cause == "assignment"
    assert d.declare("c", "liveliness", 10 * S, "never came up", immediate=True).cause == "liveliness"


def test_readmit_takes_a_lost_vehicle_back_and_keeps_its_loss_in_the_history():
    d = DropoutDetector(["a", "b"], status_timeout_s=1.0)
    d.status_seen("a", 0)
    loss = d.declare("a", "silence", 2 * S)
    assert d.readmit("a", 5 * S) == loss
    assert d.alive() == ("a", "b") and d.losses == (loss,) and d.lost == {}
    assert d.check(int(5.5 * S)) == []                 # its silence clock starts again
    again = d.declare("a", "liveliness", 7 * S)        # and it can be lost again
    assert again is not None and d.losses == (loss, again)
    assert d.readmit("b", 8 * S) is None               # b was never lost
