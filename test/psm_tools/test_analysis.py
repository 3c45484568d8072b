"""Run metrics against hand-computed values on synthetic time series."""

import numpy as np
import pytest

from psm_tools import analysis as an


def _log(t, ee, hands=None, edge_act=None, edge_phase=None, changes=()):
    n = len(t)
    hands = hands or {'left': np.tile([0.6, -0.2, 0.4], (n, 1)),
                      'right': np.tile([0.6, 0.2, 0.4], (n, 1))}
    edge_act = np.zeros((n, 1)) if edge_act is None else edge_act
    edge_phase = np.zeros((n, 1)) if edge_phase is None else edge_phase
    return an.RunLog(t=t, q_cmd=np.zeros((n, 7)) - 1.0, ee=ee, hands=hands,
                     edge_names=['holding->offer_left'], edge_act=edge_act,
                     edge_phase=edge_phase, state_names=['holding'],
                     state_act=np.ones((n, 1)), cue_changes=list(changes))


def test_outcome_and_handover_time_from_events():
    """The last transfer decides; the holder at the end overrides."""
    events = [(3.0, 'grasped'), (12.5, 'handed_over:left')]
    assert an.outcome_from_events(events) == 'left'
    assert an.handover_time(events) == 12.5
    assert an.outcome_from_events([(3.0, 'grasped'), (9.0, 'dropped')]) == 'dropped'
    assert an.outcome_from_events([(3.0, 'grasped')]) == 'none'
    assert an.outcome_from_events(events, final_holder='gripper') == 'none'
    assert an.handover_time([(3.0, 'grasped')]) is None


def test_reversal_counts_only_episodes_that_went_back():
    """A reach that completes is no reversal; one that falls back to phase 0 is."""
    up = np.linspace(0, 1, 50)
    act = np.concatenate([np.sin(np.pi * up), np.sin(np.pi * up)])[:, None]
    phase = np.concatenate([up, np.concatenate([up[:25], up[:25][::-1]])])[:, None]
    act[-1] = 0.0
    assert an.count_reversals(act, phase, [0]) == 1
    assert an.count_reversals(act[:50], phase[:50], [0]) == 0


def test_limit_ratios_of_a_known_ramp():
    """A constant joint-1 velocity of 1 rad/s is 1/2.175 of its limit; no acceleration."""
    dt = 0.004
    q = np.zeros((100, 7)) - 1.0
    q[:, 0] = np.arange(100) * dt * 1.0
    r = an.limit_ratios(q, dt)
    assert r['velocity'] == pytest.approx(1.0 / 2.175, rel=1e-9)
    assert r['acceleration'] == pytest.approx(0.0, abs=1e-6)
    assert r['jerk'] == pytest.approx(0.0, abs=1e-3)


def test_min_position_margin():
    """Joint 4 at -0.1 rad is 0.0302 rad from its upper limit -0.0698."""
    q = np.array([[0.0, 0.0, 0.0, -0.1, 0.0, 1.0, 0.0]])
    assert an.min_position_margin(q) == pytest.approx(-0.0698 + 0.1, abs=1e-9)


def test_reaction_latency_towards_the_new_hand():
    """The end effector starts moving towards the right hand 0.6 s after the cue."""
    t = np.arange(0, 4, 0.004)
    ee = np.tile([0.5, 0.0, 0.3], (len(t), 1))
    moving = t > 1.6
    ee[moving, 1] = 0.2 * (t[moving] - 1.6)
    log = _log(t, ee, changes=[an.CueChange(1.0, 'right')])
    latency = an.reaction_latency(log, log.cue_changes[0])
    assert latency == pytest.approx(0.6, abs=0.07)
    assert an.reaction_latency(log, an.CueChange(1.0, 'left')) is None


def test_travel_towards_person_after_turn_away():
    """After an 'away' cue the arm went 5 cm further forward before withdrawing."""
    t = np.arange(0, 3, 0.004)
    x = 0.5 + 0.05 * np.sin(np.pi * np.clip(t - 1.0, 0, 1))
    ee = np.stack([x, np.zeros_like(t), np.full_like(t, 0.3)], axis=1)
    log = _log(t, ee)
    assert an.travel_towards(log, an.CueChange(1.0, 'away')) == pytest.approx(0.05, abs=1e-3)
    # counted only while the person is away: they came back at 1.25 s (sin(pi / 4) of the 5 cm)
    assert an.travel_towards(log, an.CueChange(1.0, 'away'), until=1.25) == pytest.approx(
        0.05 * np.sin(np.pi / 4), abs=1e-3)


def test_path_length_and_jerk_integral():
    """A straight 30 cm path; a pure ramp has no jerk."""
    ee = np.stack([np.linspace(0, 0.3, 31), np.zeros(31), np.zeros(31)], axis=1)
    assert an.path_length(ee) == pytest.approx(0.3)
    q = np.outer(np.arange(50) * 0.004, np.ones(7))
    assert an.jerk_integral(q, 0.004) == pytest.approx(0.0, abs=1e-9)


def test_cue_changes_from_intents():
    """Left out, then right instead, then the person turns away."""
    times = np.arange(10.0)
    left = np.array([0, 1, 1, 0, 0, 0, 0, 0, 0, 0], dtype=float)
    right = np.array([0, 0, 0, 1, 1, 1, 1, 1, 0, 0], dtype=float)
    ready = np.array([1, 1, 1, 1, 1, 1, 0, 0, 0, 0], dtype=float)
    kinds = [(c.t, c.kind) for c in an.cue_changes(times, left, right, ready)]
    assert kinds == [(1.0, 'left'), (3.0, 'right'), (6.0, 'away')]


def test_both_hands_out_together_is_the_first_offer():
    """Both hands out in the same instant: a 'both' change, from which the handover is timed."""
    times = np.arange(0.0, 3.0, 0.1)
    both = (times >= 1.0).astype(float)
    changes = an.cue_changes(times, both, both, np.ones_like(times))
    assert [(round(c.t, 1), c.kind) for c in changes] == [(1.0, 'both')]
    assert an.handover_duration([(2.5, 'handed_over:right')], changes) == pytest.approx(1.5)
    one_first = an.cue_changes(times, both, (times >= 1.5).astype(float), np.ones_like(times))
    assert [c.kind for c in one_first] == ['left']  # the second hand changes nothing


def test_cue_change_through_both_hands_out():
    """Switching hands through a moment with both out still counts as one change to the right."""
    times = np.arange(6.0)
    left = np.array([0, 1, 1, 0, 0, 0], dtype=float)
    right = np.array([0, 0, 1, 1, 1, 0], dtype=float)
    ready = np.ones(6)
    kinds = [(c.t, c.kind) for c in an.cue_changes(times, left, right, ready)]
    assert kinds == [(1.0, 'left'), (3.0, 'right')]


def test_handover_duration_from_the_first_offer():
    changes = [an.CueChange(7.2, 'left'), an.CueChange(8.0, 'away'), an.CueChange(9.5, 'right')]
    events = [(0.0, 'reset'), (1.6, 'grasped'), (11.0, 'handed_over:right')]
    assert an.handover_duration(events, changes) == pytest.approx(3.8)
    assert an.handover_duration(events[:2], changes) is None            # no transfer
    assert an.handover_duration(events, [an.CueChange(8.0, 'away')]) is None   # no offer
    assert an.handover_duration(events, [an.CueChange(12.0, 'left')]) is None  # offer after


def test_divergence_latency_against_the_counterfactual():
    t = np.arange(0.0, 3.0, 0.004)
    ee = np.zeros((t.size, 3))
    ee[:, 0] = 0.4 + 0.1 * t                      # both runs reach forward
    hands = {'left': np.tile([1.0, -0.2, 0.4], (t.size, 1)),
             'right': np.tile([1.0, 0.2, 0.4], (t.size, 1))}
    cf = an.RunLog(t=t, q_cmd=np.zeros((t.size, 7)), ee=ee.copy(), hands=hands, edge_names=[],
                   edge_act=np.zeros((t.size, 0)), edge_phase=np.zeros((t.size, 0)),
                   state_names=[], state_act=np.zeros((t.size, 0)))
    actual = an.RunLog(**{**cf.__dict__, 'ee': ee.copy()})
    # after the away cue at 1.0 s the actual run brakes from 1.2 s on (1 m/s^2 relative to the
    # counterfactual): the relative velocity reaches 0.05 m/s at 1.25 s, seen through a 20 ms
    # backward difference at about 1.26 s
    late = t > 1.2
    actual.ee[late, 0] -= 0.5 * (t[late] - 1.2) ** 2
    lat = an.divergence_latency(actual, cf, an.CueChange(1.0, 'away'))
    assert lat == pytest.approx(0.26, abs=0.005)
    # moving the other way (further towards the person) never counts
    actual.ee[late, 0] = ee[late, 0] + 0.5 * (t[late] - 1.2) ** 2
    assert an.divergence_latency(actual, cf, an.CueChange(1.0, 'away')) is None


def _min_jerk(amplitude: float, duration: float, dt: float = 0.004) -> np.ndarray:
    tau = np.arange(0.0, duration + 1e-9, dt) / duration
    return amplitude * tau ** 3 * (10 - 15 * tau + 6 * tau * tau)


def test_log_dimensionless_jerk_is_independent_of_amplitude_and_time():
    for amplitude, duration in ((0.3, 1.0), (0.05, 0.4), (1.0, 2.5)):
        x = _min_jerk(amplitude, duration)
        speed = np.abs(np.gradient(x, 0.004))
        ldlj = an.log_dimensionless_jerk(speed, 0.004)
        assert ldlj == pytest.approx(an.MIN_JERK_LDLJ, abs=0.05)
    # a reach with a stop in the middle is less smooth
    x = np.concatenate([_min_jerk(0.15, 0.5), 0.15 + _min_jerk(0.15, 0.5)[1:]])
    assert an.log_dimensionless_jerk(np.abs(np.gradient(x, 0.004)), 0.004) < \
        an.MIN_JERK_LDLJ - 1.0


def test_cap_shares_count_moving_ticks_at_the_caps():
    dt = 0.004
    q = np.zeros((400, 7))
    q[100:, 0] = 0.5 * an.A_MAX[0] * (np.arange(300) * dt) ** 2  # full-limit acceleration
    q[250:, 0] = q[249, 0]                                           # then a stop
    shares = an.cap_shares(q, dt)
    moving = shares['moving_ticks']
    assert 140 <= moving <= 150
    assert shares['acceleration'] > 0.95
    still = an.cap_shares(np.zeros((50, 7)), dt)
    assert still == {'moving_ticks': 0, 'acceleration': 0.0, 'velocity': 0.0}


def test_the_approach_splits_the_time_from_the_first_offer_to_the_transfer():
    t = np.arange(0.0, 4.0, 0.004)
    x = np.stack([0.1 * t, np.zeros_like(t), np.zeros_like(t)], axis=1)   # 0.1 m/s along x
    hand = np.tile([0.35, 0.0, 0.0], (t.size, 1))
    log = _log(t, x, hands={'left': hand, 'right': hand + [0.0, 5.0, 0.0]},
               changes=[an.CueChange(1.0, 'left')])
    log.events = [(3.5, 'handed_over:left')]
    phases = an.approach_phases(log, 'left')
    assert tuple(phases) == an.APPROACH_KEYS
    # within 10 cm at x = 0.25 (t = 2.5), within 6 cm at x = 0.29 (t = 2.9), transfer at 3.5
    assert phases['offer_to_arrival_s'] == pytest.approx(1.5, abs=0.005)
    assert phases['arrival_to_contact_s'] == pytest.approx(0.4, abs=0.005)
    assert phases['contact_to_transfer_s'] == pytest.approx(0.6, abs=0.005)
    assert sum(phases.values()) == pytest.approx(
        an.handover_duration(log.events, log.cue_changes), abs=1e-9)
    # not reached: the parts after the last mark are None
    log.events = []
    assert an.approach_phases(log, 'left')['contact_to_transfer_s'] is None
    assert an.approach_phases(log, 'right') == {
        'offer_to_arrival_s': None, 'arrival_to_contact_s': None, 'contact_to_transfer_s': None}
    assert all(v is None for v in an.approach_phases(log, 'none').values())
    log.cue_changes = []
    assert all(v is None for v in an.approach_phases(log, 'left').values())


def test_arrival_speed_when_the_tcp_first_comes_near_the_hand():
    t = np.arange(0.0, 2.0, 0.004)
    x = np.stack([0.2 * t, np.zeros_like(t), np.zeros_like(t)], axis=1)   # 0.2 m/s along x
    hand = np.tile([0.35, 0.0, 0.0], (t.size, 1))
    log = _log(t, x, hands={'left': hand, 'right': hand + [0.0, 5.0, 0.0]})
    assert an.arrival_speed(log, 'left') == pytest.approx(0.2, rel=1e-6)
    assert an.arrival_speed(log, 'right') is None
    assert an.arrival_speed(log, 'none') is None
    assert an.peak_speed_near(log) == pytest.approx(0.2, rel=1e-6)


def test_arrival_speed_relative_to_a_moving_hand():
    """A TCP that follows a hand sideways arrives as fast as it closes in on it, not faster."""
    t = np.arange(0.0, 2.0, 0.004)
    zero = np.zeros_like(t)
    x = np.stack([0.2 * t, 0.06 * t, zero], axis=1)    # closes at 0.2 m/s, follows at 0.06
    hand = np.stack([np.full_like(t, 0.35), 0.06 * t, zero], axis=1)
    log = _log(t, x, hands={'left': hand, 'right': hand + [0.0, 5.0, 0.0]})
    assert an.arrival_speed(log, 'left') == pytest.approx(np.hypot(0.2, 0.06), rel=1e-6)
    assert an.arrival_speed(log, 'left', relative=True) == pytest.approx(0.2, rel=1e-6)
    assert an.arrival_speed(log, 'right', relative=True) is None
    # a recorded hand: frames at 30 Hz, held between them, moving sideways at 0.3 m/s with the
    # TCP, which closes in at 0.05 m/s (a 20 ms difference sees a standing hand or a 1 cm jump)
    t = np.arange(0.0, 6.0, 0.004)
    zero = np.zeros_like(t)
    x = np.stack([0.05 * t, 0.3 * t, zero], axis=1)
    held = np.stack([np.full_like(t, 0.35), 0.3 * np.floor(t * 30) / 30, zero], axis=1)
    log = _log(t, x, hands={'left': held, 'right': held + [0.0, 5.0, 0.0]})
    assert an.arrival_speed(log, 'left', relative=True) == pytest.approx(0.05, abs=0.01)
