"""The Λ-mixer: weights, closed forms, continuity in Λ, the pull of a tight goal."""

import numpy as np
import pytest

from handover_node.motion.mixer import goal_pull, mix, mix_unchecked, normalise_weights


def random_spd(rng, d=7, scale=0.01):
    a = rng.normal(size=(d, d))
    return scale * (a @ a.T / d + 0.1 * np.eye(d))


def test_weights_sum_to_one():
    rng = np.random.default_rng(0)
    for _ in range(100):
        w = rng.random(rng.integers(1, 8)) * rng.choice([1e-6, 1.0, 3.0])
        assert abs(normalise_weights(w).sum() - 1.0) < 1e-12
    with pytest.raises(ValueError, match='weights'):
        normalise_weights(np.array([0.5, -0.1]))
    with pytest.raises(ValueError, match='positive sum'):
        normalise_weights(np.zeros(3))
    with pytest.raises(ValueError, match='weights'):
        normalise_weights(np.array([np.nan, 1.0]))


def test_closed_forms():
    rng = np.random.default_rng(1)
    mu = rng.normal(size=(3, 7))
    iso = np.stack([np.eye(7)] * 3)
    w = np.array([0.2, 0.3, 0.5])
    # equal isotropic covariances: the regularised mean is the λ^p-weighted average
    assert np.allclose(mix(mu, iso, w, exponent=1.0).mean, w @ mu)
    assert np.allclose(mix(mu, iso, w).mean, (w ** 2 / (w ** 2).sum()) @ mu)
    # ... and the plain product the unweighted average
    assert np.allclose(mix(mu, iso, w, 'product').mean, mu.mean(axis=0))
    # a single component is returned as is; scaling all weights changes nothing
    c = random_spd(rng)
    assert np.allclose(mix(mu[:1], c[None], np.array([0.3])).mean, mu[0])
    covs = np.stack([random_spd(rng) for _ in range(3)])
    assert np.allclose(mix(mu, covs, w).mean, mix(mu, covs, 7 * w).mean)
    # velocities are mixed with the same gains as positions
    res = mix(mu, covs, w, velocities=2 * mu)
    assert np.allclose(res.velocity, 2 * res.mean)
    assert res.acceleration is None
    # ... and so are accelerations, which leave the mean and velocity as they were
    wn = w / w.sum()
    acc = mix_unchecked(mu, covs, wn, True, 0.0, 2 * mu, 2.0, -3 * mu)
    assert np.allclose(acc.acceleration, -3 * res.mean)
    assert np.allclose(acc.mean, res.mean) and np.allclose(acc.velocity, res.velocity)


def test_mixed_mean_continuous_in_lambda():
    rng = np.random.default_rng(2)
    mu = rng.normal(size=(3, 7))
    covs = np.stack([random_spd(rng, scale=s) for s in (1e-4, 1e-2, 1e-1)])  # tight .. broad
    lams = np.linspace(0.0, 1.0, 2001)
    means = []
    for lam in lams:  # the tight component's weight sweeps through 0 (enters and leaves)
        w = np.array([lam, 0.5 * (1 - lam) + 1e-3, 0.5 * (1 - lam)])
        means.append(mix(mu, covs, w).mean)
    means = np.array(means)
    slope = np.abs(np.diff(means, axis=0)).max(axis=1) / np.diff(lams)
    assert slope.max() < 50.0  # bounded derivative: no jump anywhere, including at λ = 0
    assert np.abs(means[1] - means[0]).max() < 1e-3
    # the plain product jumps when the tight component's weight leaves 0
    w0 = np.array([0.0, 0.5, 0.5])
    w1 = np.array([1e-9, 0.5, 0.5])
    jump = np.abs(mix(mu, covs, w1, 'product').mean - mix(mu, covs, w0, 'product').mean).max()
    assert jump > 0.1


def test_tight_goal_pull_at_weight_0_1():
    rng = np.random.default_rng(3)
    broad = random_spd(rng, scale=0.02)
    tight = 1e-4 * np.eye(7)
    plain = goal_pull(tight, broad, 0.1, 'product')
    reg = goal_pull(tight, broad, 0.1, 'regularised')
    assert plain > 0.7          # the plain product hands a tight goal most of the pull
    assert reg < plain - 0.2    # the regularised form much less
    assert goal_pull(tight, broad, 0.1, 'regularised', exponent=1.0) > reg + 0.2
    # the architecture's case: variance ratio 11.5 gives 92 % to a plain product, 12 % here
    one = np.eye(1)
    assert abs(goal_pull(one / 11.5, one, 0.1, 'product') - 0.92) < 0.005
    assert abs(goal_pull(one / 11.5, one, 0.1, 'regularised') - 0.124) < 0.005
    # equal covariances: the p = 1 pull equals the weight
    assert abs(goal_pull(broad, broad, 0.1, 'regularised', exponent=1.0) - 0.1) < 1e-12


def test_bad_shapes():
    with pytest.raises(ValueError, match='means must'):
        mix(np.zeros((2, 7)), np.zeros((2, 6, 6)), np.ones(2))
    with pytest.raises(ValueError, match='method'):
        mix(np.zeros((1, 2)), np.eye(2)[None], np.ones(1), 'sum')
