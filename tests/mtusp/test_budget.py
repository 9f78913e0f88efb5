"""mtusp.budget: what a deadline cut, said in words."""

from __future__ import annotations

from mtusp.budget import cuts


def test_cuts_name_each_thing_a_deadline_took_and_nothing_else():
    assert cuts(complete_setup=True, candidates=900, iterations=12, merged=1) == ()
    got = cuts(complete_setup=False, candidates=300, iterations=0, merged=2)
    assert got == ("planned on cells 2 x 2 merged",
                   "the set-up stopped before the finest viewpoint levels (300 candidates kept)",
                   "no search: the first plan is the plan")
