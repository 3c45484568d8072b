"""Reproducible demonstrations: task-space key poses → Pinocchio IK → joint paths over the phase.

The phase-state machine already gives every transition a bell-shaped speed in time (its phase
rises like a logistic), so a path that is itself shaped like a minimum-jerk reach over the phase
would shape the speed twice: the mixed reference would peak at about 1.9 times the speed of the
phase and concentrate the whole reach in its middle. The demonstrations therefore follow the
phase (``demos.profile: phase``, :func:`piecewise_phase`): each segment between key poses is a
cubic Hermite curve that moves at the rate of the phase at the ends of the transition and comes
to rest at its via points (where a grasp dwells or the path turns). ``profile: min_jerk``
(:func:`piecewise_min_jerk`) keeps every segment minimum-jerk over the phase.

Each transition of the motion config is demonstrated ``n_demos`` times with seeded variation of
its key poses (task-space noise, larger at the offer poses so that the learned ProMP can be
conditioned on any hand position nearby) and of its via-point phases;
:class:`~handover_node.motion.library.MotionLibrary` learns the primitives from them.
"""

from __future__ import annotations

import numpy as np

from handover_node.motion.kinematics import DOWN, IKStatus, PandaKinematics
from handover_node.motion.config import MotionConfig, TransitionSpec

__all__ = ['min_jerk', 'solve_key_poses', 'piecewise_min_jerk', 'piecewise_phase',
           'PROFILES', 'demonstrate']


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` of τ clipped to [0, 1]."""
    t = np.clip(tau, 0.0, 1.0)
    return t ** 3 * (10.0 - 15.0 * t + 6.0 * t * t)


def piecewise_min_jerk(z: np.ndarray, knots: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Joint trajectory (T, 7) through ``points`` (K, 7) at phases ``knots`` (K,), min-jerk."""
    out = np.empty((z.size, points.shape[1]))
    for k in range(len(knots) - 1):
        z0, z1 = knots[k], knots[k + 1]
        sel = (z >= z0) & (z <= z1) if k == len(knots) - 2 else (z >= z0) & (z < z1)
        s = min_jerk((z[sel] - z0) / (z1 - z0))[:, None]
        out[sel] = points[k] + s * (points[k + 1] - points[k])
    return out


def piecewise_phase(z: np.ndarray, knots: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Joint path (T, 7) through ``points`` (K, 7) at ``knots`` (K,) that follows the phase.

    Cubic Hermite segments: at the two ends of the transition a moving segment keeps its mean
    rate (the path advances with the phase), at every via point and at the ends of a dwell (a
    repeated point) it is at rest. A single segment is a straight line in joint space.
    """
    out = np.empty((z.size, points.shape[1]))
    last = len(knots) - 2
    for k in range(last + 1):
        z0, z1 = knots[k], knots[k + 1]
        sel = (z >= z0) & (z <= z1) if k == last else (z >= z0) & (z < z1)
        tau = ((z[sel] - z0) / (z1 - z0))[:, None]
        delta = points[k + 1] - points[k]
        # tangents in units of the segment: 1 = its mean rate, 0 = at rest
        m0 = 1.0 if k == 0 else 0.0
        m1 = 1.0 if k == last else 0.0
        h = (tau ** 3 * (-2.0) + tau ** 2 * 3.0
             + m0 * (tau ** 3 - 2.0 * tau ** 2 + tau) + m1 * (tau ** 3 - tau ** 2))
        out[sel] = points[k] + h * delta
    return out


#: Demonstration profiles over the phase (``demos.profile``).
PROFILES = {'phase': piecewise_phase, 'min_jerk': piecewise_min_jerk}


def solve_key_poses(config: MotionConfig, kin: PandaKinematics) -> dict[str, np.ndarray]:
    """IK of every key pose (in config order, each seeded from the previous solution)."""
    out: dict[str, np.ndarray] = {}
    seed = None
    for name, kp in config.key_poses.items():
        if kp.joints is not None:
            q = np.clip(np.array(kp.joints, dtype=float), kin.q_lo, kin.q_hi)
        else:
            res = kin.solve(np.array(kp.position), DOWN, q_seed=seed, restarts=5)
            if res.status is not IKStatus.CONVERGED:
                raise ValueError(f'key_poses.{name}: IK {res.status.value} '
                                 f'(error {res.pos_error:.4f} m)')
            q = res.q
        out[name] = q
        seed = q
    return out


def _sample_pose(name: str, config: MotionConfig, kin: PandaKinematics,
                 nominal: dict[str, np.ndarray], offer_poses: set[str],
                 rng: np.random.Generator) -> np.ndarray:
    kp = config.key_poses[name]
    dc = config.demos
    if kp.joints is not None:
        q = nominal[name] + rng.normal(0.0, dc.joint_std, 7)
        return np.clip(q, kin.q_lo, kin.q_hi)
    std = dc.offer_std if name in offer_poses else dc.pos_std
    target = np.array(kp.position) + rng.normal(0.0, std, 3)
    q, _ = kin.ik(target, DOWN, q_seed=nominal[name])
    return q


def demonstrate(spec: TransitionSpec, config: MotionConfig, kin: PandaKinematics,
                nominal: dict[str, np.ndarray],
                rng: np.random.Generator) -> tuple[np.ndarray, list[np.ndarray]]:
    """Return phases (T,) and ``n_demos`` joint trajectories (T, 7) of one transition."""
    dc = config.demos
    z = np.linspace(0.0, 1.0, dc.n_samples)
    names = [config.states[spec.source].pose] + [p for p, _ in spec.vias] + \
        [config.states[spec.target].pose]
    base_knots = np.array([0.0] + [ph for _, ph in spec.vias] + [1.0])
    offer_poses = {s.pose for s in config.states.values() if s.hand is not None}
    demos = []
    for _ in range(dc.n_demos):
        sampled: dict[str, np.ndarray] = {}
        for n in names:  # a pose repeated in a transition (a dwell) is the same sample
            if n not in sampled:
                sampled[n] = _sample_pose(n, config, kin, nominal, offer_poses, rng)
        knots = base_knots.copy()
        if len(knots) > 2:
            knots[1:-1] += rng.normal(0.0, dc.phase_std, len(knots) - 2)
            knots[1:-1] = np.clip(np.sort(knots[1:-1]), 0.05, 0.95)
            knots[1:-1] = np.maximum.accumulate(knots[1:-1] + np.arange(len(knots) - 2) * 1e-3)
        points = np.stack([sampled[n] for n in names])
        demos.append(PROFILES[dc.profile](z, knots, points))
    return z, demos
