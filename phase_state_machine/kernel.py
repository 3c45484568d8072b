"""The fast private integrator of the phase-state machine (Euler-Maruyama, O(edges) per step).

It evaluates exactly the drift of :func:`phase_state_machine.dynamics.rhs` but caches every
coefficient (pre-multiplied by the sub-step ``h``), skips what is inactive (bias, speed, filter,
noise, enslavement, speed limit) and, for small graphs, folds ``ρ0 + ρΔ∘(T + G)`` and the bias
into dense matrices (a dense mat-vec is cheaper than a scatter below ``DENSE_MAX`` states).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from phase_state_machine.dynamics import (Model, coupling_entries, enslavement_term,
                                          speed_factor)
from phase_state_machine.exceptions import NumericalError
from phase_state_machine.params import PSMParams

__all__ = ['Kernel', 'DENSE_MAX']

DENSE_MAX = 48
MAX_SUBSTEPS = 100000
_CONVERGED = 1e-10


class Kernel:
    """Cached coefficients and the sub-stepped Euler-Maruyama update of ``x`` (in place)."""

    def __init__(self, model: Model, params: PSMParams, dense: Optional[bool] = None) -> None:
        """Precompute the constant parts; inputs start neutral."""
        self.model = model
        n = model.n
        e = model.src.size
        self.n = n
        self.dense = (n <= DENSE_MAX) if dense is None else bool(dense)
        al, be = model.alpha, model.beta
        self.alpha = al
        self.uniform_alpha = bool(np.all(al == al[0]))
        self.a0 = float(al[0])
        self.unit_beta = bool(np.all(be == 1.0))
        self.inv_beta = 1.0 / be
        self.inv_ab = 1.0 / (be * al)
        self.alpha2 = al * al
        self.gamma = model.gamma
        self.gamma2 = model.gamma == 2.0
        self.alpha_max = float(al.max())
        self.bias_sign = model.bias_signs
        self.tau = params.filter_time_constant
        self.eps = params.epsilon
        self.rng = np.random.default_rng(params.seed)
        self.limit = params.speed_limit
        self.max_substep = params.max_substep
        if self.dense:
            self.rho0 = (al[:, None] / be[None, :]) * (np.eye(n) - 1.0 - al[:, None] / al[None, :])
        # inputs: targets and filtered values
        self.g_target = np.ones(n)
        self.g = np.ones(n)
        self.b_target = np.zeros(e)
        self.b = np.zeros(e)
        self.speed_e = np.zeros(e)
        self.speed_s = np.zeros(n)
        self.phase_target = np.zeros(e)
        self.phase_gain = np.zeros(e)
        self.filtering = False
        self.eta_on = False
        self.ensl_on = False
        self._h = None
        self._rebuild_coupling()
        self._rebuild_bias()
        self._update_kappa()

    # -- inputs ---------------------------------------------------------------------------------
    def set_greediness(self, g: np.ndarray) -> None:
        """Set the greediness target (filtered if a time constant is set)."""
        self.g_target = g.astype(float).copy()
        if self.tau <= 0.0:
            self.g = self.g_target.copy()
            self._rebuild_coupling()
        self._refresh_filtering()
        self._update_kappa()

    def set_bias(self, b: np.ndarray) -> None:
        """Set the per-edge bias target (filtered if a time constant is set)."""
        self.b_target = b.astype(float).copy()
        if self.tau <= 0.0:
            self.b = self.b_target.copy()
            self._rebuild_bias()
        self._refresh_filtering()
        self._update_kappa()

    def set_speed(self, speed_edges: np.ndarray, speed_states: np.ndarray) -> None:
        """Set the speed exponents A of transitions and states."""
        self.speed_e = speed_edges.astype(float).copy()
        self.speed_s = speed_states.astype(float).copy()
        self.eta_on = bool(self.speed_e.any() or self.speed_s.any())
        self._update_kappa()

    def set_enslavement(self, target: np.ndarray, gain: np.ndarray) -> None:
        """Set per-edge phase targets and gains (1/s)."""
        self.phase_target = target.astype(float).copy()
        self.phase_gain = gain.astype(float).copy()
        self.ensl_on = bool(self.phase_gain.any())
        self._update_kappa()

    def reset_filters(self) -> None:
        """Jump the filtered inputs to their targets."""
        self.g = self.g_target.copy()
        self.b = self.b_target.copy()
        self._rebuild_coupling()
        self._rebuild_bias()
        self.filtering = False
        self._update_kappa()

    # -- coefficient caches -----------------------------------------------------------------------
    def _refresh_filtering(self) -> None:
        """Mark filtering active while a filtered input differs from its target."""
        self.filtering = self.tau > 0.0 and (not np.array_equal(self.g, self.g_target) or
                                             not np.array_equal(self.b, self.b_target))

    def _update_kappa(self) -> None:
        """Update the stiffness bound (1/s) that sets the number of Euler sub-steps."""
        gmax = max(float(np.max(np.abs(self.g_target))), float(np.max(np.abs(self.g))))
        amax = 0.0
        if self.speed_e.size:
            amax = max(amax, float(self.speed_e.max()))
        amax = max(amax, float(self.speed_s.max()))
        eta_max = 2.0 ** max(0.0, amax)
        bmax = 0.0
        if self.b.size:
            bmax = max(float(np.max(np.abs(self.b))), float(np.max(np.abs(self.b_target))))
        kmax = float(np.max(np.abs(self.phase_gain))) if self.phase_gain.size else 0.0
        avoid = 2.0 * self.alpha_max if (np.any(self.b < 0.0) or np.any(self.b_target < 0.0)) \
            else 0.0
        self.kappa = eta_max * self.alpha_max * max(1.0, 0.5 * (gmax + 1.0)) + bmax + \
            2.0 * kmax + avoid

    def _rebuild_coupling(self) -> None:
        """Recompute the entries of ρΔ∘(T + G) for the current (filtered) greediness.

        A gated entry ``v`` of a signed edge (sign σ) is active where ``σ s_i s_j >= 0``
        (``s = sign(x)``), i.e. it equals ``v/2 + (σ v/2) s_i s_j`` wherever it matters (on the
        planes ``x_i = 0`` or ``x_j = 0`` its contribution vanishes anyway). So the coupling is
        ``M_avg + D∘(s sᵀ)`` and its product with ``y`` is ``M_avg y + s∘(D (s∘y))``.
        """
        rows, cols, vals, edge = coupling_entries(self.model, self.g)
        gated = edge >= 0
        sig = self.model.signs[np.maximum(edge, 0)].astype(float)
        vals = np.where(gated, 0.5 * vals, vals)
        keep = vals != 0.0
        self.rows, self.cols, self.vals = rows[keep], cols[keep], vals[keep]
        dmask = gated & (vals != 0.0)
        self.gated = bool(dmask.any())
        self.drows, self.dcols = rows[dmask], cols[dmask]
        self.dvals = sig[dmask] * vals[dmask]
        if self.dense:
            m = self.rho0.copy()
            np.add.at(m, (self.rows, self.cols), self.vals)
            self.M = m
            if self.gated:
                d = np.zeros((self.n, self.n))
                np.add.at(d, (self.drows, self.dcols), self.dvals)
                self.D = d
        self._h = None

    def _rebuild_bias(self) -> None:
        """Recompute the active bias entries: positive (push) and negative (avoid) ones."""
        pos = np.flatnonzero(self.b > 0.0)
        self.bias_on = pos.size > 0
        src = self.model.src[pos]
        self.bsrc = src
        self.bdst = self.model.dst[pos]
        self.bval = self.b[pos] * self.bias_sign[pos] * (self.inv_beta[src] ** 2)
        if self.dense:
            bd = np.zeros((self.n, self.n))
            np.add.at(bd, (self.bdst, self.bsrc), self.bval)
            self.Bd = bd
        neg = np.flatnonzero(self.b < 0.0)
        self.avoid_on = neg.size > 0
        self.nsrc = self.model.src[neg]
        self.ndst = self.model.dst[neg]
        self.nval = self.b[neg] * self.inv_beta[self.nsrc] ** 2
        self.nscale = 2.0 * self.alpha[self.ndst] / -self.b[neg]
        self._h = None

    def _scale(self, h: float) -> None:
        """Cache the coefficients pre-multiplied by the sub-step ``h``."""
        self._h = h
        self.h_alpha = self.alpha * h
        self.h_a0 = self.a0 * h
        self.h_alpha2 = self.alpha2 * h
        if self.dense:
            self.h_M = self.M * h
            if self.bias_on:
                self.h_Bd = self.Bd * h
        else:
            self.h_vals = self.vals * h
            if self.bias_on:
                self.h_bval = self.bval * h
        if self.avoid_on:
            self.h_nval = self.nval * h
        if self.gated:
            if self.dense:
                self.h_D = self.D * h
            else:
                self.h_dvals = self.dvals * h

    def _filter(self, h: float) -> None:
        """Advance the first-order low-pass of bias and greediness by ``h``."""
        c = 1.0 - math.exp(-h / self.tau)
        changed = False
        for cur, tgt, rebuild in ((self.g, self.g_target, self._rebuild_coupling),
                                  (self.b, self.b_target, self._rebuild_bias)):
            if cur.size == 0 or np.array_equal(cur, tgt):
                continue
            cur += c * (tgt - cur)
            if float(np.max(np.abs(tgt - cur))) <= _CONVERGED * (1.0 + float(np.max(np.abs(tgt)))):
                cur[:] = tgt
            rebuild()
            changed = True
        if changed:
            self._refresh_filtering()
            self._update_kappa()

    # -- evaluation -----------------------------------------------------------------------------
    def increment(self, x: np.ndarray, h: float) -> np.ndarray:
        """Return ``h · ẋ(x)`` (deterministic drift over one sub-step)."""
        if self._h != h:
            self._scale(h)
        y = x * x if self.gamma2 else np.abs(x) ** self.gamma
        if self.dense:
            m = self.h_M.dot(y)
        else:
            yb = y if self.unit_beta else y * self.inv_beta
            if self.uniform_alpha:
                m = yb - (float(yb.sum()) + self.a0 * float(y.dot(self.inv_ab)))
                m *= self.h_a0
            else:
                m = self.h_alpha * (yb - float(yb.sum()))
                m -= self.h_alpha2 * float(y.dot(self.inv_ab))
            if self.rows.size:
                m += np.bincount(self.rows, self.h_vals * y[self.cols], minlength=self.n)
        if self.gated:
            sx = np.sign(x)
            sy = sx * y
            if self.dense:
                sd = self.h_D.dot(sy)
            else:
                sd = np.bincount(self.drows, self.h_dvals * sy[self.dcols], minlength=self.n)
            sd *= sx
            m += sd
        m += self.h_alpha
        m *= x
        if self.eta_on:
            m *= speed_factor(x, self.model, self.speed_e, self.speed_s)
        if self.bias_on:
            ax = np.abs(x)
            q = ax * x
            if self.dense:
                d = self.h_Bd.dot(q)
            else:
                d = np.bincount(self.bdst, self.h_bval * q[self.bsrc], minlength=self.n)
            if self.unit_beta:
                d *= 1.0 - ax
            else:
                d *= 1.0 - ax * self.inv_beta
            m += d
        if self.avoid_on:
            xi = x[self.nsrc]
            w = np.clip(self.nscale * x[self.ndst], -1.0, 1.0)
            w *= self.h_nval * xi * xi
            m += np.bincount(self.ndst, w, minlength=self.n)
        if self.ensl_on:
            m += h * enslavement_term(x, self.model, self.phase_target, self.phase_gain)
        if self.limit != math.inf:
            norm = math.sqrt(float(m.dot(m)))
            lim = self.limit * h
            if norm > lim:
                m *= lim / norm
        return m

    def drift(self, x: np.ndarray) -> np.ndarray:
        """Return ``ẋ(x)`` (deterministic, after the speed limit)."""
        return self.increment(x, 1.0)

    def advance(self, x: np.ndarray, dt: float) -> int:
        """Advance ``x`` in place by ``dt`` seconds; return the number of sub-steps used."""
        nsub = max(1, math.ceil(dt * self.kappa / self.max_substep - 1e-9))
        if nsub > MAX_SUBSTEPS:
            raise NumericalError(f'dt = {dt} s would need {nsub} sub-steps (stiffness '
                                 f'{self.kappa:.3g} 1/s); use a smaller dt')
        h = dt / nsub
        for _ in range(nsub):
            if self.filtering:
                self._filter(h)
            x += self.increment(x, h)
            if self.eps:
                x += (self.eps * math.sqrt(h)) * self.rng.standard_normal(self.n)
        return nsub
