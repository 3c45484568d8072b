"""Activations Λ, phases Φ and phase velocities dΦ/dt of a phase-state machine (pure functions).

Seed paper (Deimel), Eqs. for Λ and Φ, read as in ``psm-math.md``::

    Λ[j, i] = clip(16 |x_i||x_j| ‖x‖₂² / ((|x_i| + |x_j|)⁴ + ‖x‖₁⁴), 0, 1) · T[j, i]
    Λ[i, i] = (x_i² / ‖x‖₂²) · max(0, 1 − Σ_transitions Λ)
    Φ[j, i] = |x_j| / (|x_i| + |x_j| + tiny)

Per-edge functions take the edge index arrays ``src``/``dst`` (and the edge signs of
bidirectional pairs: a signed edge is active only where ``sign · x_i · x_j >= 0``). ΣΛ is 1
while at most one transition is active; two competing transitions can sum to more than 1
(about 0.55 each): use :func:`normalized` before using Λ as mixing weights.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ['edge_activations', 'state_activations', 'edge_phases', 'edge_phase_velocities',
           'outputs', 'outputs_small', 'to_matrix', 'normalized', 'TINY']

TINY = 1e-12
# 0-d arrays of the same doubles: cheaper operands for numpy than Python floats (same results)
_TINY0 = np.array(TINY)
_ZERO0 = np.array(0.0)
_ONE0 = np.array(1.0)


def edge_activations(x: np.ndarray, src: np.ndarray, dst: np.ndarray,
                     signs: Optional[np.ndarray] = None) -> np.ndarray:
    """Return the transition activations Λ per edge, shape (n_edges,), values in [0, 1]."""
    ax = np.abs(x)
    n2 = float(np.dot(x, x))
    n1 = float(ax.sum())
    ai = ax[src]
    aj = ax[dst]
    s = ai + aj
    s *= s
    s *= s
    den = s + n1 ** 4 + TINY
    lam = ai * aj
    lam *= 16.0 * n2
    lam /= den
    np.clip(lam, 0.0, 1.0, out=lam)
    if signs is not None and signs.any():
        prod = x[src] * x[dst] * signs
        lam[prod < 0.0] = 0.0
    return lam


def state_activations(x: np.ndarray, lam_edges: np.ndarray) -> np.ndarray:
    """Return the state activations Λ[i, i], shape (n,), given the edge activations."""
    n2 = float(np.dot(x, x)) + TINY
    rest = max(0.0, 1.0 - float(lam_edges.sum()))
    return x * x * (rest / n2)


def edge_phases(x: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Return the phases Φ per edge, shape (n_edges,), in [0, 1] (meaningful while Λ > 0)."""
    ai = np.abs(x[src])
    aj = np.abs(x[dst])
    return aj / (ai + aj + TINY)


def outputs(x: np.ndarray, src: np.ndarray, dst: np.ndarray,
            signs: Optional[np.ndarray] = None,
            ends: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(edge Λ, edge Φ, state Λ)`` in one pass over ``x``.

    The same operations in the same order as :func:`edge_activations`, :func:`edge_phases` and
    :func:`state_activations` (the same values, bit for bit), sharing the norms and the
    per-edge gathers; the clip of Λ at 0 is left out (Λ is never negative). Pass ``signs``
    None when no edge is signed; ``ends`` is ``concatenate([src, dst])`` if precomputed.
    """
    e = src.size
    xe = x[np.concatenate([src, dst]) if ends is None else ends]
    ae = np.abs(xe)
    ai = ae[:e]
    aj = ae[e:]
    n2 = float(x.dot(x))
    n1 = float(np.add.reduce(np.abs(x)))
    s = ai + aj
    phi = aj / (s + _TINY0)
    s *= s
    s *= s
    s += n1 ** 4
    s += _TINY0
    lam = ai * aj
    lam *= 16.0 * n2
    lam /= s
    np.minimum(lam, _ONE0, out=lam)
    if signs is not None:
        prod = xe[:e] * xe[e:]
        prod *= signs
        lam[prod < _ZERO0] = _ZERO0
    rest = max(0.0, 1.0 - float(np.add.reduce(lam)))
    st = x * x
    st *= rest / (n2 + TINY)
    return lam, phi, st


def outputs_small(x: np.ndarray, edges: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`outputs` with the per-edge arithmetic on Python floats (for small graphs).

    ``edges`` is a list of ``(src, dst, sign)`` (sign 0.0 for an unsigned edge). The norms and
    sums stay numpy calls (BLAS and numpy summation orders); every other operation is the same
    IEEE operation in the same order, so the values are the same bit for bit, at a fraction
    of the per-call cost of numpy on a few elements.
    """
    xl = x.tolist()
    al = [abs(v) for v in xl]
    n2 = float(x.dot(x))
    n1 = float(np.add.reduce(np.abs(x)))
    n14 = n1 ** 4
    k = 16.0 * n2
    lam = []
    phi = []
    for i, j, sign in edges:
        ai = al[i]
        aj = al[j]
        s = ai + aj
        phi.append(aj / (s + TINY))
        s = s * s
        v = ai * aj * k / ((s * s + n14) + TINY)
        if v > 1.0:
            v = 1.0
        if sign and xl[i] * xl[j] * sign < 0.0:
            v = 0.0
        lam.append(v)
    lam_a = np.array(lam)
    rest = max(0.0, 1.0 - float(np.add.reduce(lam_a)))
    st = x * x
    st *= rest / (n2 + TINY)
    return lam_a, np.array(phi), st


def edge_phase_velocities(x: np.ndarray, dx: np.ndarray, src: np.ndarray,
                          dst: np.ndarray) -> np.ndarray:
    """Return dΦ/dt per edge given the velocity ``dx`` of the state (chain rule on Φ)."""
    sx = np.where(x >= 0.0, 1.0, -1.0)
    ai = np.abs(x[src])
    aj = np.abs(x[dst])
    dai = sx[src] * dx[src]
    daj = sx[dst] * dx[dst]
    s = ai + aj + TINY
    return (daj * ai - aj * dai) / (s * s)


def to_matrix(n: int, src: np.ndarray, dst: np.ndarray, edge_values: np.ndarray,
              diagonal: Optional[np.ndarray] = None) -> np.ndarray:
    """Scatter per-edge values into an (n, n) matrix ``[dst, src]`` with an optional diagonal."""
    m = np.zeros((n, n))
    m[dst, src] = edge_values
    if diagonal is not None:
        m[np.arange(n), np.arange(n)] = diagonal
    return m


def normalized(lam: np.ndarray) -> np.ndarray:
    """Return Λ (any shape) scaled to sum to exactly 1 (mixing weights)."""
    total = float(lam.sum())
    if total <= TINY:
        raise ValueError('activations sum to zero; cannot normalise')
    return lam / total
