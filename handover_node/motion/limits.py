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
the same limits. ``clipped_ticks`` counts the ticks of :meth:`LimitFilter.step` with a reference
on which some joint's ``a_des`` lay outside the interval (or the braking branch overrode it): the
ticks on which the limits, not the reference, shaped the command.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from handover_node.robot import A_MAX, J_MAX, Q_MAX, Q_MIN, V_MAX
from handover_node.motion.config import LimitConfig

__all__ = ['JointLimits', 'LimitFilter']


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
        return cls(Q_MIN + m, Q_MAX - m, V_MAX * cfg.velocity_scale,
                   A_MAX * cfg.acceleration_scale, J_MAX * cfg.jerk_scale)


def _a_hat1(x: float, jmax: float, dt: float) -> float:
    """Largest acceleration that full-jerk braking to zero turns into at most x of velocity."""
    return jmax * (math.sqrt(dt * dt + 2.0 * max(x, 0.0) / jmax) - dt)


def _v_stop(dist: float, ab: float, c: float, kp: float) -> float:
    """Velocity from which the braking curve stops within ``dist`` (0 for dist <= 0)."""
    if dist <= 0.0:
        return 0.0
    return min(kp * dist, ab * (math.sqrt(c * c + 2.0 * dist / ab) - c))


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
        self._lo_t = (lim.q_min + cfg.target_margin).tolist()
        self._hi_t = (lim.q_max - cfg.target_margin).tolist()
        self._ab = (0.5 * lim.a_max).tolist()
        self._c = (0.5 * lim.a_max / lim.j_max + 2.0 * self.dt).tolist()
        self._lim = list(zip(lim.q_min.tolist(), lim.q_max.tolist(), lim.v_max.tolist(),
                             lim.a_max.tolist(), lim.j_max.tolist()))
        self._p, self._v, self._a = [0.0] * 7, [0.0] * 7, [0.0] * 7
        self.p = np.zeros(7)
        self.v = np.zeros(7)
        self.a = np.zeros(7)
        self._ready = False
        #: ticks with a reference on which the limits changed some joint's acceleration
        self.clipped_ticks = 0
        self._clipped = False

    @property
    def ready(self) -> bool:
        """Tell whether :meth:`reset` has been called."""
        return self._ready

    def reset(self, q: np.ndarray, dq: np.ndarray | None = None,
              ddq: np.ndarray | None = None) -> None:
        """Start from the measured state ``(q, q̇, q̈)`` (q̇, q̈ default 0, clipped to the limits).

        Raises ValueError on a non-finite or wrongly sized q, dq or ddq. The limits are
        guaranteed from states the filter can brake from (see the module docstring); a measured
        state moving fast right at a position limit cannot be helped.
        """
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError(f'q must be a finite (7,) vector, got {q}')
        v = np.zeros(7) if dq is None else np.asarray(dq, dtype=float).reshape(-1)
        if v.shape != (7,) or not np.all(np.isfinite(v)):
            raise ValueError(f'dq must be a finite (7,) vector, got {dq}')
        acc = np.zeros(7) if ddq is None else np.asarray(ddq, dtype=float).reshape(-1)
        if acc.shape != (7,) or not np.all(np.isfinite(acc)):
            raise ValueError(f'ddq must be a finite (7,) vector, got {ddq}')
        self.p = q.copy()
        self.v = np.clip(v, -self.limits.v_max, self.limits.v_max)
        self.a = np.clip(acc, -self.limits.a_max, self.limits.a_max)
        self._p, self._v, self._a = self.p.tolist(), self.v.tolist(), self.a.tolist()
        self._ready = True

    def step(self, q_ref: np.ndarray | None, dq_ref: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one tick towards q_ref (7,); NaN entries (or None) hold that joint.

        Returns copies of the commanded position, velocity and acceleration (7,).
        """
        if not self._ready:
            raise RuntimeError('LimitFilter.step before reset()')
        if q_ref is None:
            ref = [math.nan] * 7
        else:
            ref = np.asarray(q_ref, dtype=float).reshape(7).tolist()
        ff = [0.0] * 7
        kf = self.cfg.velocity_feedforward
        if dq_ref is not None and kf > 0:
            ff = (np.asarray(dq_ref, dtype=float).reshape(7) * kf).tolist()
        p_out, v_out, a_out = self._p, self._v, self._a
        self._clipped = False
        for i in range(7):
            p_out[i], v_out[i], a_out[i] = self._step1(i, p_out[i], v_out[i], a_out[i],
                                                       ref[i], ff[i])
        if self._clipped and q_ref is not None:
            self.clipped_ticks += 1
        self.p = np.array(p_out)
        self.v = np.array(v_out)
        self.a = np.array(a_out)
        return self.p.copy(), self.v.copy(), self.a.copy()

    def _step1(self, i: int, p: float, v: float, a: float, ref: float, ff: float
               ) -> tuple[float, float, float]:
        """One tick of joint i (scalar maths: 7 joints are cheaper in floats than in numpy)."""
        dt = self.dt
        lo_q, hi_q, vm, am, jm = self._lim[i]
        ab, c, kp, kv, guard = self._ab[i], self._c[i], self.cfg.kp, self.cfg.kv, self.guard
        cap_hi = min(_v_stop(hi_q - p - guard, ab, c, kp), vm)
        cap_lo = min(_v_stop(p - lo_q - guard, ab, c, kp), vm)
        if ref == ref:  # not NaN
            e = min(max(ref, self._lo_t[i]), self._hi_t[i]) - p
            v_des = math.copysign(_v_stop(abs(e), ab, c, kp), e)
            if ff == ff:
                v_des += ff
        else:
            v_des = 0.0
        v_des = min(max(v_des, -cap_lo), cap_hi)
        dv = v_des - v
        a_des = math.copysign(min(kv * abs(dv), _a_hat1(abs(dv), jm, dt)), dv)
        tracked = a_des
        if v > cap_hi:
            a_des = min(a_des, -am)
        elif v < -cap_lo:
            a_des = max(a_des, am)
        jdt = jm * dt
        lo = max(a - jdt, -am, -_a_hat1(vm + v, jm, dt))
        hi = min(a + jdt, am, _a_hat1(vm - v, jm, dt))
        if lo <= hi:
            a_new = min(max(a_des, lo), hi)
        else:  # unreachable from the invariant set; brake the acceleration towards 0
            a_new = min(max(0.0, a - jdt), a + jdt)
        if a_new != tracked:
            self._clipped = True
        v_new = v + a_new * dt
        return p + v_new * dt, v_new, a_new

    def hold(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one tick decelerating to a stop (within the limits)."""
        return self.step(None)
