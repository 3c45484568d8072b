"""The timing of one transition of the running machine: properties an error in the model breaks.

A transition ``a -> b`` of the machine, started by a small bias from the state ``a``, must carry
its phase Φ from 0 to 1 while its activation Λ rises to 1 at Φ = 0.5 and falls back, and must
take the time the speed parameters predict: the central 80 % of the phase (0.1 -> 0.9) lasts
``0.8 D`` with ``D`` the nominal duration of the plain channel (:func:`nominal_duration`,
integrated separately from the kernel), ``D`` scales as ``1 / alpha``, and a speed exponent
``A`` on every state and transition divides it by ``2^A``, a greediness ``g`` of ``b`` in
(0, 1] multiplies it by ``1 / g``. Hypothesis draws the parameters.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from phase_state_machine import Graph, nominal_duration, PhaseStateMachine, PSMParams

#: deterministic examples (reproducible in CI and under mutation testing), no example database
PROPERTY = settings(max_examples=8, deadline=None, derandomize=True, database=None)


def transit(alpha: float, speed: float = 0.0, dense: bool = False, greediness: float = 1.0):
    """Run ``a -> b`` (of ``a -> b -> c``) from ``a`` until Φ > 0.95; return (t, Λ, Φ, Λ of b).

    The step is a fixed fraction of the transition's time scale ``1 / (2^A alpha)``.
    """
    graph = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'c')])
    rate = alpha * 2.0 ** speed
    psm = PhaseStateMachine(graph, PSMParams(alpha=alpha, dt=0.05 / rate), initial='a',
                            dense=dense)
    psm.set_bias({'a->b': 1e-3})
    psm.set_greediness({'b': greediness})
    psm.set_speed({'a': speed, 'b': speed, 'c': speed, 'a->b': speed, 'b->c': speed})
    rows = []
    while not rows or rows[-1][2] < 0.95:
        psm.step()
        lam, phi, states = psm.outputs()
        rows.append((psm.t, lam[0], phi[0], states[1]))
        assert psm.t < 40.0 / (rate * greediness), 'the transition did not complete'
    return tuple(np.array(col) for col in zip(*rows))


def central_duration(t: np.ndarray, phi: np.ndarray) -> float:
    """Return the time (s) the phase takes from 0.1 to 0.9 (linear interpolation)."""
    return float(np.interp(0.9, phi, t) - np.interp(0.1, phi, t))


@settings(PROPERTY)
@given(alpha=st.floats(4.0, 40.0), speed=st.floats(-1.0, 1.5), dense=st.booleans())
def test_a_transition_takes_the_time_its_speed_parameters_predict(alpha, speed, dense):
    """Φ 0.1 -> 0.9 lasts 0.8 D(alpha) / 2^A; Λ peaks at Φ = 0.5 and the phase only advances."""
    t, lam, phi, _ = transit(alpha, speed, dense)
    predicted = 0.8 * nominal_duration(alpha, alpha, 1.0, 1.0, 1.0) / 2.0 ** speed
    assert math.isclose(central_duration(t, phi), predicted, rel_tol=0.01)
    assert np.all(np.diff(phi) > 0.0)
    peak = int(np.argmax(lam))
    assert lam[peak] > 0.999 and abs(phi[peak] - 0.5) < 0.02
    rising, falling = phi < 0.45, phi > 0.55
    assert np.all(np.diff(lam[rising]) > 0.0) and np.all(np.diff(lam[falling]) < 0.0)


@settings(PROPERTY)
@given(alpha=st.floats(4.0, 40.0), factor=st.sampled_from([0.5, 2.0, 3.0]))
def test_the_duration_scales_inversely_with_the_growth_rate(alpha, factor):
    """Multiplying every alpha by k divides the transition's central duration by k."""
    t1, _, phi1, _ = transit(alpha)
    t2, _, phi2, _ = transit(alpha * factor)
    ratio = central_duration(t1, phi1) / central_duration(t2, phi2)
    assert math.isclose(ratio, factor, rel_tol=0.01)


def test_the_successor_takes_over_as_the_phase_completes():
    """Λ of ``b`` is near 0 while Φ < 0.1 and rises to dominate as Φ passes 0.9."""
    t, lam, phi, state_b = transit(10.0)
    assert state_b[phi < 0.1].max() < 0.05
    assert state_b[-1] > lam[-1] and np.all(np.diff(state_b[phi > 0.5]) > 0.0)


@pytest.mark.parametrize('greediness', (0.5, 0.25))
def test_a_weaker_greediness_slows_the_channel_in_proportion(greediness):
    """A greediness g in (0, 1] of ``b`` multiplies the central duration by 1 / g."""
    t1, _, phi1, _ = transit(10.0)
    t2, _, phi2, _ = transit(10.0, greediness=greediness)
    ratio = central_duration(t2, phi2) / central_duration(t1, phi1)
    assert math.isclose(ratio, 1.0 / greediness, rel_tol=0.01)
