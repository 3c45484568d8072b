"""Properties of the activations Λ and phases Φ of one transition along its path (no identities).

A transition i -> j moves the state from the axis of i to the axis of j: on the path
``x = (cos θ, sin θ)`` its phase passes 0 -> 1 and its activation must rise from 0 to 1 at the
half-way point and fall back to 0, symmetric about it, while the state activations hand over
from i to j. Every implementation of the formulas (per property, one pass, Python floats) must
show it.
"""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from phase_state_machine.activations import (edge_activations, edge_phases, outputs,
                                             outputs_small, state_activations)
from phase_state_machine.reference import dense_activations

SRC = np.array([0])
DST = np.array([1])


def along_path(impl: str, theta: float, scale: float = 1.0):
    """Return (Λ of i -> j, Φ, state Λ) at ``scale (cos θ, sin θ, 0)`` with one implementation."""
    x = scale * np.array([math.cos(theta), math.sin(theta), 0.0])
    if impl == 'properties':
        lam = edge_activations(x, SRC, DST)
        return lam[0], edge_phases(x, SRC, DST)[0], state_activations(x, lam)
    if impl == 'outputs':
        lam, phi, st = outputs(x, SRC, DST)
    else:
        lam, phi, st = outputs_small(x, [(0, 1, 0.0)])
    return lam[0], phi[0], st


@pytest.mark.parametrize('scale', (1.0, 0.05, 3.0))
@pytest.mark.parametrize('impl', ('properties', 'outputs', 'small'))
def test_a_transition_rises_to_one_half_way_and_falls_back(impl, scale):
    """Λ is 0 at the ends, 1 at phase 0.5, rises then falls, and Λ(Φ) = Λ(1 − Φ).

    The shape does not depend on the norm of x (Λ and Φ are homogeneous of degree 0).
    """
    thetas = np.linspace(0.0, math.pi / 2, 201)
    lam, phi, st = zip(*(along_path(impl, t, scale) for t in thetas))
    lam, phi, st = np.array(lam), np.array(phi), np.array(st)
    assert lam[0] == pytest.approx(0.0, abs=1e-12) and lam[-1] == pytest.approx(0.0, abs=1e-12)
    assert phi[0] == pytest.approx(0.0) and phi[-1] == pytest.approx(1.0)
    assert np.all(np.diff(phi) > 0.0)                     # the phase passes 0 -> 1
    mid = 100
    assert phi[mid] == pytest.approx(0.5) and lam[mid] == pytest.approx(1.0)
    assert np.all(np.diff(lam[:mid + 1]) >= -1e-12)       # rises ...
    assert np.all(np.diff(lam[mid:]) <= 1e-12)            # ... and falls
    assert np.allclose(lam, lam[::-1], atol=1e-9)         # symmetric in the phase
    # on the path Λ = 8 Φ (1 − Φ) ((1 − Φ)² + Φ²): a quarter of the way it is 15/16
    lam_q, phi_q, _ = along_path(impl, math.atan(1.0 / 3.0), scale)
    assert phi_q == pytest.approx(0.25) and lam_q == pytest.approx(15.0 / 16.0, rel=1e-6)
    # the states hand over: i fully active at the start, j at the end, none at the middle
    assert st[0][0] == pytest.approx(1.0) and st[-1][1] == pytest.approx(1.0)
    assert np.max(st[mid]) == pytest.approx(0.0, abs=1e-6)


@st.composite
def graphs_and_states(draw):
    """Draw (src, dst, x): a graph of 2 to 7 states and a non-zero state of either sign."""
    n = draw(st.integers(2, 7))
    pairs = [(i, j) for i in range(n) for j in range(n) if i != j]
    edges = draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=len(pairs), unique=True))
    x = np.array(draw(st.lists(st.floats(-2.0, 2.0), min_size=n, max_size=n)))
    x[draw(st.integers(0, n - 1))] = draw(st.floats(0.05, 2.0))  # never the origin
    src, dst = (np.array(v) for v in zip(*edges))
    return src, dst, x


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(graphs_and_states())
def test_every_implementation_gives_the_activation_pattern_of_the_dense_reference(case):
    """Λ of every transition and state equals the dense matrix formula, for any graph and x.

    The reference builds the whole (n, n) matrix from one expression (reference.py); the
    per-edge implementations gather, clip and normalise their own way and add ``TINY`` to their
    denominators: with some ``|x_i| >= 0.05`` that moves Λ by less than 1e-7.
    """
    src, dst, x = case
    t = np.zeros((len(x), len(x)))
    t[dst, src] = 1.0
    ref = dense_activations(x, t)
    lam = edge_activations(x, src, dst)
    impls = {'properties': (lam, state_activations(x, lam)),
             'outputs': outputs(x, src, dst)[::2],
             'small': outputs_small(x, [(int(i), int(j), 0.0) for i, j in zip(src, dst)])[::2]}
    for name, (edges, states) in impls.items():
        assert np.allclose(edges, ref[dst, src], rtol=1e-6, atol=1e-7), name
        assert np.allclose(states, np.diag(ref), rtol=1e-6, atol=1e-7), name
