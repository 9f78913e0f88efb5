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
