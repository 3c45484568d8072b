"""Hybrid-automaton emulation on a PSM graph: instant, irreversible, one-hot switching.

The discrete baseline. In state ``i``, the transition ``i -> j`` whose (filtered) bias is largest
among those with bias above ``hybrid_threshold`` and greediness ``g_j > 0`` fires instantly. Its
phase then runs 0 -> 1 at the constant rate ``2^A / D`` (``A``: its speed exponent) and cannot
halt or reverse; at phase 1 the automaton is in ``j``. Λ is one-hot.

The nominal duration ``D`` of an edge matches the continuous system: the time the plain SHC
channel (``g = 1``, same α, β, ν) needs for Φ to rise from 0.1 to 0.9, divided by 0.8 (so the
hybrid phase has the continuous system's mean phase velocity over the central 80 %).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Optional

import numpy as np

from phase_state_machine.dynamics import Model

__all__ = ['HybridCore', 'nominal_duration']


@lru_cache(maxsize=256)
def nominal_duration(alpha_i: float, alpha_j: float, beta_i: float, beta_j: float,
                     nu_j: float) -> float:
    """Return the nominal duration (s) of a plain SHC transition ``i -> j`` (see module doc)."""
    r0ii = -alpha_i / beta_i
    r0ij = -(alpha_i / beta_j) * (1.0 + alpha_i / alpha_j)
    r0jj = -alpha_j / beta_j
    mji = -(alpha_j / beta_i) * (1.0 + alpha_j / alpha_i) + alpha_j * (1.0 + 1.0 / nu_j) / beta_i

    def f(v: np.ndarray) -> np.ndarray:
        yi, yj = v[0] * v[0], v[1] * v[1]
        return np.array([v[0] * (alpha_i + r0ii * yi + r0ij * yj),
                         v[1] * (alpha_j + r0jj * yj + mji * yi)])

    h = 0.01 / max(alpha_i, alpha_j)
    v = np.array([beta_i, 0.02 * beta_j])
    t = 0.0
    times = {}
    prev_phi = v[1] / (v[0] + v[1])
    for _ in range(20000):
        k1 = f(v)
        k2 = f(v + 0.5 * h * k1)
        k3 = f(v + 0.5 * h * k2)
        k4 = f(v + h * k3)
        v = v + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
        phi = abs(v[1]) / (abs(v[0]) + abs(v[1]))
        for level in (0.1, 0.9):
            if level not in times and prev_phi < level <= phi:
                times[level] = t - h * (phi - level) / (phi - prev_phi)
        prev_phi = phi
        if 0.9 in times:
            break
    if 0.1 not in times or 0.9 not in times:
        raise ValueError('nominal_duration: the plain channel did not complete; check alpha, '
                         'beta, nu')
    return (times[0.9] - times[0.1]) / 0.8


class HybridCore:
    """Discrete state + running transition; same outputs as the continuous machine."""

    def __init__(self, model: Model, state: int, threshold: float,
                 duration: Optional[float], tau: float) -> None:
        """Start in ``state``; durations derived per edge unless ``duration`` is given."""
        self.threshold = threshold
        self.tau = tau
        self.state = int(state)
        self.edge_ij: Optional[tuple[int, int]] = None
        self.phase = 0.0
        self.rate = 0.0
        self.fixed_duration = duration
        self.set_model(model)
        n, e = model.n, model.src.size
        self.g = np.ones(n)
        self.b_target = np.zeros(e)
        self.b = np.zeros(e)
        self.speed_e = np.zeros(e)
        self.switches: list[tuple[str, int, int]] = []

    def set_model(self, model: Model) -> None:
        """Use a new graph structure (the running transition, if any, completes)."""
        self.model = model
        if self.fixed_duration is not None:
            self.durations = np.full(model.src.size, self.fixed_duration)
        else:
            al, be, nu = model.alpha, model.beta, model.nu
            self.durations = np.array([
                nominal_duration(float(al[i]), float(al[j]), float(be[i]), float(be[j]),
                                 float(nu[j])) for i, j in zip(model.src, model.dst)])

    def advance(self, dt: float) -> None:
        """Advance by ``dt``: filter biases, fire transitions, run phases."""
        if self.tau > 0.0:
            self.b += (1.0 - math.exp(-dt / self.tau)) * (self.b_target - self.b)
        else:
            self.b[:] = self.b_target
        left = dt
        for _ in range(self.model.n + 2):
            if self.edge_ij is None:
                e = self._choose()
                if e is None:
                    return
                self.edge_ij = (int(self.model.src[e]), int(self.model.dst[e]))
                self.phase = 0.0
                self._edge = e
                self.switches.append(('start', self.edge_ij[0], self.edge_ij[1]))
            e = self._edge_now()
            speed = self.speed_e[e] if e is not None else 0.0
            self.rate = 2.0 ** speed / self._duration(e)
            need = (1.0 - self.phase) / self.rate
            if need > left:
                self.phase += self.rate * left
                return
            left -= need
            self.state = self.edge_ij[1]
            self.switches.append(('end', self.edge_ij[0], self.edge_ij[1]))
            self.edge_ij = None
            self.phase = 0.0
            self.rate = 0.0

    def _edge_now(self) -> Optional[int]:
        """Return the running transition's index in the current model (None if removed)."""
        i, j = self.edge_ij
        hit = np.flatnonzero((self.model.src == i) & (self.model.dst == j))
        return int(hit[0]) if hit.size else None

    def _duration(self, e: Optional[int]) -> float:
        """Return the nominal duration of edge ``e`` (or of a removed running edge)."""
        if e is not None:
            return float(self.durations[e])
        return float(self._last_duration)

    def _choose(self) -> Optional[int]:
        """Pick the out-edge of the current state with the largest drive above threshold."""
        out = np.flatnonzero(self.model.src == self.state)
        if out.size == 0:
            return None
        drive = self.b[out]
        ok = (drive > self.threshold) & (self.g[self.model.dst[out]] > 0.0)
        if not ok.any():
            return None
        cand = out[ok]
        e = int(cand[np.argmax(self.b[cand])])
        self._last_duration = float(self.durations[e])
        return e

    # -- outputs ----------------------------------------------------------------------------
    def x(self) -> np.ndarray:
        """Return a state vector consistent with the outputs (on the transition's circle)."""
        x = np.zeros(self.model.n)
        be = self.model.beta
        if self.edge_ij is None:
            x[self.state] = be[self.state]
            return x
        i, j = self.edge_ij
        p = self.phase
        c = ((1.0 - p) * be[i] + p * be[j]) / math.hypot(1.0 - p, p)
        x[i] = (1.0 - p) * c
        x[j] = p * c
        return x

    def edge_outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return per-edge (Λ one-hot, Φ, dΦ/dt)."""
        e_n = self.model.src.size
        lam = np.zeros(e_n)
        phi = np.zeros(e_n)
        dphi = np.zeros(e_n)
        x = self.x()
        ax = np.abs(x)
        phi[:] = ax[self.model.dst] / (ax[self.model.src] + ax[self.model.dst] + 1e-12)
        if self.edge_ij is not None:
            e = self._edge_now()
            if e is not None:
                lam[e] = 1.0
                phi[e] = self.phase
                dphi[e] = self.rate
        return lam, phi, dphi

    def state_outputs(self) -> np.ndarray:
        """Return the one-hot state activations."""
        st = np.zeros(self.model.n)
        if self.edge_ij is None:
            st[self.state] = 1.0
        elif self._edge_now() is None:
            st[self.edge_ij[0] if self.phase < 0.5 else self.edge_ij[1]] = 1.0
        return st
