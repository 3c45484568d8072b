"""Mixing of Gaussian motion components weighted by the activations Λ.

Two forms over K components ``N(μ_k, Σ_k)`` with weights ``λ_k`` (normalised to sum 1):

* ``'product'`` (the plain product of Gaussians): every component with ``λ_k > 0`` enters with its
  own precision ``Σ_k⁻¹``; the weight only selects components. A tight component dominates at any
  weight, and the result jumps when a weight becomes 0 or leaves it.
* ``'regularised'`` (activation-regularised): every covariance is widened by ``1/λ_k^p``,
  precision ``λ_k^p Σ_k⁻¹``; ``p = 1`` is the product of the tempered densities
  ``N(μ_k, Σ_k)^λ_k``, ``p = 2`` (default) widens faster as a component fades. A component fades
  out continuously as ``λ_k → 0``; the mixed mean is a smooth function of Λ (with ``p = 2`` its
  derivative is zero where a component enters). Larger ``p`` approaches a weighted average.

Both return ``μ = P⁻¹ Σ_k P_k μ_k`` with ``P = Σ_k P_k``; component velocities are mixed with the
same matrix gains ``G_k = P⁻¹ P_k`` (which sum to I): ``v = P⁻¹ Σ_k P_k v_k``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ['MixResult', 'normalise_weights', 'mix', 'mix_unchecked', 'goal_pull',
           'METHODS']

METHODS = ('regularised', 'product')


@dataclasses.dataclass(frozen=True)
class MixResult:
    """Mixed mean (d,), covariance (d, d), velocity (d,) and acceleration (d,).

    The velocity is zeros without component velocities, the acceleration None without
    component accelerations.
    """

    mean: np.ndarray
    cov: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray | None = None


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
        min_var: float = 0.0, velocities: np.ndarray | None = None,
        exponent: float = 2.0) -> MixResult:
    """Mix K Gaussians (means (K, d), covariances (K, d, d)) with weights (K,).

    Parameters
    ----------
    means : ndarray, shape (K, d)
        Component means.
    covs : ndarray, shape (K, d, d)
        Component covariances (positive definite after adding ``min_var``).
    weights : ndarray, shape (K,)
        Non-negative activations; normalised here.
    method : {'regularised', 'product'}
        See the module docstring.
    min_var : float
        Variance floor added to every covariance's diagonal before inversion.
    velocities : ndarray, shape (K, d), optional
        Component mean velocities, mixed with the same gains.
    exponent : float
        ``p`` of the regularised form (precision ``λ^p Σ⁻¹``).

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
    vel = None if velocities is None else np.asarray(velocities, dtype=float).reshape(mu.shape)
    if not (np.isfinite(exponent) and exponent > 0):
        raise ValueError(f'exponent must be > 0, got {exponent!r}')
    return mix_unchecked(mu, cov, w, method == 'regularised', min_var, vel, exponent)


def mix_unchecked(mu: np.ndarray, cov: np.ndarray, w: np.ndarray, regularised: bool,
                  min_var: float, velocities: np.ndarray | None,
                  exponent: float = 2.0, accelerations: np.ndarray | None = None) -> MixResult:
    """:func:`mix` without input checks (the controller's hot path); w must sum to 1.

    ``accelerations`` (K, d), with ``velocities``, are mixed with the same gains too.
    """
    d = mu.shape[1]
    if min_var > 0:
        cov = cov + min_var * _eye(d)
    prec = np.linalg.inv(cov)
    if regularised:
        scale = w if exponent == 1.0 else w ** exponent
    else:
        scale = (w > 0).astype(float)
    prec = prec * scale[:, None, None]
    if velocities is None:
        rhs = mu[:, :, None]                                       # (K, d, 1)
    elif accelerations is None:
        rhs = np.stack([mu, velocities], axis=2)                   # (K, d, 2)
    else:
        rhs = np.stack([mu, velocities, accelerations], axis=2)    # (K, d, 3)
    b = (prec @ rhs).sum(axis=0)                                   # (d, 1 to 3)
    p_inv = np.linalg.inv(prec.sum(axis=0))
    x = p_inv @ b
    vel = x[:, 1].copy() if velocities is not None else np.zeros(d)
    acc = x[:, 2].copy() if rhs.shape[2] == 3 else None
    return MixResult(x[:, 0].copy(), p_inv, vel, acc)


_EYES: dict[int, np.ndarray] = {}


def _eye(d: int) -> np.ndarray:
    if d not in _EYES:
        _EYES[d] = np.eye(d)
    return _EYES[d]


def goal_pull(goal_cov: np.ndarray, other_cov: np.ndarray, goal_weight: float,
              method: str, min_var: float = 0.0, exponent: float = 2.0) -> float:
    """Fraction of the way the mixed mean moves towards a goal from another component.

    Two components whose means differ by a unit step in every joint; returns
    ``mean(mixed − other) / 1`` averaged over the joints (0: no pull, 1: the goal wins).
    """
    d = goal_cov.shape[0]
    means = np.stack([np.ones(d), np.zeros(d)])
    res = mix(means, np.stack([goal_cov, other_cov]),
              np.array([goal_weight, 1.0 - goal_weight]), method, min_var, exponent=exponent)
    return float(res.mean.mean())
