"""The scripted person: body model, perception and the player that runs a scenario (numpy only).

Person model (robot base frame ``panda_link0``): the torso is at ``(x, y, 0.45)`` with heading
``yaw`` (``pi`` faces the robot); the person's left is the heading rotated by +90 degrees.  A hand
at extension ``e`` in [0, 1] lies ``0.10 + 0.40 e`` m forward along the heading, 0.20 m to its
side and at height ``0.45 - 0.35 (1 - e) - 0.05 e`` m.  Hands have the torso's orientation.

:class:`PersonPlayer` is the person stage of the handover: ``human_sim`` publishes what it
samples, the lock-step evaluation feeds the same samples to the other stages.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from handover_node.quaternions import yaw_to_quat_xyzw
from sim_bridge.scenario import Scenario

__all__ = ['PersonState', 'person_state', 'person_poses', 'poses_of', 'hand_position',
           'in_dropout', 'perceive', 'add_perception', 'PersonPlayer', 'TORSO_HEIGHT']

TORSO_HEIGHT = 0.45
HAND_FORWARD_BASE = 0.10
HAND_FORWARD_REACH = 0.40
HAND_SIDE = 0.20
HAND_DROP = 0.35
HAND_RAISE_EXTENDED = 0.05


@dataclasses.dataclass(frozen=True)
class PersonState:
    """The interpolated person at one instant.

    Attributes
    ----------
    left, right : float
        Hand extensions in [0, 1].
    x, y, yaw : float
        Torso position (m) and heading (rad).

    """

    left: float
    right: float
    x: float
    y: float
    yaw: float


def person_state(scenario: Scenario, t: float) -> PersonState:
    """Return the person at time t (s), linearly interpolated, held before 0 and after the end."""
    times = scenario._times
    values = scenario._values
    row = [float(np.interp(t, times, values[:, k])) for k in range(values.shape[1])]
    return PersonState(*row)


def hand_position(x: float, y: float, yaw: float, extension: float, side: str) -> np.ndarray:
    """Return the position (m), shape (3,), of one hand of the person model.

    Parameters
    ----------
    x, y, yaw : float
        Torso position (m) and heading (rad).
    extension : float
        Hand extension in [0, 1].
    side : str
        ``'left'`` (heading rotated by +90 degrees) or ``'right'``.

    """
    if side not in ('left', 'right'):
        raise ValueError(f"side: expected 'left' or 'right', got {side!r}")
    forward = np.array([math.cos(yaw), math.sin(yaw)])
    lateral = np.array([-math.sin(yaw), math.cos(yaw)]) * (1.0 if side == 'left' else -1.0)
    xy = np.array([x, y]) + (HAND_FORWARD_BASE + HAND_FORWARD_REACH * extension) * forward \
        + HAND_SIDE * lateral
    z = TORSO_HEIGHT - HAND_DROP * (1.0 - extension) - HAND_RAISE_EXTENDED * extension
    return np.array([xy[0], xy[1], z])


def person_poses(scenario: Scenario,
                 t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the true body poses at time t (s).

    Returns
    -------
    torso_pos : ndarray, shape (3,)
    torso_quat_xyzw : ndarray, shape (4,)
        Also the orientation of both hands.
    left_pos, right_pos : ndarray, shape (3,)

    """
    return poses_of(person_state(scenario, t))


def poses_of(s: PersonState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the body poses ``(torso, torso_quat_xyzw, left, right)`` of a person state."""
    torso = np.array([s.x, s.y, TORSO_HEIGHT])
    return (torso, yaw_to_quat_xyzw(s.yaw),
            hand_position(s.x, s.y, s.yaw, s.left, 'left'),
            hand_position(s.x, s.y, s.yaw, s.right, 'right'))


def in_dropout(scenario: Scenario, t: float) -> bool:
    """Return True if t lies in a perception dropout [start, end)."""
    return any(start <= t < end for start, end in scenario.perception.dropouts)


def perceive(scenario: Scenario, t: float, rng: np.random.Generator
             ) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Return the perceived poses at time t: `person_poses` plus Gaussian position noise.

    The noise (std ``perception.noise`` m, independent per coordinate) is drawn from rng only
    when noise > 0, so noiseless scenarios do not consume random numbers.

    Returns
    -------
    tuple or None
        ``(torso_pos, torso_quat_xyzw, left_pos, right_pos)``, or None inside a dropout.

    """
    return add_perception(scenario, t, person_poses(scenario, t), rng)


def add_perception(scenario: Scenario, t: float,
                   poses: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                   rng: np.random.Generator
                   ) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Return the true ``poses`` at time t as the scenario's tracker sees them (see `perceive`)."""
    if in_dropout(scenario, t):
        return None
    torso, quat, left, right = poses
    sigma = scenario.perception.noise
    if sigma > 0.0:
        noise = rng.normal(0.0, sigma, size=(3, 3))
        torso, left, right = torso + noise[0], left + noise[1], right + noise[2]
    return torso, quat, left, right


class PersonPlayer:
    """Plays a scenario against a clock: the person stage of the handover.

    The timeline starts at ``start_ns`` of the clock (0 on simulated time: the timeline is the
    simulated time, and a restarted ``human_sim`` goes on where the person is), or at the first
    sample if None. A clock that jumps back before the start (a bag played in a loop, a
    simulator reset) restarts the timeline and the noise generator there.

    Parameters
    ----------
    scenario : Scenario
        The scenario to play.
    seed : int, optional
        Noise seed; defaults to ``scenario.seed``.
    rate : float, optional
        Perception rate (Hz); defaults to ``scenario.perception.rate``.
    start_ns : int, optional
        Clock time (ns) of the timeline's start.

    """

    def __init__(self, scenario: Scenario, seed: Optional[int] = None,
                 rate: Optional[float] = None, start_ns: Optional[int] = None) -> None:
        """Create a player (see the class docstring)."""
        self.scenario = scenario
        self.seed = scenario.seed if seed is None else int(seed)
        self.rate = float(rate) if rate else scenario.perception.rate
        self.start_ns: Optional[int] = None if start_ns is None else int(start_ns)
        self.rng = np.random.default_rng(self.seed)
        self.restarts = 0

    @property
    def period(self) -> float:
        """Return the time (s) between two samples."""
        return 1.0 / self.rate

    def timeline_time(self, now_ns: int) -> float:
        """Return the timeline time (s) at clock time now_ns, starting the timeline if needed."""
        if self.start_ns is None or now_ns < self.start_ns:
            if self.start_ns is not None:
                self.restarts += 1
                self.restart()
            self.start_ns = int(now_ns)
        return (now_ns - self.start_ns) * 1e-9

    def restart(self) -> None:
        """Start the person over at the timeline's start: the noise generator restarts."""
        self.rng = np.random.default_rng(self.seed)

    def state_at(self, t: float) -> PersonState:
        """Return the person at timeline time t (s)."""
        return person_state(self.scenario, t)

    def true_poses(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return the true body poses at timeline time t (s), as :func:`person_poses`."""
        return poses_of(self.state_at(t))

    def finished(self, now_ns: int) -> bool:
        """Return True once the timeline time has passed the scenario duration."""
        return self.start_ns is not None and \
            (now_ns - self.start_ns) * 1e-9 > self.scenario.duration

    def sample(self, now_ns: int
               ) -> tuple[float, Optional[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]]:
        """Return ``(t, poses)``: timeline time and `perceive` at that time (None if silent)."""
        t = self.timeline_time(now_ns)
        return t, add_perception(self.scenario, t, self.true_poses(t), self.rng)
