"""Where two moving discs first touch: a pass-through within one step, a near miss, the other's own samples."""

from __future__ import annotations

import pytest

from fleet.mock.contact import first_contact


def test_a_pass_through_within_one_step_is_found_where_the_discs_first_touch():
    own = ((0.0, 0.0, -5.0), (1.0, 0.0, 5.0))          # 10 m east in one step, straight through
    other = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))         # standing at the origin
    c = first_contact(own, other, 0.6, 0.0, 1.0)
    assert c is not None
    assert c.t_s == pytest.approx(0.44) and c.distance_m == pytest.approx(0.6)
    assert c.own_ne_m == pytest.approx((0.0, -0.6))


def test_passing_at_one_metre_is_no_contact_and_overlapping_is_contact_at_once():
    own = ((0.0, 0.0, -5.0), (1.0, 0.0, 5.0))
    assert first_contact(own, ((0.0, 1.0, 5.0), (1.0, 1.0, -5.0)), 0.6, 0.0, 1.0) is None
    parked = ((0.0, 0.0, 0.2), (1.0, 0.0, 0.2))        # 0.2 m apart from the start
    c = first_contact(((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), parked, 0.6, 0.0, 1.0)
    assert c.t_s == 0.0 and c.distance_m == pytest.approx(0.2)


def test_the_other_track_is_followed_between_its_own_samples():
    own = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    # the other comes from 3 m north to 0.1 m north at t = 0.5 and goes back: inside one own step
    other = ((0.0, 3.0, 0.0), (0.5, 0.1, 0.0), (1.0, 3.0, 0.0))
    c = first_contact(own, other, 0.6, 0.0, 1.0)
    assert c is not None and 0.0 < c.t_s < 0.5 and c.other_ne_m[0] == pytest.approx(0.6)
