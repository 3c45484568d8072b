"""The sparse kernel against the verbatim dense formulas, and the pure functions."""

import math

import numpy as np
import pytest

from phase_state_machine import Graph, Inputs, Model, PSMParams, rhs
from phase_state_machine.dynamics import rho0_matvec, speed_factor
from phase_state_machine.exceptions import NumericalError
from phase_state_machine.kernel import Kernel, SCALAR_MAX_ENTRIES, SCALAR_MAX_STATES
from phase_state_machine.reference import dense_activations, dense_matrices, dense_rhs

from psm_helpers import ring


def random_graph(rng, n, p=0.3):
    """Return a random graph with some bidirectional pairs and siblings."""
    names = [f'q{k}' for k in range(n)]
    edges = [(names[i], names[j]) for i in range(n) for j in range(n)
             if i != j and rng.random() < p]
    return Graph(names, edges)


def test_rho0_matvec_equals_dense():
    """(ρ0 y)_j = α_j y_j/β_j − α_j Σ y_i/β_i − α_j² Σ y_i/(β_i α_i) equals the dense ρ0 @ y."""
    rng = np.random.default_rng(0)
    for n in (1, 3, 17):
        a, b = rng.uniform(1, 20, n), rng.uniform(0.5, 2, n)
        y = rng.uniform(0, 1, n)
        g = ring(n) if n > 1 else Graph(['s0'], [])
        rho0 = dense_matrices(g, a, b, np.ones(n), np.ones(n))['rho0']
        assert np.allclose(rho0_matvec(y, a, b), rho0 @ y, rtol=1e-12, atol=1e-12)


def test_canonical_matrices_match_seed_example():
    """Canonical 3-state system: ρ0 = α0 (I − 2·11ᵀ), ρΔ = 2α0·11ᵀ (the seed's example)."""
    a0 = 10.0
    m = dense_matrices(ring(3), np.full(3, a0), np.ones(3), np.ones(3), np.ones(3))
    assert np.allclose(m['rho0'], a0 * (np.eye(3) - 2.0))
    assert np.allclose(m['rho_delta'], 2.0 * a0)


def check_against_dense(rng, g, p, dense, gr, b, samples):
    """Set greediness ``gr`` and biases ``b`` on a kernel; its drift is dense_rhs at random x.

    Return the states and the dense drifts, ``[(x, dense_rhs(x)), ...]``.
    """
    model = Model.build(g, p)
    k = Kernel(model, p, dense=dense)
    k.set_greediness(gr)
    k.set_bias(b)
    bm = np.zeros((g.n, g.n))
    bm[g.dst, g.src] = b
    xs = []
    for _ in range(samples):
        x = rng.normal(size=g.n) * rng.uniform(0.05, 1.0)
        ref = dense_rhs(x, g, model.alpha, model.beta, model.nu, model.gamma, gr, bm)
        assert np.allclose(k.drift(x), ref, rtol=1e-10, atol=1e-12)
        xs.append((x, ref))
    return xs


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('dense', [True, False])
def test_kernel_equals_dense_formula(seed, dense):
    """Random graphs, parameters, greediness, biases (both signs), states: kernel == dense."""
    rng = np.random.default_rng(seed)
    g = random_graph(rng, int(rng.integers(2, 12)))
    n = g.n
    p = PSMParams(alpha=rng.uniform(2, 30, n), beta=rng.uniform(0.5, 2, n),
                  nu=rng.uniform(0.5, 2, n), gamma=float(rng.choice([2.0, 1.0, 2.5])))
    gr = rng.uniform(-3, 9, n)
    b = rng.uniform(-1e-2, 1e-2, g.n_edges)
    inp = Inputs(b, gr, np.zeros(g.n_edges), np.zeros(n), np.zeros(g.n_edges),
                 np.zeros(g.n_edges))
    for x, ref in check_against_dense(rng, g, p, dense, gr, b, samples=5):
        assert np.allclose(rhs(x, g, p, inp), ref, rtol=1e-10, atol=1e-12)


def test_speed_factor_equals_dense():
    """η = 2^(Σ Λ̂∘A) from per-edge activations equals the dense Λ-matrix form."""
    rng = np.random.default_rng(3)
    g = random_graph(rng, 6, 0.4)
    model = Model.build(g, PSMParams())
    a_e = rng.uniform(-5, 5, g.n_edges)
    a_s = rng.uniform(-5, 5, g.n)
    amat = np.diag(a_s)
    amat[g.dst, g.src] = a_e
    for _ in range(5):
        x = rng.normal(size=g.n)
        t = g.T()
        for e in np.flatnonzero(g.edge_signs):
            if g.edge_signs[e] * x[g.src[e]] * x[g.dst[e]] < 0:
                t[g.dst[e], g.src[e]] = 0
        lam = dense_activations(x, t)
        expected = 2.0 ** float(np.sum(lam / lam.sum() * amat))
        assert speed_factor(x, model, a_e, a_s) == pytest.approx(expected, rel=1e-12)


def test_saddle_eigen_directions():
    """At x = e_i (G = 0): successors grow at +α0, others decay at −α0 (every state a saddle)."""
    g = Graph(['a', 'b', 'c'], [('a', 'b')])
    p = PSMParams(alpha=10.0)
    x = np.array([1.0, 0.0, 0.0])
    for j, rate in ((1, 10.0), (2, -10.0)):
        xp = x.copy()
        xp[j] = 1e-7
        assert rhs(xp, g, p)[j] / 1e-7 == pytest.approx(rate, rel=1e-5)
    assert np.allclose(rhs(x, g, p), 0.0)


def test_greediness_growth_rate_at_saddle():
    """At the predecessor, the channel rate is α·g_j for g_j in [−1, 1] and α for g_j > 1."""
    g = Graph(['a', 'b'], [('a', 'b')])
    p = PSMParams(alpha=10.0)
    xp = np.array([1.0, 1e-7])
    for gj, rate in ((1.0, 10.0), (0.0, 0.0), (-1.0, -10.0), (0.5, 5.0), (8.0, 10.0)):
        inp = Inputs(np.zeros(1), np.array([1.0, gj]), np.zeros(1), np.zeros(2), np.zeros(1),
                     np.zeros(1))
        assert rhs(xp, g, p, inp)[1] / 1e-7 == pytest.approx(rate, abs=1e-5)


def test_rhs_rejects_bad_state():
    """The public rhs checks its input."""
    g = ring(3)
    with pytest.raises(ValueError, match=r'x must have shape \(3,\)'):
        rhs(np.zeros(2), g, PSMParams())
    with pytest.raises(ValueError, match='x must be finite'):
        rhs(np.array([1.0, np.nan, 0.0]), g, PSMParams())


def random_inputs(rng, g, speed='both'):
    """Return random inputs of every kind.

    Greediness, biases of both signs, speed exponents (of ``speed``: 'both', 'edges' or
    'states') and enslavement.
    """
    n, e = g.n, g.n_edges
    bias = rng.uniform(-2e-2, 3e-2, e)
    bias[rng.random(e) < 0.2] = 0.0
    speed_e, speed_s = rng.uniform(-1, 1, e), rng.uniform(-1, 1, n)
    speed_e *= speed != 'states'
    speed_s *= speed != 'edges'
    gain = rng.uniform(0.0, 20.0, e)
    gain[rng.random(e) < 0.3] = 0.0
    return Inputs(bias, rng.uniform(-3, 9, n), speed_e, speed_s, rng.uniform(0, 1, e), gain)


def kernel_with(model, p, inp, kind):
    """Return a kernel of ``kind`` ('sparse', 'dense' or 'scalar') with the inputs ``inp``."""
    k = Kernel(model, p, dense=kind != 'sparse', scalar=kind == 'scalar')
    assert k.scalar == (kind == 'scalar')
    k.set_greediness(inp.greediness)
    k.set_bias(inp.bias)
    k.set_speed(inp.speed_edges, inp.speed_states)
    k.set_enslavement(inp.phase_target, inp.phase_gain)
    return k


@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
def test_an_increment_is_the_sub_step_times_the_drift_of_every_input(seed, kind):
    """With speed, enslavement, both bias signs and a speed limit: h · rhs for any sub-step h.

    The speed exponents are on transitions and states, on transitions only or on states only.
    """
    rng = np.random.default_rng(100 + seed)
    g = random_graph(rng, int(rng.integers(2, 10)), 0.4)
    n = g.n
    p = PSMParams(alpha=rng.uniform(2, 30, n), beta=rng.uniform(0.5, 2, n),
                  nu=rng.uniform(0.5, 2, n), gamma=float(rng.choice([2.0, 1.5])),
                  speed_limit=[np.inf, 8.0][seed % 2])
    model = Model.build(g, p)
    inp = random_inputs(rng, g, ['both', 'edges', 'states', 'both'][seed])
    k = kernel_with(model, p, inp, kind)
    limited = 0
    for h in (0.003, 1.0, 0.01, 0.003, 0.5):
        x = rng.normal(size=n) * rng.uniform(0.05, 1.0)
        x[rng.random(n) < 0.2] = 0.0
        ref = rhs(x, g, p, inp)
        limited += bool(np.linalg.norm(ref) >= 8.0 - 1e-9)
        assert np.allclose(k.increment(x, h), h * ref, rtol=1e-10, atol=1e-12 * h)
        assert np.allclose(k.drift(x), ref, rtol=1e-10, atol=1e-12)
    if seed % 2:
        assert limited  # the limit is active for some of the states


@pytest.mark.parametrize('alpha', ['shared', 'first largest', 'first smallest', 'varied'])
@pytest.mark.parametrize('beta', ['one', 'shared', 'below one', 'one or more', 'one or less'])
@pytest.mark.parametrize('dense', [True, False])
def test_kernel_equals_dense_formula_with_shared_parameters(alpha, beta, dense):
    """The kernel's shortcuts for one shared α or β = 1 everywhere hold exactly when they apply.

    A first α that is the largest or the smallest, or β >= 1 or <= 1 everywhere, is not shared.
    """
    rng = np.random.default_rng(7)
    g = random_graph(rng, 7, 0.4)
    n = g.n
    rest = rng.uniform(5, 20, n - 1)
    al = {'shared': np.full(n, 12.0), 'first largest': np.r_[25.0, rest],
          'first smallest': np.r_[2.0, rest], 'varied': np.r_[12.0, rest]}[alpha]
    be = {'one': np.ones(n), 'shared': np.full(n, 2.0),
          'one or more': np.r_[1.0, 1.5, np.ones(n - 2)],
          'one or less': np.r_[0.6, 1.0, np.ones(n - 2)],
          'below one': rng.uniform(0.4, 0.9, n)}[beta]
    p = PSMParams(alpha=al, beta=be, nu=rng.uniform(0.5, 2, n))
    gr = rng.uniform(-3, 9, n)
    b = rng.uniform(-1e-2, 3e-2, g.n_edges)
    check_against_dense(rng, g, p, dense, gr, b, samples=4)


@pytest.mark.parametrize('noise', [0.0, 0.05])
@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
def test_a_step_is_the_euler_sub_steps_its_stiffness_bound_asks_for(kind, noise):
    """A step takes the Euler sub-steps its stiffness bound asks for.

    ``advance(dt)`` takes ``ceil(dt κ / max_substep)`` sub-steps (at least one) of
    ``h = dt / n``, each the filter, then ``h ẋ``, then the noise ``ε √h N(0, 1)``.
    """
    rng = np.random.default_rng(5)
    g = random_graph(rng, 6, 0.4)
    n = g.n
    p = PSMParams(alpha=rng.uniform(2, 30, n), beta=rng.uniform(0.5, 2, n), epsilon=noise,
                  seed=9, filter_time_constant=0.02, max_substep=0.05, speed_limit=30.0)
    model = Model.build(g, p)
    inp = random_inputs(rng, g)
    k, ref = kernel_with(model, p, inp, kind), kernel_with(model, p, inp, kind)
    normal = np.random.default_rng(9)
    x = np.abs(rng.normal(size=n)) * 0.2
    x[0] = 1.0
    x_ref = x.copy()
    for dt in (1e-15, 0.0013, 0.02, 3 * p.max_substep / ref.kappa, 0.004):
        ratio = dt * ref.kappa / p.max_substep
        steps = max(1, math.ceil(ratio - 1e-6))  # the ratio 3 up to rounding: three sub-steps
        assert k.advance(x, dt) == steps
        h = dt / steps
        for _ in range(steps):
            if ref.filtering:
                ref._filter(h)
            x_ref += ref.increment(x_ref, h)
            if noise:
                x_ref += noise * math.sqrt(h) * normal.standard_normal(n)
        assert np.array_equal(x, x_ref), dt
        assert k.kappa == ref.kappa and k.filtering == ref.filtering


def test_a_step_of_more_than_100000_sub_steps_raises_and_leaves_the_state():
    """Up to 100 000 sub-steps run; one more raises NumericalError before the first."""
    p = PSMParams()
    k = Kernel(Model.build(ring(3), p), p)
    k.increment = lambda x, h: np.zeros_like(x)  # only the count matters here
    x = np.array([1.0, 0.0, 0.0])
    assert k.advance(x, 100000 * p.max_substep / k.kappa) == 100000
    k.increment = None  # a sub-step would now fail
    with pytest.raises(NumericalError, match='100001 sub-steps'):
        k.advance(x, 100001 * p.max_substep / k.kappa)
    assert np.array_equal(x, [1.0, 0.0, 0.0])


def test_graphs_of_up_to_48_states_take_the_dense_kernel_by_default():
    """The default formulation: dense up to 48 states, sparse above; either can be forced."""
    p = PSMParams()
    for n, dense in ((2, True), (47, True), (48, True), (49, False), (60, False)):
        assert Kernel(Model.build(ring(n), p), p).dense is dense, n
        assert Kernel(Model.build(ring(n), p), p, dense=not dense).dense is not dense, n


def star(extra: int) -> Graph:
    """Return a hub with 7 successors and ``extra`` one-way edges between them.

    The hub's edges make 56 coupling entries, each extra edge 2.
    """
    names = ['h'] + [f's{k}' for k in range(7)]
    chain = [('s0', 's1'), ('s2', 's3'), ('s4', 's5'), ('s6', 'h'), ('s1', 's2')]
    return Graph(names, [('h', s) for s in names[1:]] + chain[:extra])


def test_small_dense_graphs_take_the_scalar_filter_by_default():
    """Small dense graphs take the scalar filter and rebuilds.

    Up to SCALAR_MAX_STATES states and SCALAR_MAX_ENTRIES coupling entries (forward, backward
    and competitor), dense only; either can be forced.
    """
    p = PSMParams()
    cases = [(ring(2), True), (ring(SCALAR_MAX_STATES), True),
             (ring(SCALAR_MAX_STATES + 1), False), (star(4), True), (star(5), False)]
    for graph, scalar in cases:
        model = Model.build(graph, p)
        entries = 2 * graph.n_edges + model.pj.size
        if graph.n_edges == 11:
            assert entries == SCALAR_MAX_ENTRIES  # star(4) lies on the bound
        assert scalar == (graph.n <= SCALAR_MAX_STATES and entries <= SCALAR_MAX_ENTRIES)
        assert Kernel(model, p).scalar is scalar, graph.n
        assert Kernel(model, p, dense=False).scalar is False
        assert Kernel(model, p, scalar=not scalar).scalar is not scalar


@pytest.mark.parametrize('gamma', [2.0, 3.0])
@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
def test_a_single_state_decays_to_its_saddle_like_the_dense_formula(kind, gamma):
    """One state and no transition: the kernel's drift is the dense formula's, for any x."""
    g = Graph(['only'], [])
    p = PSMParams(alpha=7.0, beta=1.5, gamma=gamma)
    model = Model.build(g, p)
    k = Kernel(model, p, dense=kind != 'sparse', scalar=kind == 'scalar')
    k.set_greediness(np.array([2.0]))
    for x0 in (0.0, 0.3, 1.0 / 1.5, 1.2, -0.2):
        x = np.array([x0])
        ref = dense_rhs(x, g, model.alpha, model.beta, model.nu, model.gamma, np.array([2.0]),
                        np.zeros((1, 1)))
        assert np.allclose(k.drift(x), ref, rtol=1e-12, atol=1e-14), x0


@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
@pytest.mark.parametrize('bias', [-0.02, 0.02])
def test_a_single_transition_with_a_bias_of_either_sign_is_the_dense_formula(kind, bias):
    """One transition, pushed (bias > 0) or avoided (bias < 0): the kernel's drift is rhs."""
    g = Graph(['a', 'b'], [('a', 'b')])
    p = PSMParams(alpha=[6.0, 9.0], beta=[1.0, 1.3])
    model = Model.build(g, p)
    inp = Inputs(np.array([bias]), np.array([1.5, 0.5]), np.zeros(1), np.zeros(2),
                 np.zeros(1), np.zeros(1))
    k = Kernel(model, p, dense=kind != 'sparse', scalar=kind == 'scalar')
    k.set_bias(inp.bias)
    k.set_greediness(inp.greediness)
    for x in ([1.0, 0.0], [0.7, 0.2], [0.4, 0.6], [0.05, 0.9]):
        x = np.array(x)
        assert np.allclose(k.drift(x), rhs(x, g, p, inp), rtol=1e-12, atol=1e-14), x
