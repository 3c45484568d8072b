"""The kernel's cached coefficients against the plain formulas they replace, bit for bit.

The kernel rebuilds ``M``, ``D`` and the bias matrices from precomputed index and ρΔ arrays and
tracks the filter state and the stiffness bound incrementally. Here every cache is compared,
sub-step by sub-step while the low-pass filter runs, with the direct construction from
:func:`coupling_entries` and ``np.add.at`` (the kernel's previous code).
"""

import numpy as np
import pytest

from phase_state_machine import Graph, Model, PSMParams
from phase_state_machine.dynamics import coupling_entries
from phase_state_machine.kernel import Kernel


def random_graph(rng, n, p=0.35):
    """Return a random graph with bidirectional pairs and siblings."""
    names = [f'q{k}' for k in range(n)]
    edges = [(names[i], names[j]) for i in range(n) for j in range(n)
             if i != j and rng.random() < p]
    return Graph(names, edges)


def reference(k: Kernel) -> dict:
    """Return the caches as the direct formulas build them from ``k.g`` and ``k.b``."""
    m = k.model
    n = k.n
    rows, cols, vals, edge = coupling_entries(m, k.g)
    gated = edge >= 0
    sig = m.signs[np.maximum(edge, 0)].astype(float)
    vals = np.where(gated, 0.5 * vals, vals)
    keep = vals != 0.0
    dmask = gated & keep
    out = {'rows': rows[keep], 'cols': cols[keep], 'vals': vals[keep],
           'gated': bool(dmask.any()), 'drows': rows[dmask], 'dcols': cols[dmask],
           'dvals': sig[dmask] * vals[dmask]}
    mm = k.rho0.copy() if k.dense else None
    if k.dense:
        np.add.at(mm, (out['rows'], out['cols']), out['vals'])
        d = np.zeros((n, n))
        np.add.at(d, (out['drows'], out['dcols']), out['dvals'])
        out['M'], out['D'] = mm, d
    pos = np.flatnonzero(k.b > 0.0)
    src = m.src[pos]
    out['bias_on'] = pos.size > 0
    out['bsrc'], out['bdst'] = src, m.dst[pos]
    out['bval'] = k.b[pos] * k.bias_sign[pos] * (k.inv_beta[src] ** 2)
    bd = np.zeros((n, n))
    np.add.at(bd, (out['bdst'], out['bsrc']), out['bval'])
    out['Bd'] = bd
    neg = np.flatnonzero(k.b < 0.0)
    out['avoid_on'] = neg.size > 0
    out['nsrc'], out['ndst'] = m.src[neg], m.dst[neg]
    out['nval'] = k.b[neg] * k.inv_beta[m.src[neg]] ** 2
    out['nscale'] = 2.0 * k.alpha[m.dst[neg]] / -k.b[neg]
    gmax = max(float(np.max(np.abs(k.g_target))), float(np.max(np.abs(k.g))))
    amax = max(0.0, float(k.speed_e.max()) if k.speed_e.size else 0.0, float(k.speed_s.max()))
    bmax = (max(float(np.max(np.abs(k.b))), float(np.max(np.abs(k.b_target))))
            if k.b.size else 0.0)
    kmax = float(np.max(np.abs(k.phase_gain))) if k.phase_gain.size else 0.0
    avoid = 2.0 * k.alpha_max if (np.any(k.b < 0.0) or np.any(k.b_target < 0.0)) else 0.0
    out['kappa'] = (2.0 ** amax * k.alpha_max * max(1.0, 0.5 * (gmax + 1.0)) + bmax
                    + 2.0 * kmax + avoid)
    out['filtering'] = k.tau > 0.0 and (not np.array_equal(k.g, k.g_target)
                                        or not np.array_equal(k.b, k.b_target))
    return out


def assert_caches_equal(k: Kernel) -> None:
    """Assert that every cache of ``k`` equals the reference bit for bit."""
    ref = reference(k)
    assert k.gated == ref['gated']
    assert k.bias_on == ref['bias_on']
    assert k.avoid_on == ref['avoid_on']
    assert k.kappa == ref['kappa']
    assert k.filtering == ref['filtering']
    if k.dense:
        assert np.array_equal(k.M, ref['M'])
        if k.gated:
            assert np.array_equal(k.D, ref['D'])
        if k.bias_on:
            assert np.array_equal(k.Bd, ref['Bd'])
    else:
        for name in ('rows', 'cols', 'vals', 'bsrc', 'bdst', 'bval'):
            assert np.array_equal(getattr(k, name), ref[name]), name
        if k.gated:
            for name in ('drows', 'dcols', 'dvals'):
                assert np.array_equal(getattr(k, name), ref[name]), name
    if k.avoid_on:
        for name in ('nsrc', 'ndst', 'nval', 'nscale'):
            assert np.array_equal(getattr(k, name), ref[name]), name


@pytest.mark.parametrize('seed', range(8))
@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
def test_caches_equal_direct_formulas_while_filtering(seed, kind):
    """Random graphs and inputs of both signs: every filter sub-step leaves exact caches."""
    rng = np.random.default_rng(seed)
    g = random_graph(rng, int(rng.integers(2, 10)))
    n = g.n
    p = PSMParams(alpha=rng.uniform(2, 30, n), beta=rng.uniform(0.5, 2, n),
                  nu=rng.uniform(0.5, 2, n), filter_time_constant=[0.0, 0.01, 0.05][seed % 3])
    k = Kernel(Model.build(g, p), p, dense=kind != 'sparse', scalar=kind == 'scalar')
    assert k.scalar == (kind == 'scalar')
    assert_caches_equal(k)
    x = np.abs(rng.normal(size=n)) * 0.3
    x[0] = 1.0
    for round_ in range(6):
        greed = rng.uniform(-3, 9, n)
        greed[rng.random(n) < 0.3] = 1.0  # some entries stay at their value
        bias = rng.uniform(-1e-2, 3e-2, g.n_edges)
        bias[rng.random(g.n_edges) < 0.3] = 0.0
        if round_ == 4:
            k.set_inputs(bias, greed)
        elif round_ % 2:
            k.set_greediness(greed)
        else:
            k.set_bias(bias)
        assert_caches_equal(k)
        if round_ == 3:
            k.set_speed(rng.uniform(-1, 1, g.n_edges), rng.uniform(-1, 1, n))
            assert_caches_equal(k)
        for _ in range(40):
            if k.filtering:
                k._filter(0.002)
            assert_caches_equal(k)
            x += k.increment(x, 0.002)
    k.reset_filters()
    assert_caches_equal(k)


@pytest.mark.parametrize('scalar', [True, False])
def test_filter_converges_and_stops(scalar):
    """The filter snaps to its targets and then reports that it is no longer filtering."""
    g = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'a'), ('b', 'c')])
    p = PSMParams(alpha=4.0, filter_time_constant=0.05)
    k = Kernel(Model.build(g, p), p, scalar=scalar)
    k.set_greediness(np.array([1.0, 6.5, -1.0]))
    k.set_bias(np.array([0.3, 0.0, 0.02]))
    assert k.filtering
    steps = 0
    while k.filtering:
        k._filter(0.002)
        steps += 1
        assert steps < 5000
    assert np.array_equal(k.g, k.g_target) and np.array_equal(k.b, k.b_target)
    assert_caches_equal(k)
    assert 400 < steps < 1000  # ln(1e10) tau / h = 576 sub-steps, give or take the scale


@pytest.mark.parametrize('graph', ['no transitions', 'positive biases', 'negative biases'])
@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
def test_caches_equal_direct_formulas_for_every_input_and_bias_sign(graph, kind):
    """A graph without transitions, biases of one sign only, speed and enslavement: exact caches.

    With the filter on, the inputs are set together (first from the neutral inputs), then each on
    its own, then together, and filtered.
    """
    rng = np.random.default_rng(11)
    if graph == 'no transitions':
        g = Graph(['a', 'b', 'c'], [])
    else:
        g = Graph(['a', 'b', 'c', 'd'], [('a', 'b'), ('b', 'a'), ('b', 'c'), ('c', 'd'),
                                         ('d', 'a'), ('a', 'c')])
    n, e = g.n, g.n_edges
    p = PSMParams(alpha=rng.uniform(2, 30, n), beta=rng.uniform(0.5, 2, n),
                  filter_time_constant=0.01)
    k = Kernel(Model.build(g, p), p, dense=kind != 'sparse', scalar=kind == 'scalar')
    assert k.scalar == (kind == 'scalar')
    sign = -1.0 if graph == 'negative biases' else 1.0
    for round_ in range(3):
        bias = sign * rng.uniform(1e-3, 3e-2, e)
        greed = rng.uniform(-3, 9, n)
        if round_ != 1:  # first: targets of one sign while the bias is still 0
            k.set_inputs(bias, greed)
        else:
            k.set_bias(bias)
            assert_caches_equal(k)
            k.set_greediness(greed)
        assert_caches_equal(k)
        k.set_speed(rng.uniform(-1, 2, e), rng.uniform(-1, 2, n))
        assert_caches_equal(k)
        k.set_enslavement(rng.uniform(0, 1, e), rng.uniform(0, 30, e) * (rng.random(e) < 0.7))
        assert_caches_equal(k)
        for _ in range(30):
            if k.filtering:
                k._filter(0.002)
            assert_caches_equal(k)
    k.reset_filters()
    assert_caches_equal(k)


def low_pass(value: np.ndarray, target: np.ndarray, c: float) -> tuple:
    """Return ``(new value, snapped)`` after one step of the documented filter.

    The step is ``v += c (target − v)``, snapped to the target once within
    ``1e-10 (1 + max|target|)``.
    """
    new = value + (target - value) * c
    if np.max(np.abs(target - new)) <= 1e-10 * (1.0 + np.max(np.abs(target))):
        return target.copy(), True
    return new, False


@pytest.mark.parametrize('scale', [0.0, 1e-3, 1.0, 500.0])
@pytest.mark.parametrize('setter', ['separately', 'together'])
@pytest.mark.parametrize('scalar', [True, False])
@pytest.mark.parametrize('tau, sign', [(0.05, 1.0), (0.05, -1.0), (0.002, 1.0)])
def test_the_filter_snaps_to_its_target_exactly_within_its_tolerance(scale, setter, scalar,
                                                                     tau, sign):
    """The filter snaps to its target exactly within its tolerance, not before.

    Sub-step by sub-step the filtered inputs follow ``v += (1 − e^(−h/τ)) (target − v)`` bit
    for bit and snap on the first sub-step within ``1e-10 (1 + max|target|)``. The targets
    lie above or below the start (``sign``); a sub-step longer than τ (0.004 s against 0.002 s)
    moves most of the way at once.
    """
    g = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'a'), ('b', 'c')])
    h = 0.004
    p = PSMParams(alpha=4.0, filter_time_constant=tau)
    k = Kernel(Model.build(g, p), p, scalar=scalar)
    assert k.scalar == scalar
    g_target = np.array([1.0, 0.5, -0.25]) * scale * sign
    b_target = np.array([0.3, 0.0, -0.2]) * scale * sign
    if setter == 'together':
        k.set_inputs(b_target, g_target)
    else:
        k.set_bias(b_target)
        k.set_greediness(g_target)
    g_now, b_now = np.ones(3), np.zeros(3)
    g_done, b_done = np.array_equal(g_now, g_target), np.array_equal(b_now, b_target)
    c = 1.0 - np.exp(-h / tau)
    extra = 0
    for step in range(2000):
        assert k.filtering == (not (g_done and b_done)), step
        if not k.filtering:
            extra += 1
            if extra > 3:
                break
        else:
            k._filter(h)
            if not g_done:
                g_now, g_done = low_pass(g_now, g_target, c)
            if not b_done:
                b_now, b_done = low_pass(b_now, b_target, c)
        assert np.array_equal(k.g, g_now) and np.array_equal(k.b, b_now), step
        assert_caches_equal(k)
    assert g_done and b_done


@pytest.mark.parametrize('setter', ['bias', 'greediness', 'together'])
@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
def test_without_a_filter_an_input_applies_at_once(setter, kind):
    """With ``filter_time_constant = 0`` a new target is the filtered value at once."""
    g = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'a'), ('b', 'c')])
    p = PSMParams(alpha=4.0)
    k = Kernel(Model.build(g, p), p, dense=kind != 'sparse', scalar=kind == 'scalar')
    assert k.scalar == (kind == 'scalar')
    greed, bias = np.array([2.0, -0.5, 3.0]), np.array([0.02, -0.01, 0.0])
    if setter == 'together':
        k.set_inputs(bias, greed)
    elif setter == 'bias':
        k.set_bias(bias)
        greed = np.ones(3)
    else:
        k.set_greediness(greed)
        bias = np.zeros(3)
    assert np.array_equal(k.g, greed) and np.array_equal(k.b, bias)
    assert not k.filtering
    assert_caches_equal(k)


@pytest.mark.parametrize('kind', ['sparse', 'dense', 'scalar'])
def test_inputs_set_to_what_they_already_are_start_no_filtering(kind):
    """With a filter, setting the inputs to their current values leaves nothing to filter."""
    g = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'a'), ('b', 'c')])
    p = PSMParams(alpha=4.0, filter_time_constant=0.05)
    k = Kernel(Model.build(g, p), p, dense=kind != 'sparse', scalar=kind == 'scalar')
    k.set_inputs(np.zeros(g.n_edges), np.ones(g.n))      # the neutral inputs again
    assert not k.filtering
    k.set_bias(np.zeros(g.n_edges))
    k.set_greediness(np.ones(g.n))
    assert not k.filtering
    k.set_inputs(np.full(g.n_edges, 0.01), np.ones(g.n))
    assert k.filtering
    k.reset_filters()                                     # at the targets: nothing to filter
    assert not k.filtering
    k.set_bias(np.full(g.n_edges, 0.01))
    assert not k.filtering


@pytest.mark.parametrize('dense', [True, False])
def test_positive_biases_add_no_avoidance_to_the_stiffness_bound(dense):
    """While positive biases are filtered in, κ = α_max max(1, (g_max + 1)/2) + B_max.

    No avoidance term (2 α_max): that belongs to negative biases only.
    """
    g = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'a'), ('b', 'c')])
    p = PSMParams(alpha=[4.0, 6.0, 9.0], filter_time_constant=0.02)
    k = Kernel(Model.build(g, p), p, dense=dense, scalar=False)
    target = np.array([0.03, 0.01, 0.02])
    k.set_bias(target)
    for _ in range(50):
        k._filter(0.004)
        bmax = max(float(np.abs(k.b).max()), float(np.abs(target).max()))
        assert k.kappa == pytest.approx(9.0 + bmax, rel=1e-12)
