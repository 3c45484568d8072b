"""Tempo governor: the phase slows exactly where the reference would exceed its bounds."""

import dataclasses

import numpy as np
import pytest

from handover_node.errors import ConfigError
from handover_node.motion.config import TempoConfig
from handover_node.motion.tempo import TempoGovernor, tcp_speed_bound

V = np.full(7, 2.0)
DT = 0.004
ON = TempoConfig(enabled=True, lookahead=0.0)


def test_the_tcp_bound_falls_with_the_distance_to_the_hand():
    c = ON
    assert tcp_speed_bound(None, c) == c.far_speed
    assert tcp_speed_bound(1.0, c) == c.far_speed
    assert tcp_speed_bound(c.near_distance, c) == c.near_speed
    assert tcp_speed_bound(0.0, c) == c.near_speed
    middle = 0.5 * (c.near_distance + c.far_distance)
    assert tcp_speed_bound(middle, c) == pytest.approx(0.5 * (c.near_speed + c.far_speed))
    d = np.linspace(0.0, 0.6, 61)
    assert np.all(np.diff([tcp_speed_bound(x, c) for x in d]) >= 0.0)


def test_full_tempo_while_the_reference_is_within_its_bounds():
    g = TempoGovernor(ON, V, DT)
    v = 0.5 * ON.velocity_share * V
    for _ in range(100):
        assert g.update(v, np.array([0.1, 0.0, 0.0]), 0.5) == 1.0
    assert g.slowed_ticks == 0


def test_a_joint_velocity_over_its_share_slows_the_phase_to_the_share():
    g = TempoGovernor(ON, V, DT)
    demand = 2.0 * ON.velocity_share * V      # twice what the bound allows, at full tempo
    for _ in range(200):
        # the reference velocity scales with the tempo it was made at
        tempo = g.update(demand * g.tempo, np.zeros(3), None)
    assert tempo == pytest.approx(0.5, abs=1e-3)
    assert g.slowed_ticks > 0


def test_near_the_hand_the_tcp_slows_to_the_near_speed():
    g = TempoGovernor(ON, V, DT)
    tcp = np.array([0.0, 0.0, 0.5])            # m/s at full tempo
    for _ in range(200):
        g.update(np.zeros(7), tcp * g.tempo, 0.05)
    assert np.linalg.norm(tcp * g.tempo) == pytest.approx(ON.near_speed, rel=1e-3)


def test_an_acceleration_over_its_share_slows_the_phase_by_its_square_root():
    a_max = np.full(7, 10.0)
    g = TempoGovernor(ON, V, DT, a_max)
    demand = 4.0 * ON.acceleration_share * a_max   # four times the bound, at full tempo
    for _ in range(300):
        # the path's acceleration scales with the square of the tempo it was made at
        tempo = g.update(np.zeros(7), np.zeros(3), None, acceleration=demand * g.tempo ** 2)
    assert tempo == pytest.approx(0.5, abs=1e-3)
    within = TempoGovernor(ON, V, DT, a_max)
    a = 0.9 * ON.acceleration_share * a_max
    assert all(within.update(np.zeros(7), np.zeros(3), None, acceleration=a) == 1.0
               for _ in range(50))
    # without acceleration limits, or without an acceleration, nothing is bounded
    assert TempoGovernor(ON, V, DT).update(np.zeros(7), np.zeros(3), None,
                                           acceleration=100 * a_max) == 1.0
    assert TempoGovernor(ON, V, DT, a_max).update(np.zeros(7), np.zeros(3), None) == 1.0
    nan = TempoGovernor(ON, V, DT, a_max)
    assert nan.update(np.zeros(7), np.zeros(3), None, acceleration=np.full(7, np.nan)) == 1.0


def test_the_lookahead_slows_before_the_tcp_is_near():
    ahead = dataclasses.replace(ON, lookahead=0.2)
    g0, g1 = TempoGovernor(ON, V, DT), TempoGovernor(ahead, V, DT)
    tcp = np.array([ON.far_speed, 0.0, 0.0])
    # at the far speed: within the bound here, not where the TCP is 0.2 s later
    d = ON.far_distance
    assert g0.update(np.zeros(7), tcp, d) == 1.0
    assert g1.update(np.zeros(7), tcp, d) < 1.0


def test_the_tempo_changes_at_bounded_rates_and_never_below_its_floor():
    g = TempoGovernor(ON, V, DT)
    huge = 1e6 * V
    seen = [g.update(huge, np.zeros(3), None) for _ in range(400)]
    steps = np.diff([1.0] + seen)
    assert np.all(steps >= -ON.fall_rate * DT - 1e-12)
    assert min(seen) == pytest.approx(ON.min_tempo)
    back = [g.update(np.zeros(7), np.zeros(3), None) for _ in range(400)]
    assert np.all(np.diff([seen[-1]] + back) <= ON.rise_rate * DT + 1e-12)
    assert back[-1] == 1.0


def test_disabled_is_full_tempo_whatever_the_demand():
    g = TempoGovernor(TempoConfig(enabled=False), V, DT)
    assert g.update(1e6 * V, np.full(3, 10.0), 0.0) == 1.0
    assert g.slowed_ticks == 0


def test_a_non_finite_reference_does_not_change_the_joint_bound():
    g = TempoGovernor(ON, V, DT)
    assert g.update(np.full(7, np.nan), np.zeros(3), None) == 1.0


@pytest.mark.parametrize('field, value', [
    ('velocity_share', 0.0), ('velocity_share', 1.5), ('min_tempo', 0.0),
    ('acceleration_share', 0.0), ('acceleration_share', 1.2),
    ('near_speed', -1.0), ('far_distance', 0.05), ('far_speed', 0.01),
    ('lookahead', 2.0), ('enabled', 'yes'), ('fall_rate', 0.0)])
def test_a_bad_tempo_config_names_its_field(field, value):
    with pytest.raises(ConfigError, match=f'tempo.{field}'):
        TempoConfig(**{field: value})
