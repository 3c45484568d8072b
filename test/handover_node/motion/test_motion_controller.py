"""The controller core: construction, start, limits on random streams, offers, gripper, hold."""

import dataclasses

import numpy as np
import pytest

from handover_node.motion.controller import HandoverController
from handover_node.robot import Q_HOME
from handover_node.motion.limits import JointLimits
from handover_node.motion.config import MotionConfig
from handover_node.motion.library import MotionLibrary
from motion_script import HANDOVER_STATES, HANDOVER_TRANSITIONS, handover_sweep

DT = 1.0 / 250.0


@pytest.fixture(scope='module')
def config():
    return MotionConfig.from_yaml()


@pytest.fixture(scope='module')
def library(config):
    return MotionLibrary.learn(config)


def make(config, library):
    c = HandoverController(config, HANDOVER_STATES, HANDOVER_TRANSITIONS, library)
    c.reset(Q_HOME)
    return c


def in_state(name):
    """Return Λ (n, n) with all of it on the state ``name``."""
    lam = np.zeros((len(HANDOVER_STATES), len(HANDOVER_STATES)))
    k = HANDOVER_STATES.index(name)
    lam[k, k] = 1.0
    return lam


def closed_in_holding(c):
    """Reset ``c`` at home with its gripper closed; return Λ of the state ``holding``."""
    c.reset(Q_HOME, gripper=0.0)
    return in_state('holding')


def check_limits(qs: np.ndarray, q0: np.ndarray, lim: JointLimits) -> None:
    assert np.all(np.isfinite(qs))
    full = np.vstack([q0, q0, qs])
    v = np.diff(full, axis=0) / DT
    a = np.diff(v, axis=0) / DT
    j = np.diff(a, axis=0) / DT
    tol = 1e-6
    assert np.all(qs >= lim.q_min - tol) and np.all(qs <= lim.q_max + tol)
    assert np.all(np.abs(v) <= lim.v_max * (1 + tol)), np.abs(v).max(axis=0)
    assert np.all(np.abs(a) <= lim.a_max * (1 + tol)), np.abs(a).max(axis=0)
    assert np.all(np.abs(j) <= lim.j_max * (1 + tol)), np.abs(j).max(axis=0)


def test_construction_errors(config, library):
    with pytest.raises(ValueError, match="'nowhere'"):
        HandoverController(config, HANDOVER_STATES + ['nowhere'], HANDOVER_TRANSITIONS, library)
    with pytest.raises(ValueError, match="no ProMP for transition 'home->holding'"):
        HandoverController(config, HANDOVER_STATES, HANDOVER_TRANSITIONS + [('home', 'holding')],
                           library)
    c = make(config, library)
    with pytest.raises(ValueError, match='activations'):
        c.tick(np.zeros((4, 4)), np.zeros((5, 5)))
    with pytest.raises(ValueError, match='left hand'):
        c.set_hand_positions(left=[np.nan, 0, 0])


def test_starts_from_measured_state(config, library):
    c = HandoverController(config, HANDOVER_STATES, HANDOVER_TRANSITIONS, library)
    q0 = Q_HOME + np.array([0.3, -0.2, 0.1, 0.2, -0.1, 0.3, 0.2])
    c.reset(q0)
    lam = np.zeros((5, 5))
    lam[2, 2] = 1.0  # holding: a goal far away
    out = c.tick(lam, np.zeros((5, 5)))
    lim = c.filter.limits
    assert np.all(np.abs(out.q_cmd - q0) <= lim.a_max * DT * DT + 1e-12)


@pytest.mark.parametrize('seed', range(3))
def test_random_streams_never_exceed_limits(config, library, seed):
    rng = np.random.default_rng(seed)
    c = make(config, library)
    mask = np.eye(5, dtype=bool)
    for s, t in HANDOVER_TRANSITIONS:
        mask[HANDOVER_STATES.index(t), HANDOVER_STATES.index(s)] = True
    lam = np.where(mask, rng.random((5, 5)), 0.0)
    phi = np.where(mask, rng.random((5, 5)), 0.0)
    qs = []
    for k in range(1000):
        r = rng.random()
        if r < 0.03:    # jumps of Λ and Φ
            lam = np.where(mask & (rng.random((5, 5)) < 0.4), rng.random((5, 5)) * 1.2, 0.0)
            phi = np.where(mask, rng.random((5, 5)), 0.0)
        elif r < 0.04:  # NaN gap
            lam = lam.copy()
            lam[rng.integers(5), rng.integers(5)] = np.nan
        elif r < 0.06:
            lam = np.where(np.isfinite(lam), lam, 0.5)
        phi = np.clip(phi + np.where(mask, rng.normal(0, 0.01, (5, 5)), 0.0), 0.0, 1.0)
        if k % 50 == 0:  # hands jump around, sometimes out of reach or unseen
            c.set_hand_positions(left=rng.uniform([0.3, -0.6, 0.0], [1.3, 0.3, 0.9]),
                                 right=None if rng.random() < 0.3 else
                                 rng.uniform([0.3, -0.3, 0.0], [1.3, 0.6, 0.9]))
        dphi = None if rng.random() < 0.5 else rng.normal(0, 2.0, (5, 5))
        out = c.hold() if k % 300 < 20 else c.tick(lam, phi, dphi)
        assert 0.0 <= out.gripper <= 0.04
        qs.append(out.q_cmd)
    check_limits(np.array(qs), Q_HOME, c.filter.limits)
    assert c.rejected > 0


def run_sweep(c, hand_fn, side='left'):
    log = []
    for t, lam, phi, dphi in handover_sweep(side=side):
        left, right = hand_fn(t)
        c.set_hand_positions(left=left, right=right)
        out = c.tick(lam, phi, dphi)
        log.append((t, out))
    return log


def at(log, t):
    return min(log, key=lambda e: abs(e[0] - t))[1]


def test_offer_follows_moving_hand(config, library):
    c = make(config, library)

    def hand(t):  # moves during the reach and the offer, still for the last 0.6 s
        u = min(max((t - 5.0) / 4.4, 0.0), 1.0)
        return np.array([0.55, -0.28, 0.36]) + u * np.array([0.12, 0.16, 0.08]), None

    log = run_sweep(c, hand)
    end = at(log, 9.99)   # end of the offer_left state (release starts at t = 10)
    tcp = c.kin.fk(end.q_cmd)[0]
    target = hand(9.99)[0] + [0.0, 0.0, 0.05]
    assert np.linalg.norm(tcp - target) < 0.01
    assert np.linalg.norm(target - [0.60, -0.20, 0.45]) > 0.05  # not the default offer pose
    assert c.hand_status['left'] == 'converged'
    check_limits(np.array([o.q_cmd for _, o in log]), Q_HOME, c.filter.limits)
    assert np.max(np.abs(log[-1][1].q_cmd - Q_HOME)) < 0.01  # back home


def test_gripper_grasps_and_releases(config, library):
    c = make(config, library)
    log = run_sweep(c, lambda t: (None, None), side='right')
    g = {t: at(log, t).gripper for t in (0.4, 2.9, 3.1, 4.0, 5.2, 8.0, 9.9, 10.05, 11.0, 11.9)}
    assert g[0.4] == pytest.approx(0.04) and g[2.9] == pytest.approx(0.04)
    assert 0.0 < g[3.1] < 0.04                     # closing early in the grasp transition
    assert g[4.0] < 1e-9 and g[5.2] < 1e-9 and g[8.0] < 1e-9 and g[9.9] < 1e-9
    assert g[10.05] > 0.0                          # opening at the start of the release
    assert g[11.0] == pytest.approx(0.04, abs=5e-4) and g[11.9] == pytest.approx(0.04, abs=5e-4)
    # no hand seen: the default offer pose (right hand of a person at x = 1.1)
    tcp = c.kin.fk(at(log, 9.99).q_cmd)[0]
    assert np.linalg.norm(tcp - [0.60, 0.20, 0.45]) < 0.01
    # at the object with the gripper down, at the end of the reach
    tcp = c.kin.fk(at(log, 2.99).q_cmd)[0]
    assert np.linalg.norm(tcp - [0.50, 0.0, 0.025]) < 0.01


def test_the_gripper_keeps_pace_with_the_clock_after_missed_ticks(config, library):
    """A tick after missed ones opens the gripper by its rate times the time that passed."""
    n = len(HANDOVER_STATES)
    lam = in_state('home')  # the gripper open
    steps = []
    for elapsed in (None, 0.02, 5.0):
        c = make(config, library)
        c.reset(Q_HOME, gripper=0.0)
        steps.append(c.tick(lam, np.zeros((n, n)), elapsed=elapsed).gripper)
    rate = config.gripper.rate
    assert steps[0] == pytest.approx(rate * c.dt)
    assert steps[1] == pytest.approx(rate * 0.02)  # five periods: five steps' worth
    assert steps[2] == pytest.approx(rate * 0.1)  # a stall is not made up at once


def test_unreachable_hand_goes_to_nearest_pose(config, library):
    c = make(config, library)
    far = np.array([1.4, -0.3, 0.4])
    log = run_sweep(c, lambda t: (far, None))
    assert c.hand_status['left'] == 'unreachable'
    tcp = c.kin.fk(at(log, 9.99).q_cmd)[0]
    goal = c.kin.fk(c.offer_joints['left'])[0]
    assert np.linalg.norm(tcp - goal) < 0.01
    assert np.linalg.norm(tcp - far) < np.linalg.norm(np.array([0.6, -0.2, 0.45]) - far) - 0.1


def test_hold_and_invalid_input(config, library):
    c = make(config, library)
    lam = np.zeros((5, 5))
    lam[2, 2] = 1.0
    for _ in range(100):
        out = c.tick(lam, np.zeros((5, 5)))
        assert not out.held
    assert np.max(np.abs(out.dq_cmd)) > 0.05
    bad_phi = np.zeros((5, 5))
    bad_phi[1, 0] = np.nan
    out = c.tick(lam, bad_phi)                       # a NaN phase alone: held too
    assert out.held and c.rejected == 1 and not out.components
    c.rejected = 0
    bad = lam.copy()
    bad[0, 0] = np.nan
    out = c.tick(bad, np.zeros((5, 5)))
    assert out.held and c.rejected == 1 and not out.components
    for _ in range(250):
        out = c.hold()
    assert np.max(np.abs(out.dq_cmd)) < 1e-9 and np.max(np.abs(out.ddq_cmd)) < 1e-9
    for mixed in (out.mixed_mean, out.mixed_velocity):   # no target while held: NaN joints
        assert mixed.shape == (7,) and np.all(np.isnan(mixed))
    out = c.tick(np.zeros((5, 5)), np.zeros((5, 5)))  # no activation at all: hold
    assert out.held and c.rejected == 2
    negative = np.zeros((5, 5))
    negative[0, 0], negative[1, 1] = -1.0, -1e-5     # no positive activation either
    _, j, i = c._edges[0]
    negative[j, i] = -1e-5
    out = c.tick(negative, np.zeros((5, 5)))
    assert out.held and c.rejected == 3 and np.all(np.isfinite(out.q_cmd))


def test_min_weight_skip_changes_commands_negligibly():
    """Leaving out components under mixer.min_weight moves the command by far under 1e-5 rad.

    Fed with the real PSM's Λ/Φ of a hand switch, a controller that mixes every component and one
    that skips those below 1e-4 of ΣΛ command the same joints to within 1e-5 rad.
    """
    from handover_node.decision.config import default_handover_file, load_handover_config
    from handover_node.decision.handover_psm import HandoverPSM
    from sim_bridge.scenario import load_scenario
    from sim_bridge.person import person_poses

    from conftest import REPO
    scenario = load_scenario(REPO / 'config' / 'scenarios' / 'switch_left_to_right.yaml')
    runner = HandoverPSM(load_handover_config(default_handover_file()))
    cfg = MotionConfig.from_yaml()
    lib = MotionLibrary.learn(cfg)
    every = dataclasses.replace(cfg, mixer=dataclasses.replace(cfg.mixer, min_weight=0.0))
    ctl_all = HandoverController(every, runner.states, runner.transitions, library=lib)
    ctl_skip = HandoverController(cfg, runner.states, runner.transitions, library=lib)
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    ctl_all.reset(q0)
    ctl_skip.reset(q0)
    worst = 0.0
    for k in range(int(12.0 / 0.004)):
        t = k * 0.004
        torso, quat, left, right = person_poses(scenario, t)
        for which, pos in (('torso', torso), ('left_hand', left), ('right_hand', right)):
            runner.update_pose(which, pos, quat, t, 'panda_link0')
        ctl_all.set_hand_positions(left, right)
        ctl_skip.set_hand_positions(left, right)
        out = runner.tick(t, 0.004)
        a = ctl_all.tick(out.activations, out.phases, out.phase_velocities)
        b = ctl_skip.tick(out.activations, out.phases, out.phase_velocities)
        worst = max(worst, float(np.max(np.abs(a.q_cmd - b.q_cmd))))
    assert worst < 1e-5, worst


def test_offer_goal_holds_while_the_hand_is_not_offered(config, library):
    """A hand pulled back (extension cue low) or a person turned away: the goal stays put."""
    c = make(config, library)
    offered = np.array([0.58, -0.22, 0.38])
    moved = offered + np.array([-0.15, 0.25, -0.2])   # e.g. swept aside by a turning torso

    def ticks(n, hand, cues):
        c.set_cues(cues)
        for t, lam, phi, dphi in list(handover_sweep())[:n]:
            c.set_hand_positions(left=hand)
            c.tick(lam, phi, dphi)
        return c.offer_joints['left']

    q_offered = ticks(60, offered, {'readiness': 1.0, 'extension_left': 1.0,
                                    'extension_right': 0.0})
    assert c.hand_status['left'] == 'converged'
    # turning away (readiness falls below its peak), then the hand pulled back: the goal holds
    for cues in ({'readiness': 0.5, 'extension_left': 1.0, 'extension_right': 0.0},
                 {'readiness': 1.0, 'extension_left': 0.2, 'extension_right': 0.0}):
        q_held = ticks(60, moved, cues)
        np.testing.assert_array_equal(q_held, q_offered)
    # offered again by a person standing far or at an angle (readiness steady at 0.8): the goal
    # follows the hand to its new place, at most hand.max_speed
    q_step = ticks(25, moved, {'readiness': 0.8, 'extension_left': 1.0, 'extension_right': 0.0})
    moved_by = np.linalg.norm(c.kin.fk(q_step)[0] - c.kin.fk(q_offered)[0])
    # (the first solve after the hold may cover one solve interval of motion)
    assert 0.005 < moved_by <= (config.hand.max_speed * (25 / 250 + config.hand.min_interval)
                                + 0.005)
    q_follow = ticks(800, moved, {'readiness': 0.8, 'extension_left': 1.0,
                                  'extension_right': 0.0})
    assert np.max(np.abs(q_follow - q_offered)) > 0.1
    tcp = c.kin.fk(q_follow)[0]
    assert np.linalg.norm(tcp - (moved + [0.0, 0.0, config.hand.tcp_offset])) < 0.01
    with pytest.raises(ValueError, match='finite'):
        c.set_cues({'readiness': float('nan'), 'extension_left': 1.0})
    c.set_cues({'unrelated': 1.0})  # names it does not use are ignored


def _release_run(c, hand, taken_at=np.inf):
    """Run the sweep with an object (5 cm) between the fingers from the grasp on.

    ``hand``: the perceived left hand, None, or a function of time returning either;
    ``taken_at``: the time the hand takes the object (the fingers then follow their command).
    Return (t, release_refused, gripper command) per tick.
    """
    rows, cmd = [], c.config.gripper.open
    for t, lam, phi, dphi in handover_sweep(side='left'):
        c.set_hand_positions(left=hand(t) if callable(hand) else hand, right=None)
        c.set_measured_gripper(max(cmd, 0.025) if 4.0 < t < taken_at else cmd)
        out = c.tick(lam, phi, dphi)
        cmd = out.gripper
        rows.append((t, c.release_refused, out.gripper))
    return rows


def test_release_interlock_refuses_without_a_hand_and_says_so(config, library):
    """No hand at the gripper: the release may not open it, and release_refused tells it."""
    c = make(config, library)
    rows = _release_run(c, None)
    assert not any(r for t, r, _ in rows if t < 10.0)     # no release asked before t = 10
    assert any(r for t, r, _ in rows if 10.0 < t < 10.5)
    assert max(g for t, _, g in rows if t > 10.0) < 1e-9  # kept closed: the object stays
    assert c.holding_object and c.release_blocked > 0
    c.hold()
    assert not c.release_refused                          # a hold asks for no release


def test_release_interlock_lets_a_hand_at_the_gripper_take_it(config, library):
    """The hand where the gripper offers: never refused, the gripper opens."""
    c = make(config, library)
    rows = _release_run(c, np.array([0.60, -0.20, 0.40]))
    assert not any(r for _, r, _ in rows)
    assert max(g for t, _, g in rows if t > 10.0) == pytest.approx(0.04, abs=5e-4)


def test_an_opening_gripper_left_behind_is_not_a_refused_release(config, library):
    """A hand that took the object and was then lost is not a refused release.

    The gripper began to open and the hand took the object; the interlock then holds the
    gripper where it is, but with nothing between the fingers.
    """
    c = make(config, library)
    at_tcp = np.array([0.60, -0.20, 0.40])
    rows = _release_run(c, lambda t: at_tcp if t < 10.3 else None, taken_at=10.3)
    assert 0.0 < max(g for t, _, g in rows if t > 10.0) < 0.04
    assert not any(r for _, r, _ in rows)


def test_a_hand_leaving_a_half_open_gripper_with_the_object_is_refused(config, library):
    """The gripper began to open, the hand left before taking the object: refused."""
    c = make(config, library)
    at_tcp = np.array([0.60, -0.20, 0.40])
    rows = _release_run(c, lambda t: at_tcp if t < 10.3 else None)
    assert any(r for t, r, _ in rows if 10.3 < t < 10.6)
    assert 0.0 < max(g for t, _, g in rows if t > 10.0) < 0.025  # held, the object inside


def test_a_tick_or_hold_accepts_only_the_command_period(config, library):
    """``dt`` given to tick or hold must be the command period (to 1e-6 of it)."""
    c = make(config, library)
    n = len(HANDOVER_STATES)
    lam = np.zeros((n, n))
    lam[0, 0] = 1.0
    for dt in (c.dt, c.dt * (1.0 + 1e-7), c.dt * (1.0 - 1e-7)):   # within 1e-6 of it
        c.tick(lam, np.zeros((n, n)), dt=dt)
        c.hold(dt=dt)
    for dt in (2.0 * c.dt, c.dt * (1.0 + 1e-5)):
        with pytest.raises(ValueError, match='command period'):
            c.tick(lam, np.zeros((n, n)), dt=dt)
        with pytest.raises(ValueError, match='command period'):
            c.hold(dt=dt)


def test_a_release_radius_of_zero_turns_the_interlock_off(config, library):
    """With release_radius 0 the gripper opens at the release although no hand is there."""
    off = dataclasses.replace(config, gripper=dataclasses.replace(config.gripper,
                                                                  release_radius=0.0))
    c = make(off, library)
    rows = _release_run(c, None)
    assert c.release_blocked == 0 and not any(r for _, r, _ in rows)
    assert max(g for t, _, g in rows if t > 10.0) > 0.03


def test_fingers_that_follow_their_command_hold_no_object(config, library):
    """Only fingers held more than grasp_detect wider than a closing command hold the object."""
    c = make(config, library)
    n = len(HANDOVER_STATES)
    lam = in_state('holding')
    for _ in range(150):                     # the gripper closes (0.4 s at its rate)
        c.tick(lam, np.zeros((n, n)))
    detect = config.gripper.grasp_detect
    for extra, holding in ((0.0, False), (0.5 * detect, False), (detect, False),
                           (2.0 * detect, True)):
        c.set_measured_gripper(c.tick(lam, np.zeros((n, n))).gripper + extra)
        c.tick(lam, np.zeros((n, n)))
        assert c.holding_object == holding, extra


def test_fingers_pushed_apart_while_the_gripper_opens_or_is_open_are_no_grasp(config, library):
    """An opening or open gripper grasps nothing: the hand carrying the object away pushes it."""
    c = make(config, library)
    n = len(HANDOVER_STATES)
    lam = in_state('home')                   # the gripper open
    push = 2.0 * config.gripper.grasp_detect
    for _ in range(3):
        c.set_measured_gripper(c.tick(lam, np.zeros((n, n))).gripper + push)
        assert not c.holding_object
    c.reset(Q_HOME, gripper=0.01)            # opening from 0.01 m
    c.set_measured_gripper(0.01)
    for _ in range(20):
        out = c.tick(lam, np.zeros((n, n)))
        c.set_measured_gripper(out.gripper + push)
        assert not c.holding_object, out.gripper


OFFER_CUES = {'readiness': 1.0, 'extension_left': 1.0, 'extension_right': 0.0}
NO_HAND_CUES = {'readiness': 1.0, 'extension_left': 0.0, 'extension_right': 0.0}


def _default_point(c):
    """Return the hand position the default left offer pose is for."""
    return c.kin.fk(c.offer_joints['left'])[0] - [0.0, 0.0, c.config.hand.tcp_offset]


def _offer_run(c, hand_out_at, hand, until):
    """Run the left-offer sweep, the left hand out from ``hand_out_at``; return goals by t."""
    goals = {}
    for t, lam, phi, dphi in handover_sweep(side='left'):
        if t > until:
            break
        out = t >= hand_out_at
        c.set_cues(OFFER_CUES if out else NO_HAND_CUES)
        c.set_hand_positions(left=hand if out else None, right=None)
        c.tick(lam, phi, dphi)
        goals[round(t, 3)] = c.offer_joints['left']
    return goals


def test_a_robot_half_way_to_the_offer_leads_and_its_offer_waits_for_the_hand(config, library):
    """A hand offered once the arm is past lead_progress of its reach: the offer goal holds."""
    c = make(config, library)
    default_q = c.offer_joints['left']
    hand = _default_point(c) + np.array([0.0, 0.08, -0.05])   # within lead_radius
    goals = _offer_run(c, 8.0, hand, 9.9)      # the reach is ~0.8 of the way at 8 s
    for t in (8.0, 8.5, 9.0, 9.9):
        np.testing.assert_array_equal(goals[t], default_q)


def test_a_robot_that_had_not_gone_far_follows_the_hand(config, library):
    """A hand offered while the arm still holds the object near: the offer goal goes to it."""
    c = make(config, library)
    default_q = c.offer_joints['left']
    hand = _default_point(c) + np.array([0.0, 0.08, -0.05])
    goals = _offer_run(c, 5.2, hand, 9.9)
    tcp = c.kin.fk(goals[9.9])[0]
    assert np.max(np.abs(goals[9.9] - default_q)) > 0.02
    assert np.linalg.norm(tcp - hand - [0.0, 0.0, config.hand.tcp_offset]) < 0.01


def test_a_lead_ends_for_a_hand_further_than_lead_radius_or_after_lead_patience(config, library):
    """The robot leads only for a hand near its offer, and only for lead_patience."""
    c = make(config, library)
    far = _default_point(c) + np.array([0.0, 0.25, 0.0])     # beyond lead_radius 0.2 m
    default_q = c.offer_joints['left']
    goals = _offer_run(c, 8.0, far, 9.9)
    assert np.max(np.abs(goals[8.5] - default_q)) > 0.01
    short = dataclasses.replace(config, hand=dataclasses.replace(config.hand,
                                                                 lead_patience=0.5))
    c = make(short, library)
    near = _default_point(c) + np.array([0.0, 0.08, -0.05])
    goals = _offer_run(c, 8.0, near, 9.9)
    np.testing.assert_array_equal(goals[8.4], default_q)      # leads for 0.5 s ...
    assert np.max(np.abs(goals[9.9] - default_q)) > 0.02      # ... then follows the hand
    never = dataclasses.replace(config, hand=dataclasses.replace(config.hand,
                                                                 lead_patience=0.0))
    c = make(never, library)
    goals = _offer_run(c, 8.0, near, 8.5)
    assert np.max(np.abs(goals[8.5] - default_q)) > 0.01      # lead_patience 0: never leads


def _offer_points(config, library, tempo=None):
    """Run a left offer to a hand 0.2 m from the default; return hand, points and their steps.

    The points are the offer's handover point per tick, the steps the distances between them
    from the default point on. ``tempo`` (if given) is set as the governor's before every tick.
    """
    c = make(config, library)
    start = _default_point(c)
    hand = start + np.array([0.0, 0.2, -0.05])
    points = []
    for t, lam, phi, dphi in list(handover_sweep(side='left'))[:1400]:
        c.set_cues(OFFER_CUES)
        c.set_hand_positions(left=hand, right=None)
        if tempo is not None:
            c.tempo.tempo = tempo
        c.tick(lam, phi, dphi)
        points.append(c.kin.fk(c.offer_joints['left'])[0] - [0.0, 0.0, config.hand.tcp_offset])
    points = np.array(points)
    steps = np.linalg.norm(np.diff(np.vstack([start, points]), axis=0), axis=1)
    return hand, points, steps


def test_the_first_offer_goal_comes_from_the_default_pose_at_max_speed(config, library):
    """The first solves move the offer's handover point from the default at most max_speed."""
    hc = config.hand
    hand, points, steps = _offer_points(config, library)
    # IK converges to 1 mm; every solve moves the point by at most one interval at max_speed
    assert steps.max() <= hc.max_speed * max(hc.min_interval, DT) + 2e-3, steps.max()
    assert np.linalg.norm(points[-1] - hand) < 0.01


def test_the_offer_goal_follows_the_hand_at_max_speed_times_the_tempo(config, library):
    """A slowed phase slows the goal too: it moves at most tempo × max_speed (a time scaling)."""
    hc = config.hand
    hand, points, steps = _offer_points(config, library, tempo=0.25)
    full = hc.max_speed * max(hc.min_interval, DT)
    assert 0.2 * full < steps.max() <= 0.25 * full + 1e-3, (steps.max(), full)
    assert np.linalg.norm(points[-1] - hand) < 0.05


def _frames(c, positions, ticks):
    """Give ``positions(t)`` as 30 Hz frames, each again every tick; return the estimates."""
    out = []
    for k in range(ticks):
        c.set_hand_positions(left=positions(int(k * 30 / 250) / 30), right=None)
        c.hold()
        out.append(c._hand_velocity(c._hands['left']))
    return out


def test_the_hand_velocity_comes_from_its_perceived_positions_over_a_tenth_of_a_second(
        config, library):
    """A hand's velocity is its displacement per second over its newest frames 0.1 s apart.

    Frames come at 30 Hz, each given again every tick; a hand not seen to move for 0.1 s is at
    rest.
    """
    c = make(config, library)
    start, v = np.array([0.6, -0.2, 0.4]), np.array([-0.3, 0.1, 0.0])
    w = np.array([0.0, 0.2, 0.1])

    u = np.array([-0.2, -0.1, -0.05])   # every coordinate falls

    def moving(t):      # v for 0.6 s, w for 0.4 s, at rest for 2 s, then u
        return (start + v * min(t, 0.6) + w * min(max(t - 0.6, 0.0), 0.4)
                + u * max(t - 3.0, 0.0))

    est = _frames(c, moving, 875)
    assert est[0] is None                       # one position: no velocity yet
    np.testing.assert_allclose(np.array(est[50:150]), np.tile(v, (100, 1)), atol=0.02)
    # the newest tenth of a second: w from 0.14 s after the change on
    np.testing.assert_allclose(np.array(est[185:250]), np.tile(w, (65, 1)), atol=0.02)
    # at rest from 1 s: None from 0.1 s after the last change on, however long it lasts
    assert [k for k, e in enumerate(est[:750]) if k >= 285 and e is not None] == []
    # moving again after the rest (its first change at tick 759): a new track, u from its
    # second frame on (tick 767), not the mean since the rest began
    assert est[759] is None
    np.testing.assert_allclose(np.array(est[767:875]), np.tile(u, (108, 1)), atol=0.02)
    rng = np.random.default_rng(3)
    frames = {}

    def noisy(t):       # at rest, perceived with 1.5 cm noise
        return frames.setdefault(t, start + rng.normal(0.0, 0.015, 3))

    speeds = [np.linalg.norm(e) for e in _frames(c, noisy, 250)[50:]]
    # the noise of two positions over a tenth of a second: 0.015 √6 / 0.1 ≈ 0.37 m/s rms (an
    # exponential mean of the frame differences, v ← (v + Δp/Δt) / 2, would be 0.45 m/s)
    assert np.sqrt(np.mean(np.square(speeds))) < 0.41, np.sqrt(np.mean(np.square(speeds)))


def _solve_ticks(c, left, right, ticks):
    """Tick the holding state with hands at ``left(k)``, ``right(k)`` (None: not perceived)."""
    lam = in_state('holding')
    for k in range(ticks):
        c.set_cues({'readiness': 1.0, 'extension_left': 1.0, 'extension_right': 1.0})
        c.set_hand_positions(left=left(k), right=right(k))
        c.tick(lam, np.zeros_like(lam))


def test_a_hand_moved_by_less_than_min_move_keeps_its_goal_and_a_lost_one_goes_back(
        config, library):
    """A goal is solved again only for a hand moved more than min_move (5 mm), either way.

    A hand no longer perceived sends its goal back to the default offer pose.
    """
    c = make(config, library)
    default_q = c.offer_joints['left'].copy()
    p = _default_point(c) + [0.04, 0.03, 0.0]
    _solve_ticks(c, lambda k: p, lambda k: None, 100)
    goal = c._hands['left'].solved_at.copy()
    assert np.linalg.norm(goal - p) <= config.hand.min_move
    for nudge in ([-0.002, 0.0, 0.0], [0.0, -0.002, 0.0], [0.002, 0.002, 0.0]):
        _solve_ticks(c, lambda k: goal + nudge, lambda k: None, 20)
        np.testing.assert_array_equal(c._hands['left'].solved_at, goal)
    _solve_ticks(c, lambda k: None, lambda k: None, 2)
    assert c._hands['left'].solved_at is None
    np.testing.assert_allclose(c.offer_joints['left'], default_q, atol=1e-12)


def test_the_second_hand_is_followed_whatever_the_first_does(config, library):
    """The right goal follows its hand while the left one is lost, settled or not offered."""
    c = make(config, library)
    right0 = c.kin.fk(c.offer_joints['right'])[0] - [0.0, 0.0, config.hand.tcp_offset]
    left = _default_point(c) + [0.04, 0.0, 0.0]
    cues = {'readiness': 1.0, 'extension_left': 1.0, 'extension_right': 1.0}
    lam = in_state('holding')
    moved = left + [0.0, 0.03, 0.0]
    for left_at, right_at, left_out in ((None, right0 + [0.04, 0.0, 0.0], 1.0),
                                        (left, right0 + [0.04, 0.06, 0.0], 1.0),
                                        (moved, right0 + [0.0, 0.06, 0.05], 0.0)):
        for _ in range(150):
            c.set_cues({**cues, 'extension_left': left_out})
            c.set_hand_positions(left=left_at, right=right_at)
            c.tick(lam, np.zeros_like(lam))
        assert np.linalg.norm(c._hands['right'].solved_at - right_at) <= config.hand.min_move
    assert np.linalg.norm(c._hands['left'].solved_at - left) <= config.hand.min_move  # held
    # the left offer leads (the arm is at it when the hand comes out): the right still follows
    c = make(config, library)
    at_offer = in_state('offer_left')
    for k in range(150):
        c.set_cues({**cues, 'extension_left': 0.0 if k < 5 else 1.0})
        c.set_hand_positions(left=left, right=right0 + [0.04, 0.0, 0.0])
        c.tick(at_offer, np.zeros_like(at_offer))
    assert c._leads(c._hands['left'])
    assert np.linalg.norm(c._hands['right'].solved_at - right0 - [0.04, 0.0, 0.0]) <= \
        config.hand.min_move


def test_a_goal_reaches_its_hand_exactly_and_moves_on_its_first_solve(config, library):
    """The last step ends at the hand, not a full step beyond; max_speed 0 jumps at once.

    With max_speed 1 m/s a step is 2 cm: a hand 1 cm from a settled goal is met, not passed.
    The first solve moves the goal however long the controller has run before the hand came.
    """
    fast = _hand_config(config, max_speed=1.0)
    c = make(fast, library)
    d0 = _default_point(c)
    p = d0 + [0.04, 0.0, 0.0]
    _solve_ticks(c, lambda k: None, lambda k: None, 300)          # 1.2 s without a hand
    _solve_ticks(c, lambda k: p, lambda k: None, 1)
    moved = np.linalg.norm(c._hands['left'].solved_at - d0)
    assert moved > 0.01, moved                                     # one 2 cm step
    _solve_ticks(c, lambda k: p, lambda k: None, 100)
    q = p + [0.0, 0.01, 0.0]
    _solve_ticks(c, lambda k: q, lambda k: None, 100)
    np.testing.assert_allclose(c._hands['left'].solved_at, q, atol=1e-9)
    c = make(_hand_config(config, max_speed=0.0), library)
    _solve_ticks(c, lambda k: p, lambda k: None, 1)
    np.testing.assert_allclose(c._hands['left'].solved_at, p, atol=1e-9)


def _hand_config(config, **hand):
    return dataclasses.replace(config, hand=dataclasses.replace(config.hand, **hand))


def _goal_path(config, library, hand_at, ticks=700, hold=False):
    """Run a left offer to a hand at ``hand_at(t)``; return the handover points and the TCP.

    The points are the offer's handover point per tick, ``tcp0`` where the TCP starts, and
    ``start`` the default handover point they start from. ``hold``: the arm holds still at
    home (Λ on ``home``) instead of running the handover sweep, so the TCP stays at ``tcp0``.
    """
    c = make(config, library)
    start = _default_point(c)
    tcp0 = c.kin.fk(c.filter.p)[0]
    points = []
    for t, lam, phi, dphi in list(handover_sweep(side='left'))[:ticks]:
        c.set_cues(OFFER_CUES)
        c.set_hand_positions(left=hand_at(t, start, tcp0), right=None)
        if hold:
            lam, phi, dphi = in_state('home'), np.zeros_like(lam), None
        c.tick(lam, phi, dphi)
        points.append(_default_point(c))
    return np.array(points), start, tcp0


def _coming_in(beyond, speed=0.3, inside=0.0, side=0.0):
    """Return a hand brought towards the TCP on the line from it through the default point.

    It starts ``beyond`` m past the default point, ``side`` m to the side of that line, comes
    in at ``speed`` and stops ``inside`` m before the point.
    """
    def hand_at(t, start, tcp0):
        out = start + [0.0, 0.0, 0.05] - tcp0
        out = out / np.linalg.norm(out)
        across = np.cross(out, [0.0, 0.0, 1.0])
        across = across / np.linalg.norm(across)
        return start + out * max(beyond - speed * t, -inside) + across * side

    return hand_at


def _along_and_across(cfg, library, hand_at):
    """Run the offer with the arm still; return the goal's path along and across the TCP's line.

    Also the points themselves and the hand's path.
    """
    points, start, tcp0 = _goal_path(cfg, library, hand_at, hold=True)
    out = start + [0.0, 0.0, cfg.hand.tcp_offset] - tcp0
    out = out / np.linalg.norm(out)
    across = np.cross(out, [0.0, 0.0, 1.0])
    across = across / np.linalg.norm(across)
    hands = np.array([hand_at(t, start, tcp0) for t, *_ in
                      list(handover_sweep(side='left'))[:len(points)]])
    return (points - start) @ out, (points - start) @ across, points, hands


def test_a_goal_waits_for_a_hand_brought_towards_the_tcp(config, library):
    """With wait_speed the goal does not go out to meet a hand still coming in; without it does.

    The hand, 0.15 m out, 4 cm to the side and within lead_radius, comes in at 0.3 m/s and
    stops 5 cm nearer the arm than the default point. The waiting goal moves to the side at
    once, never out, and follows the hand in once it has passed the point; without waiting it
    goes out to meet the hand and has to come back.
    """
    waiting = _hand_config(config, wait_speed=0.05)
    path = _coming_in(0.15, inside=0.05, side=0.04)
    along, across, points, hands = _along_and_across(waiting, library, path)
    # (the first solve comes before a velocity is known: one step of max_speed out)
    assert along.max() < 0.008, along.max()
    assert across[100] > 0.03, across[100]      # 0.4 s: the hand is still 3 cm out
    stop = int(0.2 / 0.3 * 250)                  # the hand stops here
    assert np.linalg.norm(points[stop + 10] - hands[stop + 10]) < 0.015
    assert np.linalg.norm(points[-1] - hands[-1]) < 0.003
    along, *_ = _along_and_across(_hand_config(config, wait_speed=0.0), library, path)
    assert along.max() > 0.03, along.max()
    # twice wait_speed is waited for too (0.1 m/s, from 0.1 m out)
    along, *_ = _along_and_across(waiting, library, _coming_in(0.1, speed=0.1))
    assert along.max() < 0.008, along.max()


def test_a_goal_follows_a_slow_or_far_hand_out_all_the_same(config, library):
    """Slower than wait_speed (0.02 against 0.05 m/s), or beyond lead_radius: no waiting."""
    waiting = _hand_config(config, wait_speed=0.05)
    for path in (_coming_in(0.05, speed=0.02), _coming_in(0.3)):
        along, *_ = _along_and_across(waiting, library, path)
        assert along.max() > 0.03, along.max()


def test_a_goal_behind_a_moving_hand_catches_up_at_catch_up_faster(config, library):
    """A hand moving sideways at 0.05 m/s: its goal moves at most 0.05 + catch_up m/s."""
    def sideways(t, start, tcp0):
        return start + [0.0, 0.15 + 0.05 * t, 0.0]

    hc = config.hand
    interval = max(hc.min_interval, DT)
    for catch_up, fastest in ((0.1, 0.15), (0.0, hc.max_speed)):
        points, start, _ = _goal_path(_hand_config(config, catch_up=catch_up), library, sideways)
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        # the first solves start from the default point (no velocity yet); then at most fastest
        assert steps[20:].max() <= fastest * interval + 1e-3, (catch_up, steps[20:].max())
        assert steps[20:].max() > 0.8 * fastest * interval, (catch_up, steps[20:].max())


def test_a_release_from_the_default_offer_starts_where_the_arm_waits(config, library):
    """With no hand perceived the primitives into and out of an offer meet its default pose.

    The demonstrations' mean ends centimetres away from the default offer pose: a release from
    an offer that waits there unconditioned would lift the arm away from the hand as it opens.
    """
    c = make(config, library)
    goal = c.offer_joints['left']
    n = len(HANDOVER_STATES)
    home, offer = HANDOVER_STATES.index('home'), HANDOVER_STATES.index('offer_left')
    holding = HANDOVER_STATES.index('holding')
    for (j, i), z in (((home, offer), 0.0), ((offer, holding), 1.0)):
        lam, phi = np.zeros((n, n)), np.zeros((n, n))
        lam[j, i], phi[j, i] = 1.0, z
        np.testing.assert_allclose(c.tick(lam, phi).mixed_mean, goal, atol=1e-3)


def test_the_interlock_lets_go_once_the_fingers_are_wider_than_the_object(config, library):
    """The object counts as held until the command is grasp_detect wider than its opening."""
    c = make(config, library)
    width = 0.025
    rows = _release_run(c, np.array([0.60, -0.20, 0.40]))
    assert rows[-1][2] == pytest.approx(config.gripper.open, abs=5e-4)
    c = make(config, library)
    cmd, held = config.gripper.open, []
    for t, lam, phi, dphi in handover_sweep(side='left'):
        c.set_hand_positions(left=np.array([0.60, -0.20, 0.40]), right=None)
        c.set_measured_gripper(max(cmd, width) if t > 4.0 else cmd)
        out = c.tick(lam, phi, dphi)
        cmd = out.gripper
        if t > 10.0:    # the release
            held.append((cmd, c.holding_object))
    let_go = [g for g, h in held if not h and g > width]
    assert let_go and min(let_go) <= width + config.gripper.grasp_detect + 1e-3
    assert min(let_go) < config.gripper.open - 5e-3     # before the gripper is fully open
    assert all(h for g, h in held if g < width + config.gripper.grasp_detect - 1e-3)


def test_an_object_as_wide_as_the_open_gripper_is_let_go_once_it_is_open(config, library):
    """An object that holds the fingers at the full opening counts as let go at the opening.

    The interlock is off (release_radius 0), so that the gripper opens without a hand.
    """
    off = dataclasses.replace(config.gripper, release_radius=0.0)
    c = make(dataclasses.replace(config, gripper=off), library)
    n = len(HANDOVER_STATES)
    lam = closed_in_holding(c)
    c.set_measured_gripper(config.gripper.open)   # the object keeps the fingers wide open
    c.tick(lam, np.zeros((n, n)))
    assert c.holding_object
    lam = in_state('home')                        # the gripper opens fully
    for _ in range(200):
        out = c.tick(lam, np.zeros((n, n)))
        c.set_measured_gripper(max(out.gripper, config.gripper.open))
    assert out.gripper == pytest.approx(config.gripper.open)
    c.tick(lam, np.zeros((n, n)))
    assert not c.holding_object


def test_a_given_phase_velocity_moves_the_reference_along_its_primitive(config, library):
    """dΦ/dt of a transition is the primitive's time derivative factor: v = dμ/dz · dz/dt."""
    c = make(config, library)
    n = len(HANDOVER_STATES)
    name, j, i = c._edges[0]
    lam, phi, dphi = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    lam[j, i], phi[j, i], dphi[j, i] = 1.0, 0.5, 0.8
    still = c.tick(lam, phi)
    moving = c.tick(lam, phi, dphi)
    expected = c._prims[name].evaluate(0.5, 0.8)[2]
    assert np.max(np.abs(expected)) > 0.05
    np.testing.assert_allclose(moving.mixed_velocity, expected, atol=1e-9)
    np.testing.assert_allclose(still.mixed_velocity, 0.0, atol=1e-12)
    below, start = phi.copy(), phi.copy()
    below[j, i], start[j, i] = -0.5, 0.0               # a phase below 0 is the start
    np.testing.assert_allclose(c.tick(lam, below).mixed_mean, c.tick(lam, start).mixed_mean,
                               atol=1e-12)


def test_components_under_min_weight_of_the_total_are_left_out(config, library):
    """A state or transition under mixer.min_weight of ΣΛ is not mixed; one just above it is.

    ΣΛ is 0.5 here, so that a floor of min_weight alone, or one not proportional to ΣΛ, shows;
    the weights of the mixed components are normalised to sum to 1.
    """
    c = make(config, library)
    n = len(HANDOVER_STATES)
    name, j, i = c._edges[0]
    floor = config.mixer.min_weight * 0.5
    for weight, mixed in ((0.5 * floor, False), (2.0 * floor, True)):
        for where, label in (((1, 1), HANDOVER_STATES[1]), ((j, i), name)):
            lam = np.zeros((n, n))
            lam[0, 0] = 0.5 - weight
            lam[where] = weight
            out = c.tick(lam, np.zeros((n, n)))
            assert (label in out.components) is mixed, (label, weight)
            assert HANDOVER_STATES[0] in out.components
            assert sum(out.components.values()) == pytest.approx(1.0, abs=1e-12)


def test_only_a_refused_opening_is_blocked_and_each_block_counts_once(config, library):
    """release_blocked counts one per tick the interlock holds an asked-for opening, no more.

    No hand: the fingers close on an object from the middle of the grasp on, and the gripper
    still closes fully (the interlock blocks openings only); from the release on every refused
    tick is a block, and no tick adds more than one.
    """
    c = make(config, library)
    cmd, rows, before = c.config.gripper.open, [], 0
    for t, lam, phi, dphi in handover_sweep(side='left'):
        c.set_hand_positions(left=None, right=None)
        c.set_measured_gripper(max(cmd, 0.025) if t > 3.0 else cmd)
        out = c.tick(lam, phi, dphi)
        cmd = out.gripper
        rows.append((t, c.release_blocked - before, c.release_refused, cmd))
        before = c.release_blocked
    assert c.holding_object
    assert max(g for t, _, _, g in rows if 5.0 < t < 10.0) < 1e-9   # closed on the object
    assert all(d in (0, 1) for _, d, _, _ in rows)
    assert all(d == 1 for _, d, refused, _ in rows if refused)
    assert sum(refused for _, _, refused, _ in rows) > 10


def _reach_tempos(config, library):
    """Return the tempo of every tick of the first 4 s of a left handover sweep."""
    c = make(config, library)
    tempos = []
    for t, lam, phi, dphi in handover_sweep(side='left'):
        if t > 4.0:
            break
        tempos.append(c.tick(lam, phi, dphi).tempo)
    return tempos


def test_the_tempo_governor_slows_a_fast_reach_only_when_it_is_on(config, library):
    """With the human-paced tempo settings a fast reach asks for a tempo below 1; off, never."""
    from conftest import REPO
    paced = MotionConfig.from_yaml(REPO / 'config' / 'motion_human_paced.yaml')
    tempos = {on: _reach_tempos(dataclasses.replace(config, tempo=paced.tempo) if on else config,
                                library)
              for on in (False, True)}
    assert all(k == 1.0 for k in tempos[False])
    assert min(tempos[True]) < 0.9


def test_the_governor_bounds_the_acceleration_of_the_mixed_path(config, library):
    """Only the acceleration bound can slow here: the share decides whether the phase slows."""
    from handover_node.motion.config import TempoConfig
    free = dict(enabled=True, velocity_share=1.0, far_speed=100.0, near_speed=100.0,
                lookahead=0.0)
    tempos = {share: _reach_tempos(dataclasses.replace(
        config, tempo=TempoConfig(acceleration_share=share, **free)), library)
        for share in (0.01, 1.0)}
    assert min(tempos[0.01]) < 0.5
    assert min(tempos[1.0]) > min(tempos[0.01]) + 0.3


def test_a_closing_gripper_stopped_by_an_object_holds_it_before_the_command_closes(config,
                                                                                   library):
    """Fingers held apart while the command still falls are a grasp at once, not at the end."""
    c = make(config, library)
    n = len(HANDOVER_STATES)
    lam = in_state('holding')
    width, cmd, seen = 0.025, config.gripper.open, []
    for _ in range(150):
        c.set_measured_gripper(max(cmd, width))
        cmd = c.tick(lam, np.zeros((n, n))).gripper
        seen.append((cmd, c.holding_object))
    first = next(g for g, held in seen if held)
    assert width - config.gripper.grasp_detect - 2e-3 < first < width - config.gripper.grasp_detect
    assert seen[-1][0] < 1e-9 and seen[-1][1]


def test_an_unknown_finger_opening_holds_no_object(config, library):
    """A measured opening of None or NaN is unknown: no object is held (the interlock is off)."""
    c = make(config, library)
    n = len(HANDOVER_STATES)
    lam = closed_in_holding(c)
    for unknown in (None, float('nan'), float('inf')):
        c.set_measured_gripper(0.025)
        c.tick(lam, np.zeros((n, n)))
        assert c.holding_object
        c.set_measured_gripper(unknown)
        c.tick(lam, np.zeros((n, n)))
        assert not c.holding_object, unknown


def test_a_hand_beyond_the_release_radius_is_refused(config, library):
    """A hand seen only from the release on, 0.25 m from the gripper: refused, kept closed."""
    c = make(config, library)
    far = np.array([0.60, -0.20, 0.40]) + [0.0, 0.25, 0.0]
    rows = _release_run(c, lambda t: far if t > 10.0 else None)
    assert any(r for t, r, _ in rows if 10.0 < t < 10.5)
    assert max(g for t, _, g in rows if t > 10.0) < 1e-9


def test_a_gripper_held_where_its_goal_is_is_not_blocked(config, library):
    """Holding the object with the command at its goal asks for no opening: no block."""
    c = make(config, library)
    n = len(HANDOVER_STATES)
    lam = closed_in_holding(c)
    for _ in range(50):
        c.set_measured_gripper(0.025)
        out = c.tick(lam, np.zeros((n, n)))
        assert out.gripper == 0.0 and c.holding_object
    assert c.release_blocked == 0


def test_a_release_stopped_with_the_fingers_open_to_the_object_is_refused(config, library):
    """Fingers open to the object's width, not yet let go: a hand that leaves is a refusal.

    The fingers follow their command there whether the object is between them or not; the
    controller takes it to be there until they have let go of it, so psm_node is told and
    reverses the release instead of ending at home with the object.
    """
    c = make(config, library)
    n = len(HANDOVER_STATES)
    width, detect = 0.025, config.gripper.grasp_detect
    lam = closed_in_holding(c)
    c.set_measured_gripper(width)
    c.tick(lam, np.zeros((n, n)))
    assert c.holding_object
    lam = in_state('home')                                   # the gripper opens
    tcp = c.kin.fk(c.filter.p)[0]
    c.set_hand_positions(left=tcp, right=None)
    while c._gripper < width:
        c.set_measured_gripper(max(c._gripper, width))
        c.tick(lam, np.zeros((n, n)))
        assert not c.release_refused
    c.set_hand_positions(left=None, right=None)              # the hand leaves
    c.set_measured_gripper(c._gripper)                       # the fingers at their command
    out = c.tick(lam, np.zeros((n, n)))
    assert c.holding_object and c.release_refused
    assert out.gripper < width + detect                      # held short of letting go
