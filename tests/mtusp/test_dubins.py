"""mtusp.dubins: the six words' closed forms reach the goal pose, and the samplers follow them."""

import math

import numpy as np
import pytest

from mtusp import dubins


def _poses(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-math.pi, math.pi, n)])


def test_a_straight_goal_ahead_is_lsl_and_rsr_of_pure_straight():
    out = dubins.solve(np.array([[0.0, 0.0, 0.0]]), np.array([[4.0, 0.0, 0.0]]), 1.0)
    assert out.shape == (1, 6, 3)
    for w in (0, 1):  # LSL, RSR: no turn, 4 m straight
        assert out[0, w] == pytest.approx([0.0, 4.0, 0.0], abs=1e-9)
    assert np.nanmin(out[0].sum(axis=1)) == pytest.approx(4.0)


def test_every_finite_word_ends_at_the_goal_pose_when_sampled():
    start, goal = _poses(30, 1), _poses(30, 2)
    radius = 1.5
    out = dubins.solve(start, goal, radius)
    assert np.isfinite(out).all(axis=2).any(axis=1).all()  # some word always joins two poses
    for n in range(len(start)):
        for w, word in enumerate(dubins.WORDS):
            if not np.isfinite(out[n, w]).all():
                continue
            pts = dubins.sample(start[n], word, out[n, w], radius, 0.1)
            assert pts[0] == pytest.approx(start[n], abs=1e-9)
            assert pts[-1, :2] == pytest.approx(goal[n, :2], abs=1e-5)
            assert math.cos(pts[-1, 2] - goal[n, 2]) == pytest.approx(1.0, abs=1e-9)
            steps = np.hypot(*np.diff(pts[:, :2], axis=0).T)
            assert steps.max() <= 0.1 + 1e-9  # chords no longer than the arc step


def test_the_shortest_word_is_never_shorter_than_the_straight_line():
    start, goal = _poses(50, 3), _poses(50, 4)
    best = dubins.solve(start, goal, 2.0).sum(axis=2).min(axis=1)
    assert (best >= np.hypot(*(goal[:, :2] - start[:, :2]).T) - 1e-9).all()


def test_sample_many_matches_sample_and_numbers_its_pieces():
    start, goal = _poses(5, 5), _poses(5, 6)
    out = dubins.solve(start, goal, 1.0)
    words = np.array([int(np.argmin(out[n].sum(axis=1))) for n in range(5)])
    lengths = out[np.arange(5), words]
    xy, piece = dubins.sample_many(start, words, lengths, 1.0, 0.25)
    assert (np.diff(piece) >= 0).all() and set(piece.tolist()) == set(range(5))
    for n in range(5):
        mine = xy[piece == n]
        assert mine[0] == pytest.approx(start[n, :2], abs=1e-9)
        assert mine[-1] == pytest.approx(goal[n, :2], abs=1e-5)
