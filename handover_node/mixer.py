"""Mixing of Gaussian motion components weighted by the activations Λ.

Two forms over K components ``N(μ_k, Σ_k)`` with weights ``λ_k`` (normalised to sum 1):

* ``'product'`` (the plain product of Gaussians): every component with ``λ_k > 0`` enters with its
  own precision ``Σ_k⁻¹``; the weight only selects components. A tight component dominates at any
  weight, and the result jumps when a weight becomes 0 or leaves it.
* ``'regularised'`` (activation-regularised): every covariance is widened by ``1/λ_k``, precision
  ``λ_k Σ_k⁻¹`` (the product of the tempered densities ``N(μ_k, Σ_k)^λ_k``). A component fades out
  continuously as ``λ_k → 0``; the mixed mean is a smooth function of Λ.

Both return ``μ = P⁻¹ Σ_k P_k μ_k`` with ``P = Σ_k P_k``; the matrix gains ``G_k = P⁻¹ P_k`` (which
sum to I) are returned too, so that velocities are mixed consistently: ``v = Σ_k G_k v_k``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ['MixResult', 'normalise_weights', 'mix', 'goal_pull', 'METHODS']

METHODS = ('regularised', 'product')


@dataclasses.dataclass(frozen=True)
class MixResult:
    """Mixed mean (d,), covariance (d, d) and per-component gains (K, d, d)."""

    mean: np.ndarray
    cov: np.ndarray
    gains: np.ndarray


def normalise_weights(weights: np.ndarray) -> np.ndarray:
    """Return ``λ / Σλ`` of non-negative finite weights (K,) with a positive sum."""
    w = np.asarray(weights, dtype=float).reshape(-1)
    if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f'weights must be a non-empty finite non-negative vector, got {w}')
    s = w.sum()
    if not s > 0:
        raise ValueError('weights must have a positive sum')
    return w / s


def mix(means: np.ndarray, covs: np.ndarray, weights: np.ndarray, method: str = 'regularised',
        min_var: float = 0.0) -> MixResult:
    """Mix K Gaussians (means (K, d), covariances (K, d, d)) with weights (K,).

    Parameters
    ----------
    method : {'regularised', 'product'}
        See the module docstring.
    min_var : float
        Variance floor added to every covariance's diagonal before inversion.
    """
    if method not in METHODS:
        raise ValueError(f'method must be one of {METHODS}, got {method!r}')
    mu = np.asarray(means, dtype=float)
    cov = np.asarray(covs, dtype=float)
    if mu.ndim != 2 or cov.shape != mu.shape + (mu.shape[1],):
        raise ValueError(f'means must be (K, d) and covs (K, d, d); got {mu.shape}, {cov.shape}')
    w = normalise_weights(weights)
    if w.size != mu.shape[0]:
        raise ValueError(f'weights must have {mu.shape[0]} entries, got {w.size}')
    d = mu.shape[1]
    prec = np.linalg.inv(cov + min_var * np.eye(d))
    if method == 'regularised':
        prec = prec * w[:, None, None]
    else:
        prec = prec * (w > 0)[:, None, None]
    p_sum = prec.sum(axis=0)
    p_inv = np.linalg.inv(p_sum)
    gains = np.einsum('ij,kjl->kil', p_inv, prec)
    mean = np.einsum('kij,kj->i', gains, mu)
    return MixResult(mean, p_inv, gains)


def goal_pull(goal_cov: np.ndarray, other_cov: np.ndarray, goal_weight: float,
              method: str, min_var: float = 0.0) -> float:
    """Fraction of the way the mixed mean moves towards a goal from another component.

    Two components whose means differ by a unit step in every joint; returns
    ``mean(mixed − other) / 1`` averaged over the joints (0: no pull, 1: the goal wins).
    """
    d = goal_cov.shape[0]
    means = np.stack([np.ones(d), np.zeros(d)])
    res = mix(means, np.stack([goal_cov, other_cov]),
              np.array([goal_weight, 1.0 - goal_weight]), method, min_var)
    return float(res.mean.mean())
