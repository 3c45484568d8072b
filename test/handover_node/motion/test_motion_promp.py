"""ProMP maths: learning, evaluation, conditioning, save/load."""

import numpy as np
import pytest

from handover_node.motion.config import MotionConfig
from handover_node.motion.library import MotionLibrary
from handover_node.motion.promp import ProMP, basis, basis_derivative, basis_second_derivative


@pytest.fixture(scope='module')
def library():
    return MotionLibrary.learn(MotionConfig.from_yaml())


def synthetic_demos(n=40, seed=0):
    rng = np.random.default_rng(seed)
    z = np.linspace(0, 1, 101)
    demos = []
    for _ in range(n):
        a, b = rng.normal(0, 0.3, 2)
        demos.append(np.stack([np.sin(3 * z) + a * z, z ** 2 + b * np.sin(np.pi * z)], axis=1))
    return z, demos


def test_basis_is_normalised_and_derivative_matches():
    z = np.linspace(0, 1, 57)
    psi = basis(z, 12, 0.01)
    assert np.allclose(psi.sum(axis=1), 1.0)
    h = 1e-6
    fd = (basis(z + h, 12, 0.01) - basis(z - h, 12, 0.01)) / (2 * h)
    assert np.max(np.abs(fd - basis_derivative(z, 12, 0.01))) < 1e-5
    h = 1e-5
    fd2 = (basis_derivative(z + h, 12, 0.01) - basis_derivative(z - h, 12, 0.01)) / (2 * h)
    assert np.max(np.abs(fd2 - basis_second_derivative(z, 12, 0.01))) < 1e-3 * np.max(np.abs(fd2))


def test_learning_reproduces_mean_and_spread():
    z, demos = synthetic_demos()
    p = ProMP.learn(z, demos, n_basis=15, cov_reg=1e-9)
    y = np.array(demos)
    mean = np.array([p.mean(zz) for zz in z])
    rms = np.sqrt(np.mean((mean - y.mean(axis=0)) ** 2))
    assert rms < 5e-3
    std = np.sqrt(np.array([np.diag(p.cov(zz)) for zz in z]))
    demo_std = y.std(axis=0, ddof=1)
    spread = demo_std > 0.03  # where the demos vary (not at their common start/end)
    ratio = std[spread] / demo_std[spread]
    assert spread.sum() > 100 and np.all(np.abs(ratio - 1.0) < 0.1)


def test_learning_reproduces_generated_demos(library):
    from handover_node.motion.demos import demonstrate
    from handover_node.motion.kinematics import PandaKinematics
    cfg = library.config
    kin = PandaKinematics()
    for name in ('home->at_object', 'holding->offer_left', 'offer_right->home'):
        z, demos = demonstrate(cfg.transitions[name], cfg, kin, library.key_joints,
                               np.random.default_rng(5))
        p = ProMP.learn(z, demos, n_basis=cfg.promp.n_basis, ridge=cfg.promp.ridge,
                        cov_reg=1e-8)
        mean = np.array([p.mean(zz) for zz in z])
        y = np.array(demos)
        assert np.sqrt(np.mean((mean - y.mean(axis=0)) ** 2)) < 0.01
        std = np.sqrt(np.array([np.diag(p.cov(zz)) for zz in z]))
        demo_std = y.std(axis=0, ddof=1)
        spread = demo_std > 0.02
        ratio = np.median(std[spread] / demo_std[spread])
        assert spread.sum() > 50 and 0.85 < ratio < 1.15, (name, ratio)


def test_velocity_is_phase_derivative_times_phase_velocity(library):
    p = library.primitives['holding->offer_right']
    h = 1e-6
    for z in (0.1, 0.5, 0.9):
        fd = (p.mean(z + h) - p.mean(z - h)) / (2 * h)
        assert np.allclose(p.velocity(z, 0.7), 0.7 * fd, atol=1e-6)
    m, c = p.state_distribution(0.4, 0.5)
    assert m.shape == (14,) and c.shape == (14, 14)
    assert np.allclose(m[:7], p.mean(0.4)) and np.allclose(m[7:], p.velocity(0.4, 0.5))


def test_path_acceleration_is_the_second_phase_derivative_times_the_rate_squared(library):
    p = library.primitives['at_object->holding']
    h = 1e-4
    for z in (0.1, 0.35, 0.5, 0.9):
        fd = (p.mean(z + h) - 2 * p.mean(z) + p.mean(z - h)) / h ** 2
        assert np.allclose(p.acceleration(z, 0.7), 0.49 * fd, rtol=1e-4, atol=1e-3)
    # the scalar path of the controller's tick is the vectorised basis_second_derivative
    for z in (0.0, 0.3, 1.0):
        ddpsi = basis_second_derivative(z, p.n_basis, p.width)
        ref = p.mean_w.reshape(p.n_dof, p.n_basis) @ ddpsi
        assert np.allclose(p.acceleration(z, 1.0), ref, rtol=1e-10, atol=1e-10)
    assert np.allclose(p.acceleration(0.5, 0.0), 0.0)
    # the sign of the phase velocity does not change the path's curvature
    assert np.allclose(p.acceleration(0.5, -0.7), p.acceleration(0.5, 0.7))


def test_conditioning_hits_via_point_and_shrinks_cov(library):
    p = library.primitives['holding->offer_left']
    y = p.mean(1.0) + np.array([0.1, -0.15, 0.05, 0.2, -0.05, 0.1, 0.0])
    pc = p.condition(1.0, y, library.config.hand.via_std ** 2)
    assert np.max(np.abs(pc.mean(1.0) - y)) < 5e-3
    assert np.trace(pc.cov(1.0)) < 0.05 * np.trace(p.cov(1.0))
    assert np.all(np.linalg.eigvalsh(pc.cov(0.5)) > -1e-12)
    # mid-way via-point on the synthetic primitive, with the closed-form check at phase 0.4
    z, demos = synthetic_demos()
    q = ProMP.learn(z, demos)
    via = q.mean(0.4) + np.array([0.2, -0.1])
    qc = q.condition(0.4, via, 1e-8 * np.eye(2))
    assert np.max(np.abs(qc.mean(0.4) - via)) < 1e-3
    assert np.all(np.diag(qc.cov(0.4)) < 0.01 * np.diag(q.cov(0.4)))


def test_save_load_roundtrip(tmp_path, library):
    p = library.primitives['at_object->holding']
    p.save(tmp_path / 'p.npz')
    r = ProMP.load(tmp_path / 'p.npz')
    assert np.array_equal(r.mean_w, p.mean_w) and np.array_equal(r.cov_w, p.cov_w)
    assert np.allclose(r.mean(0.3), p.mean(0.3))
    library.save(tmp_path / 'lib')
    lib2 = MotionLibrary.load(library.config, tmp_path / 'lib')
    assert set(lib2.primitives) == set(library.primitives)
    (tmp_path / 'lib' / 'home__at_object.npz').unlink()
    with pytest.raises(ValueError, match='home->at_object'):
        MotionLibrary.load(library.config, tmp_path / 'lib')


def test_bad_inputs():
    z, demos = synthetic_demos(3)
    with pytest.raises(ValueError, match='demos'):
        ProMP.learn(z, demos[:1])
    p = ProMP.learn(z, demos)
    with pytest.raises(ValueError, match='y must'):
        p.condition(0.5, np.array([np.nan, 0.0]), 1e-4)
    with pytest.raises(ValueError, match='width'):
        ProMP(p.mean_w, p.cov_w, 2, 15, 0.0)


def test_primitive_ends_meet_fixed_state_goals(library):
    """A transition's mean starts and ends on the goals of fixed (not hand-following) states."""
    cfg = library.config
    for name, prim in library.primitives.items():
        for phase, state in zip((0.0, 1.0), name.split('->')):
            if cfg.states[state].hand is None:
                err = np.max(np.abs(prim.mean(phase) - library.state_goals[state]))
                assert err < 1e-3, f'{name} at phase {phase}: {err:.4f} rad from {state}'
