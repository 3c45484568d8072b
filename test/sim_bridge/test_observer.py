"""The legibility observer: belief in the goal a path heads to, legibility, time to belief."""

import numpy as np
import pytest

from sim_bridge.observer import GoalObserver, goal_probabilities, legibility, time_to_belief

GOALS = np.array([[0.6, 0.2, 0.4], [0.6, -0.2, 0.4]])
START = np.array([0.4, 0.0, 0.3])


def test_no_progress_keeps_the_prior():
    """At the start, or moving equally towards both goals, the belief is the prior."""
    np.testing.assert_allclose(goal_probabilities(START, START, GOALS, 20.0), [0.5, 0.5])
    ahead = START + np.array([0.1, 0.0, 0.05])
    np.testing.assert_allclose(goal_probabilities(START, ahead, GOALS, 20.0), [0.5, 0.5])
    np.testing.assert_allclose(goal_probabilities(START, START, GOALS, 20.0, prior=[0.8, 0.2]),
                               [0.8, 0.2])


def test_progress_towards_a_goal_raises_its_belief_with_rationality():
    """The nearer the path has come to a goal, the surer; a higher beta is surer sooner."""
    point = START + np.array([0.05, 0.08, 0.02])
    low = goal_probabilities(START, point, GOALS, 5.0)
    high = goal_probabilities(START, point, GOALS, 30.0)
    assert 0.5 < low[0] < high[0] < 1.0
    assert goal_probabilities(START, GOALS[1], GOALS, 30.0)[1] > 0.99


def test_observer_is_uniform_until_it_begins_and_follows_goals():
    """Before begin the belief is uniform; after, it reads the latest point."""
    obs = GoalObserver(('left', 'right'), 20.0)
    goals = {'left': GOALS[0], 'right': GOALS[1]}
    obs.see(GOALS[0])
    assert obs.belief(goals) == {'left': 0.5, 'right': 0.5}
    obs.begin(START)
    obs.see(START + np.array([0.0, -0.1, 0.0]))
    b = obs.belief(goals)
    assert b['right'] > 0.8 and b['left'] == pytest.approx(1.0 - b['right'])
    with pytest.raises(ValueError, match='beta'):
        GoalObserver(('a',), 0.0)


def _reach(towards, bend, n=101):
    """Return (t, path): a straight reach from START to a goal, bent sideways by `bend` m."""
    s = np.linspace(0.0, 1.0, n)
    path = START + s[:, None] * (towards - START)
    path[:, 1] += bend * np.sin(np.pi * s)
    return s * 2.0, path


def test_a_path_that_leans_away_from_the_other_goal_is_more_legible():
    """Dragan's legibility: exaggerating away from the other goal raises it, and earlier."""
    t, straight = _reach(GOALS[1], 0.0)
    _, bent = _reach(GOALS[1], -0.08)
    plain, leaning = (legibility(t, p, GOALS, 1, 20.0) for p in (straight, bent))
    assert 0.5 < plain < leaning < 1.0
    assert time_to_belief(t, bent, GOALS, 1, 20.0) < time_to_belief(t, straight, GOALS, 1, 20.0)


def test_time_to_belief_is_none_when_never_sure_for_good():
    """A path that ends at neither goal is never believed for good; an empty one has no time."""
    t, path = _reach(np.array([0.6, 0.0, 0.4]), 0.0)
    assert time_to_belief(t, path, GOALS, 1, 20.0) is None
    assert time_to_belief(t[:0], path[:0], GOALS, 1, 20.0) is None
    assert np.isnan(legibility(t[:1], path[:1], GOALS, 1, 20.0))
