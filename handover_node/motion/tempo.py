"""The tempo governor: how fast the phase may run so that the mixed reference stays trackable.

The controller tracks ``q_ref(t) = μ(Φ(t))``, whose velocity is ``μ'(Φ) dΦ/dt``: the primitives
fix the path, the phase-state machine the speed along it. When the mixture asks for more than
the arm may do, the phase slows, as a phase-stopping DMP or a speed-scaled trajectory controller
does, instead of the limit filter clipping the command. The governor computes the *tempo*
``κ`` in ``[min_tempo, 1]``, the factor by which psm_node advances its dynamics
(:meth:`~handover_node.decision.handover_psm.HandoverPSM.set_tempo`): a time scaling, the paths
of Λ and Φ unchanged, their rates times κ.

Each tick it takes the mixed reference velocity, which already carries the tempo last asked for,
and the TCP velocity it makes, and forms the demand at full tempo, ``v / κ``. The tempo that
keeps it within its bounds is

    κ* = min(1, min_j s_v V_j / |v̂_j|, min_j √(s_a A_j / |â_j|), v_tcp(d) / |v̂_tcp|),

with the joint velocity limits ``V`` taken at the share ``s_v`` (``velocity_share``), the
acceleration limits ``A`` at the share ``s_a`` (``acceleration_share``) for the acceleration the
path's curvature asks for, ``â = a / κ²`` (a time scaling by κ scales it by κ²), and a TCP
speed bound that falls with the distance ``d`` from the TCP to the person's nearest hand, in the
spirit of speed and separation monitoring (ISO/TS 15066): ``v_tcp(d) = near_speed`` within
``near_distance`` and rising linearly to ``far_speed`` at ``far_distance``, taken at the distance
the TCP reaches ``lookahead`` seconds on at its present speed. The reach thus
decelerates into the handover location and meets the hand slowly, whatever the primitive.

κ follows κ* at bounded rates (``fall_rate``, ``rise_rate`` per second): a tempo that jumps
would jump the reference velocity. Falling is fast, so the reference never runs far past its
bound; the limit filter stays the last safety net behind it.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from handover_node.motion.config import TempoConfig

__all__ = ['TempoGovernor', 'tcp_speed_bound']


def tcp_speed_bound(distance: Optional[float], cfg: TempoConfig) -> float:
    """Return the TCP speed bound (m/s) at ``distance`` (m) from the nearest hand (None: none).

    ``near_speed`` within ``near_distance``, ``far_speed`` from ``far_distance`` on (and with
    no hand perceived), linear between.
    """
    if distance is None or distance >= cfg.far_distance:
        return cfg.far_speed
    if distance <= cfg.near_distance:
        return cfg.near_speed
    share = (distance - cfg.near_distance) / (cfg.far_distance - cfg.near_distance)
    return cfg.near_speed + share * (cfg.far_speed - cfg.near_speed)


class TempoGovernor:
    """The tempo κ asked of the phase, from the reference's demand on the arm.

    Parameters
    ----------
    cfg : TempoConfig
    v_max : ndarray, shape (7,)
        Joint velocity limits (rad/s) the share ``velocity_share`` is taken of.
    dt : float
        The controller's tick (s).
    a_max : ndarray, shape (7,), optional
        Joint acceleration limits (rad/s²) the share ``acceleration_share`` is taken of (None:
        no acceleration bound).

    """

    def __init__(self, cfg: TempoConfig, v_max: np.ndarray, dt: float,
                 a_max: Optional[np.ndarray] = None) -> None:
        self.cfg = cfg
        self._v_allowed = cfg.velocity_share * np.asarray(v_max, dtype=float)
        self._a_allowed = (None if a_max is None
                           else cfg.acceleration_share * np.asarray(a_max, dtype=float))
        self.dt = float(dt)
        self.tempo = 1.0
        #: the tempo the bounds allowed on the last tick (before the rate limits)
        self.allowed = 1.0
        #: updates that returned a tempo below 1
        self.slowed_ticks = 0

    def reset(self) -> None:
        """Start again at full tempo."""
        self.tempo = 1.0
        self.allowed = 1.0

    def update(self, velocity: np.ndarray, tcp_velocity: np.ndarray,
               hand_distance: Optional[float], elapsed: Optional[float] = None,
               acceleration: Optional[np.ndarray] = None) -> float:
        """Return the tempo for the next tick from this tick's reference velocities.

        ``velocity`` (7,) is the mixed joint reference velocity (rad/s) and ``tcp_velocity``
        (3,) the TCP velocity it makes (m/s), both at the tempo last returned;
        ``hand_distance`` the TCP's distance to the nearest perceived hand (m, None: no hand);
        ``elapsed`` the time since the last update (s, default one tick); ``acceleration``
        (7,) the acceleration the mixed path's curvature asks for at that tempo (rad/s², None:
        not bounded).
        """
        cfg = self.cfg
        if not cfg.enabled:
            self.tempo = self.allowed = 1.0
            return 1.0
        kappa = self.tempo  # never below min_tempo
        allowed = 1.0
        v = np.abs(np.asarray(velocity, dtype=float))
        if np.all(np.isfinite(v)):
            demand = float(np.max(v / self._v_allowed)) / kappa
            if demand > 1.0:
                allowed = 1.0 / demand
        if acceleration is not None and self._a_allowed is not None:
            a = np.abs(np.asarray(acceleration, dtype=float))
            if np.all(np.isfinite(a)):
                demand = float(np.max(a / self._a_allowed)) / (kappa * kappa)
                if demand > 1.0:
                    allowed = min(allowed, 1.0 / math.sqrt(demand))
        speed = float(np.linalg.norm(tcp_velocity))
        tcp = speed / kappa
        ahead = None if hand_distance is None else max(hand_distance - cfg.lookahead * speed,
                                                       0.0)
        bound = tcp_speed_bound(ahead, cfg)
        if math.isfinite(tcp) and tcp > bound:
            allowed = min(allowed, bound / tcp)
        self.allowed = max(allowed, cfg.min_tempo)
        span = self.dt if elapsed is None else min(max(elapsed, self.dt), 0.1)
        step_down, step_up = cfg.fall_rate * span, cfg.rise_rate * span
        target = self.allowed
        self.tempo = min(max(target, self.tempo - step_down), self.tempo + step_up, 1.0)
        self.slowed_ticks += int(self.tempo < 1.0)
        return self.tempo
