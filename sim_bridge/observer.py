"""The legibility observer: which goal is a moving end effector heading to (numpy only).

The goal-inference model of Dragan, Lee and Srinivasa (2013, "Legibility and predictability of
robot motion"): an observer who has seen the path ``xi`` from its start ``S`` to the current
point ``Q`` and expects the mover to be efficient with cost ``C`` (here ``beta`` times the path
length) believes in goal ``G`` with

    P(G | xi_S->Q) ∝ exp(-C(xi_S->Q) - V_G(Q)) / exp(-V_G(S)) P(G),

where ``V_G(X) = beta |X - G|`` is the cost of the straight path from ``X`` to ``G``. The path's
own cost is the same for every goal and cancels in the normalisation: what counts is how much
nearer each goal the path has come. :func:`legibility` is their legibility integral
``∫ P(G* | xi_S->xi(t)) (T - t) dt / ∫ (T - t) dt`` over a recorded path.
"""

from __future__ import annotations

from typing import Mapping, Optional, Sequence

import numpy as np

__all__ = ['GoalObserver', 'goal_probabilities', 'legibility', 'time_to_belief']


def goal_probabilities(start: np.ndarray, point: np.ndarray, goals: np.ndarray, beta: float,
                       prior: Optional[np.ndarray] = None) -> np.ndarray:
    """Return P(G | path from ``start`` to ``point``), shape (k,), for goals of shape (k, 3)."""
    goals = np.asarray(goals, dtype=float)
    progress = np.linalg.norm(goals - np.asarray(start, dtype=float), axis=1) \
        - np.linalg.norm(goals - np.asarray(point, dtype=float), axis=1)
    logits = beta * progress
    if prior is not None:
        logits = logits + np.log(np.asarray(prior, dtype=float))
    logits -= logits.max()
    p = np.exp(logits)
    return p / p.sum()


class GoalObserver:
    """An observer of one reach: starts at a point, then reads each new point of the path.

    Parameters
    ----------
    names : sequence of str
        The goals' names (the person's hands: ``left``, ``right``).
    beta : float
        Rationality (1/m): how sharply the belief follows the progress towards a goal.

    """

    def __init__(self, names: Sequence[str], beta: float) -> None:
        """Create an observer that has seen nothing yet."""
        if not beta > 0.0:
            raise ValueError(f'beta: expected a positive number, got {beta!r}')
        self.names = tuple(names)
        self.beta = float(beta)
        self.start: Optional[np.ndarray] = None
        self.point: Optional[np.ndarray] = None

    def begin(self, start: Sequence[float]) -> None:
        """Start watching a reach at ``start`` (m)."""
        self.start = np.array(start, dtype=float)
        self.point = self.start.copy()

    def see(self, point: Sequence[float]) -> None:
        """Read the end effector at ``point`` (m); ignored before :meth:`begin`."""
        if self.start is not None:
            self.point = np.array(point, dtype=float)

    def belief(self, goals: Mapping[str, Sequence[float]]) -> dict:
        """Return ``{name: probability}`` at the goals' positions (uniform before begin)."""
        if self.start is None:
            return {name: 1.0 / len(self.names) for name in self.names}
        p = goal_probabilities(self.start, self.point,
                               np.array([goals[name] for name in self.names]), self.beta)
        return dict(zip(self.names, p.tolist()))


def _path_beliefs(path: np.ndarray, goals: np.ndarray, beta: float) -> np.ndarray:
    """Return P(G | path up to each point), shape (T, k), of a path of shape (T, 3)."""
    progress = np.linalg.norm(goals[None, :, :] - path[0][None, None, :], axis=2) \
        - np.linalg.norm(goals[None, :, :] - path[:, None, :], axis=2)
    logits = beta * progress
    logits -= logits.max(axis=1, keepdims=True)
    p = np.exp(logits)
    return p / p.sum(axis=1, keepdims=True)


def legibility(t: np.ndarray, path: np.ndarray, goals: np.ndarray, target: int,
               beta: float) -> float:
    """Return Dragan's legibility of a path towards goal ``target``, in [0, 1].

    ``t`` (shape (T,)) and ``path`` (shape (T, 3)) are the recorded reach from its start to its
    end; ``goals`` has shape (k, 3). The integral weighs early certainty most (``T - t``).
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2 or t[-1] <= t[0]:
        return float('nan')
    p = _path_beliefs(np.asarray(path, dtype=float), np.asarray(goals, dtype=float),
                      beta)[:, target]
    weight = t[-1] - t
    return float(np.trapezoid(p * weight, t) / np.trapezoid(weight, t))


def time_to_belief(t: np.ndarray, path: np.ndarray, goals: np.ndarray, target: int,
                   beta: float, level: float = 0.8) -> Optional[float]:
    """Return the time (s, from ``t[0]``) after which P(target) stays at or above ``level``."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return None
    p = _path_beliefs(np.asarray(path, dtype=float), np.asarray(goals, dtype=float),
                      beta)[:, target]
    below = np.flatnonzero(p < level)
    if below.size == 0:
        return 0.0
    if below[-1] == t.size - 1:
        return None
    return float(t[below[-1] + 1] - t[0])
