"""A discrete-time jerk-limited tracker: the joint command stream within the Panda's limits.

The filter state per joint is ``(p, v, a)`` and one tick of length ``dt`` is the chain

    a⁺ = a + j dt,   v⁺ = v + a⁺ dt,   p⁺ = p + v⁺ dt,

so the finite differences of the command stream are exactly ``v⁺``, ``a⁺`` and ``j``: bounding
them bounds what a consumer differentiating the stream sees. Each tick the filter chooses ``a⁺``
(equivalently the jerk ``j``) in the interval

    a − J dt ≤ a⁺ ≤ a + J dt                 (jerk)
    −A ≤ a⁺ ≤ A                              (acceleration)
    a⁺ ≤ Â(V − v),  a⁺ ≥ −Â(V + v)            (velocity braking)

with ``Â(x) = J(−dt + √(dt² + 2x/J))`` the largest acceleration from which braking to zero
acceleration at full jerk adds no more than ``x`` of velocity (the discrete sum is bounded by the
integral ``a²/2J``). The set ``{|v| ≤ V, v + a⁺²/2J ≤ V, v − a⁻²/2J ≥ −V}`` is invariant: from any
state in it, ``a⁺ = a − sign(a) min(|a|, J dt)`` satisfies all constraints and stays in it (the
bound decreases by ``J dt²/2`` per braking tick), so the interval is never empty and velocity,
acceleration and jerk limits hold on every tick, whatever the input.

Positions: the velocity command of the tracker is capped by the braking curve of the remaining
distance to each position limit, ``V_stop(D) = min(k_p D, A_b(−c + √(c² + 2D/A_b)))`` with half
the acceleration budget ``A_b = A/2`` and ``c = A_b/J + 2 dt`` (the jerk ramp and the discrete
delay); above the curve the filter brakes with the full ``A``. The reserve ``A − A_b`` absorbs the
velocity loop's lag, targets are clipped ``target_margin`` inside the limits, and a guard of
``guard`` rad is kept on top; the property tests check the result on random, jumping and NaN
streams.

Within these bounds the tracker is a cascade: ``v_des = sign(e) V_stop(|e|) + f v_ref`` from the
position error ``e``, then ``a_des = sign(Δv) min(k_v |Δv|, Â(|Δv|))`` (no velocity overshoot),
clipped to the interval above. ``hold()`` tracks ``v_des = 0``: it decelerates to a stop within
the same limits.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handover_node.kinematics import Q_MAX, Q_MIN
from handover_node.motion_config import LimitConfig

__all__ = ['JointLimits', 'LimitFilter', 'FRANKA_V', 'FRANKA_A', 'FRANKA_J']

FRANKA_V = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
FRANKA_A = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
FRANKA_J = np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Per-joint limits (7,): positions (rad), velocity, acceleration, jerk (rad/s^k)."""

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray

    def __post_init__(self) -> None:
        """Validate shapes and signs."""
        for f in ('q_min', 'q_max', 'v_max', 'a_max', 'j_max'):
            v = np.asarray(getattr(self, f), dtype=float)
            if v.shape != (7,) or not np.all(np.isfinite(v)):
                raise ValueError(f'JointLimits.{f} must be a finite (7,) vector')
            object.__setattr__(self, f, v)
        if np.any(self.q_max <= self.q_min):
            raise ValueError('JointLimits.q_max must exceed q_min on every joint')
        for f in ('v_max', 'a_max', 'j_max'):
            if np.any(getattr(self, f) <= 0):
                raise ValueError(f'JointLimits.{f} must be > 0')

    @classmethod
    def franka(cls, cfg: LimitConfig = LimitConfig()) -> 'JointLimits':
        """Franka's published limits with the margins of ``cfg``."""
        m = cfg.position_margin
        return cls(Q_MIN + m, Q_MAX - m, FRANKA_V * cfg.velocity_scale,
                   FRANKA_A * cfg.acceleration_scale, FRANKA_J * cfg.jerk_scale)


def _a_hat(x: np.ndarray, jmax: np.ndarray, dt: float) -> np.ndarray:
    """Largest acceleration that full-jerk braking to zero turns into at most x of velocity."""
    return jmax * (np.sqrt(dt * dt + 2.0 * np.maximum(x, 0.0) / jmax) - dt)


class LimitFilter:
    """Jerk-limited tracker of a joint position reference at a fixed tick ``dt``.

    Parameters
    ----------
    limits : JointLimits
    dt : float
        Tick (s), e.g. 1/250.
    cfg : LimitConfig
        Gains ``kp``, ``kv``, ``target_margin`` and ``velocity_feedforward``.
    guard : float
        Extra position reserve (rad) of the braking curve.
    """

    def __init__(self, limits: JointLimits, dt: float, cfg: LimitConfig = LimitConfig(),
                 guard: float = 0.002) -> None:
        if not (np.isfinite(dt) and 0 < dt <= 0.1):
            raise ValueError(f'dt must be in (0, 0.1] s, got {dt!r}')
        self.limits = limits
        self.dt = float(dt)
        self.cfg = cfg
        self.guard = float(guard)
        lim = limits
        self._lo_t = lim.q_min + cfg.target_margin
        self._hi_t = lim.q_max - cfg.target_margin
        self._ab = 0.5 * lim.a_max
        self._c = self._ab / lim.j_max + 2.0 * self.dt
        self.p = np.zeros(7)
        self.v = np.zeros(7)
        self.a = np.zeros(7)
        self._ready = False

    @property
    def ready(self) -> bool:
        """True after :meth:`reset`."""
        return self._ready

    def reset(self, q: np.ndarray, dq: np.ndarray | None = None) -> None:
        """Start from the measured state ``(q, q̇, q̈ = 0)``; q̇ is clipped to the velocity limit."""
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError(f'q must be a finite (7,) vector, got {q}')
        v = np.zeros(7) if dq is None else np.asarray(dq, dtype=float).reshape(-1)
        if v.shape != (7,) or not np.all(np.isfinite(v)):
            raise ValueError(f'dq must be a finite (7,) vector, got {dq}')
        self.p = q.copy()
        self.v = np.clip(v, -self.limits.v_max, self.limits.v_max)
        self.a = np.zeros(7)
        self._ready = True

    def _v_stop(self, dist: np.ndarray) -> np.ndarray:
        d = np.maximum(dist - self.guard, 0.0)
        curve = self._ab * (np.sqrt(self._c ** 2 + 2.0 * d / self._ab) - self._c)
        return np.minimum(self.cfg.kp * d, curve)

    def step(self, q_ref: np.ndarray | None, dq_ref: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one tick towards q_ref (7,); NaN entries (or None) hold that joint.

        Returns copies of the commanded position, velocity and acceleration (7,).
        """
        if not self._ready:
            raise RuntimeError('LimitFilter.step before reset()')
        lim = self.limits
        p, v, a, dt = self.p, self.v, self.a, self.dt
        cap_hi = np.minimum(self._v_stop(lim.q_max - p), lim.v_max)
        cap_lo = np.minimum(self._v_stop(p - lim.q_min), lim.v_max)
        if q_ref is None:
            v_des = np.zeros(7)
        else:
            ref = np.asarray(q_ref, dtype=float).reshape(7)
            ok = np.isfinite(ref)
            e = np.where(ok, np.clip(ref, self._lo_t, self._hi_t) - p, 0.0)
            v_des = np.sign(e) * self._v_stop(np.abs(e) + self.guard)
            if dq_ref is not None and self.cfg.velocity_feedforward > 0:
                ff = np.asarray(dq_ref, dtype=float).reshape(7)
                ff = np.where(np.isfinite(ff) & ok, ff, 0.0)
                v_des = v_des + self.cfg.velocity_feedforward * ff
        v_des = np.clip(v_des, -cap_lo, cap_hi)
        dv = v_des - v
        a_des = np.sign(dv) * np.minimum(self.cfg.kv * np.abs(dv), _a_hat(np.abs(dv), lim.j_max,
                                                                           dt))
        a_des = np.where(v > cap_hi, np.minimum(a_des, -lim.a_max), a_des)
        a_des = np.where(v < -cap_lo, np.maximum(a_des, lim.a_max), a_des)
        jdt = lim.j_max * dt
        lo = np.maximum.reduce([a - jdt, -lim.a_max, -_a_hat(lim.v_max + v, lim.j_max, dt)])
        hi = np.minimum.reduce([a + jdt, lim.a_max, _a_hat(lim.v_max - v, lim.j_max, dt)])
        brake = np.clip(0.0, a - jdt, a + jdt)
        a_new = np.where(lo <= hi, np.clip(a_des, lo, hi), brake)
        v_new = v + a_new * dt
        p_new = p + v_new * dt
        self.p, self.v, self.a = p_new, v_new, a_new
        return p_new.copy(), v_new.copy(), a_new.copy()

    def hold(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one tick decelerating to a stop (within the limits)."""
        return self.step(None)
