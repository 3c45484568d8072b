"""Demonstration profiles over the phase: the path follows the phase and rests at vias."""

import numpy as np
import pytest

from handover_node.errors import ConfigError
from handover_node.motion.config import DemoConfig
from handover_node.motion.demos import piecewise_min_jerk, piecewise_phase

Z = np.linspace(0.0, 1.0, 1001)


def test_a_single_segment_follows_the_phase_linearly():
    q = piecewise_phase(Z, np.array([0.0, 1.0]), np.array([[0.0, 1.0], [2.0, -1.0]]))
    np.testing.assert_allclose(q[:, 0], 2.0 * Z, atol=1e-12)
    np.testing.assert_allclose(q[:, 1], 1.0 - 2.0 * Z, atol=1e-12)


def test_the_path_rests_at_a_via_and_through_a_dwell():
    knots = np.array([0.0, 0.3, 0.6, 1.0])
    points = np.array([[0.0], [0.0], [1.0], [0.5]])      # dwell, rise, return
    q = piecewise_phase(Z, knots, points)[:, 0]
    rate = np.gradient(q, Z)
    assert np.all(q[Z <= 0.3] == 0.0)
    for knot in (0.3, 0.6):
        assert abs(rate[np.argmin(np.abs(Z - knot))]) < 0.02
    np.testing.assert_allclose(q[[0, 300, 600, 1000]], points[:, 0], atol=1e-12)
    assert rate[-1] == pytest.approx(-0.5 / 0.4, rel=0.02)   # ends at the segment's mean rate


def test_the_phase_profile_peaks_lower_than_the_min_jerk_one():
    knots, points = np.array([0.0, 1.0]), np.array([[0.0], [1.0]])
    peak_phase = np.max(np.gradient(piecewise_phase(Z, knots, points)[:, 0], Z))
    peak_mj = np.max(np.gradient(piecewise_min_jerk(Z, knots, points)[:, 0], Z))
    assert peak_phase == pytest.approx(1.0)
    assert peak_mj == pytest.approx(1.875, rel=1e-3)


def test_an_unknown_profile_names_the_field():
    with pytest.raises(ConfigError, match='demos.profile'):
        DemoConfig(profile='cubic')
