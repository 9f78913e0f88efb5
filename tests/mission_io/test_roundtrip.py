"""The round-trip estimator that sets the mission protocol's waits (mission_io/roundtrip.py)."""

import pytest

from mission_io.roundtrip import MIN_WAIT_S, SLOW_LINK_FACTOR, RoundTrip


def test_before_any_sample_a_step_waits_the_callers_timeout():
    assert RoundTrip().wait_s(0.5) == 0.5
    assert RoundTrip().wait_s(0.05) == 0.05


def test_a_fast_link_resends_soon_and_a_slow_one_waits_for_its_answers():
    fast, slow = RoundTrip(), RoundTrip()
    for _ in range(20):
        fast.sample(0.004)
        slow.sample(0.6)
    assert fast.wait_s(0.5) == MIN_WAIT_S  # loopback: a lost message is resent after 0.1 s, not 0.5
    # 600 ms round trip: past the answer's arrival (no resend of every item), far below 4 x 0.5 s
    assert 0.6 < slow.wait_s(0.5) < 0.7
    assert RoundTrip().wait_s(0.03) == 0.03  # a caller's timeout below the floor is kept


def test_jitter_widens_the_wait_as_rfc_6298_says():
    rt = RoundTrip()
    for r in (0.1, 0.3) * 10:
        rt.sample(r)
    assert rt.srtt_s == pytest.approx(0.2, abs=0.03)
    # SRTT and RTTVAR worked through the 20 samples by hand (alpha 1/8, beta 1/4, the first sample R, R/2):
    # 0.1993 s and 0.1076 s, so SRTT + 4 RTTVAR = 0.6298 s
    assert rt.rttvar_s == pytest.approx(0.1076, abs=1e-4)
    assert rt.wait_s(0.5) == pytest.approx(0.6298, abs=1e-4)
    assert rt.wait_s(0.5) > 0.5


def test_a_timeout_doubles_the_wait_until_a_clean_sample_within_its_bounds():
    rt = RoundTrip()
    w = rt.wait_s(0.5)
    rt.timed_out(w)
    assert rt.wait_s(0.5) == 0.75  # Karn: the backed-off wait holds for the next steps too (a slow link)
    rt.sample(0.01)
    waits = []
    for _ in range(7):  # a fast link whose vehicle went: 0.1, 0.15... then the caller's timeout
        waits.append(rt.wait_s(0.5))
        rt.timed_out(waits[-1])
    assert waits == pytest.approx([MIN_WAIT_S, 0.15, 0.225, 0.3375, 0.5, 0.5, 0.5])
    rt.answered_resend(0.3)  # slower than the estimate: the back-off holds
    assert rt.wait_s(0.5) == 0.5
    rt.answered_resend(0.005)  # as quick as the link: the first copy was lost, not slow
    assert rt.wait_s(0.5) == MIN_WAIT_S
    slow = RoundTrip()
    for _ in range(5):
        slow.sample(1.5)
    for _ in range(6):
        slow.timed_out(slow.wait_s(0.5))
    assert slow.wait_s(0.5) == SLOW_LINK_FACTOR * 0.5  # never past the ceiling
