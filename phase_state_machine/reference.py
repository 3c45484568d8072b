"""The naive dense formulation of the PSM drift, written verbatim from the equations.

Used as the correctness reference of the sparse kernel (tests) and as the baseline of the
benchmark. O(n²) per call: it builds ρ0, ρΔ, T, G, C and M as full matrices every time.
"""

from __future__ import annotations

import numpy as np

from phase_state_machine.graph import Graph

__all__ = ['dense_matrices', 'dense_rhs', 'dense_activations']


def dense_matrices(graph: Graph, alpha: np.ndarray, beta: np.ndarray, nu: np.ndarray,
                   g: np.ndarray) -> dict:
    """Return ρ0, ρΔ, T, Gf, C, Gc and G as dense (n, n) matrices."""
    n = graph.n
    one = np.ones((n, n))
    rho0 = np.outer(alpha, 1.0 / beta) * (np.eye(n) - one - np.outer(alpha, 1.0 / alpha))
    rho_d = np.outer(alpha * (1.0 + 1.0 / nu), 1.0 / beta)
    t = graph.T()
    gf = np.clip((g[:, None] - 1.0) / 2.0 * one, -1.0, 0.0)       # Gf[j, i] from g_j
    c = graph.C()
    gc = (g[None, :] - 1.0) / 2.0 * one                             # Gc[j, k] from g_k
    return {'rho0': rho0, 'rho_delta': rho_d, 'T': t, 'Gf': gf, 'C': c, 'Gc': gc}


def dense_rhs(x: np.ndarray, graph: Graph, alpha: np.ndarray, beta: np.ndarray,
              nu: np.ndarray, gamma: float, g: np.ndarray, bias: np.ndarray,
              speed: np.ndarray | None = None) -> np.ndarray:
    """Return ``ẋ = η x∘(α + M|x|^γ) + δ̇`` with every matrix dense.

    ``bias`` and ``speed`` are (n, n) matrices ``[successor, predecessor]`` (speed's diagonal
    holds the state exponents). Signed (bidirectional) edges are gated by quadrant.
    """
    mats = dense_matrices(graph, alpha, beta, nu, g)
    t = mats['T'].copy()
    signs = graph.edge_signs
    for e in np.flatnonzero(signs):
        i, j = graph.src[e], graph.dst[e]
        if signs[e] * x[i] * x[j] < 0.0:
            t[j, i] = 0.0
    tg = t * mats['Gf']
    big_g = tg - tg.T - mats['C'] * mats['Gc']
    m = mats['rho0'] + mats['rho_delta'] * (t + big_g)
    eta = 1.0
    if speed is not None:
        lam = dense_activations(x, t)
        eta = 2.0 ** float(np.sum(lam / lam.sum() * speed))
    b = bias
    bp = np.where(b > 0.0, b, 0.0)
    for e in np.flatnonzero(signs < 0):
        bp[graph.dst[e], graph.src[e]] *= -1.0
    ax = np.abs(x)
    delta = (bp @ (ax * x / beta ** 2)) * (1.0 - ax / beta)
    for j, i in np.argwhere(b < 0.0):
        delta[j] += b[j, i] * (x[i] / beta[i]) ** 2 * np.clip(
            2.0 * alpha[j] * x[j] / -b[j, i], -1.0, 1.0)
    return eta * x * (alpha + m @ (ax ** gamma)) + delta


def dense_activations(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Return the (n, n) activation matrix Λ (transitions off-diagonal, states on it)."""
    ax = np.abs(x)
    n2 = float(x @ x)
    n1 = float(ax.sum())
    s = ax[:, None] + ax[None, :]
    lam = np.clip(16.0 * np.outer(ax, ax) * n2 / (s ** 4 + n1 ** 4), 0.0, 1.0) * t
    rest = max(0.0, 1.0 - lam.sum())
    return lam + np.diag(x * x / n2 * rest)
