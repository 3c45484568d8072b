"""The motion stage: what handover_controller decides between its inputs and its command.

No ROS: the calls the node makes on each message and tick, with the arrival times it would
give them. Checked: no command before a joint state and the first at the measured joints, a
hold (with its reason, within the limits) on stale Λ/Φ or joint states, hands used from the tick
after their arrival and dropped after ``hand_timeout``, the TCP pose at its own rate, the
interlock's state once per change, and a graph rebuild that continues the command stream.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from handover_node.errors import ConfigError
from handover_node.motion.config import MotionConfig
from handover_node.motion.kinematics import PandaKinematics
from handover_node.motion.library import MotionLibrary
from handover_node.motion.stage import RESYNC_ERROR, ControllerStage, StageConfig
from handover_node.robot import Q_HOME
from motion_script import HANDOVER_STATES as STATES, HANDOVER_TRANSITIONS as EDGES

DT = 1.0 / 250.0
N, NE = len(STATES), len(EDGES)


@pytest.fixture(scope='module')
def library():
    """Learn the motion library once for the module."""
    motion = MotionConfig.from_yaml()
    return motion, MotionLibrary.learn(motion, PandaKinematics(motion.limits.position_margin))


def make(library, **timing) -> ControllerStage:
    """Return a stage with the graph set (the library shared)."""
    motion, lib = library
    stage = ControllerStage(motion, StageConfig(**timing), library=lib)
    stage.set_graph(STATES, EDGES, 0.0)
    return stage


def state(name: str):
    """Return (Λ of states, Λ, Φ, dΦ/dt of edges) one-hot on a state."""
    lam_s = np.zeros(N)
    lam_s[STATES.index(name)] = 1.0
    return lam_s, np.zeros(NE), np.zeros(NE), np.zeros(NE)


def edge(src: str, dst: str, phase: float, rate: float):
    """Return the inputs one-hot on the transition src->dst at phase, dΦ/dt = rate."""
    k = EDGES.index((src, dst))
    lam_e, phi, dphi = np.zeros(NE), np.zeros(NE), np.zeros(NE)
    lam_e[k], phi[k], dphi[k] = 1.0, phase, rate
    return np.zeros(N), lam_e, phi, dphi


def run(stage: ControllerStage, t0: float, ticks: int, psm=None, joints: bool = True):
    """Feed ``ticks`` ticks from t0 (Λ/Φ from psm(t) if given, joints echo the command)."""
    outs = []
    q = stage.last.q_cmd if stage.last is not None else Q_HOME
    for k in range(ticks):
        t = t0 + k * DT
        if joints:
            stage.on_joint_state(q.copy(), np.zeros(7), 0.04, t)
        if psm is not None:
            stage.on_psm(*psm(t), t)
        step = stage.tick(t)
        outs.append(step)
        if step is not None and step.output is not None:
            q = step.output.q_cmd
    return outs


def test_no_command_before_joint_states_and_the_first_at_the_measured_joints(library):
    """Ticks without a joint state give nothing; the first command equals the measured joints."""
    stage = make(library)
    stage.on_psm(*state('home'), 0.0)
    assert stage.tick(0.0) is None and stage.hold_reason == 'waiting for /joint_states'
    q0 = Q_HOME + np.array([0.03, -0.02, 0.0, 0.04, 0.0, 0.01, -0.05])
    stage.on_joint_state(q0, np.zeros(7), 0.04, DT)
    stage.on_psm(*state('home'), DT)
    step = stage.tick(DT)
    # the filter starts at rest at q0: one tick moves a joint by at most its jerk limit * dt^3
    jerk = stage.core.filter.limits.j_max
    assert np.all(np.abs(step.output.q_cmd - q0) <= jerk * DT ** 3 + 1e-12)
    assert step.hold_reason == ''


@pytest.mark.parametrize('stale', ['psm', 'joint_states'])
def test_stale_inputs_decelerate_to_a_hold_with_the_reason(library, stale):
    """Λ/Φ or joint states older than their timeout: the arm stops within the limits."""
    stage = make(library, psm_timeout=0.1, joint_state_timeout=0.1)
    run(stage, 0.0, 150, psm=lambda t: edge('home', 'at_object', min(t / 1.5, 1.0), 1 / 1.5))
    moving = stage.last.dq_cmd
    assert np.max(np.abs(moving)) > 0.05, 'not moving before the inputs go stale'
    t0 = 150 * DT
    feed = (lambda t: edge('home', 'at_object', min(t / 1.5, 1.0), 1 / 1.5)) \
        if stale == 'joint_states' else None
    steps = run(stage, t0, 200, psm=feed, joints=(stale == 'psm'))
    reasons = {s.hold_reason for s in steps[30:]}
    assert reasons == {'stale Λ/Φ' if stale == 'psm' else 'stale /joint_states'}, reasons
    assert all(s.hold_reason == '' for s in steps[:20])  # within the timeout it goes on
    q = np.array([s.output.q_cmd for s in steps])
    limits = stage.core.filter.limits
    assert np.all(np.abs(np.diff(q, axis=0)) / DT <= limits.v_max + 1e-9)
    assert np.all(np.abs(np.diff(q, n=2, axis=0)) / DT ** 2 <= limits.a_max + 1e-6)
    assert np.max(np.abs(q[-1] - q[-2])) < 1e-9, 'still moving while holding'


def test_a_jump_of_the_measured_joints_restarts_the_stream_there(library):
    """A restarted simulator's joints (a jump no arm makes): commands go on from them."""
    stage = make(library)
    run(stage, 0.0, 150, psm=lambda t: edge('home', 'at_object', min(t / 1.5, 1.0), 1 / 1.5))
    assert stage.resyncs == 0
    t = 150 * DT
    moved = stage.last.q_cmd.copy()
    home = np.array(Q_HOME, dtype=float)
    assert np.max(np.abs(moved - home)) > RESYNC_ERROR
    stage.on_joint_state(home, np.zeros(7), 0.04, t)  # the arm is back at home
    stage.on_psm(*edge('home', 'at_object', 0.1, 1 / 1.5), t)
    step = stage.tick(t + DT)
    assert stage.resyncs == 1
    assert np.max(np.abs(step.output.q_cmd - home)) < 1e-3  # no pull back to the old stream
    stage.on_joint_state(step.output.q_cmd, np.zeros(7), 0.04, t + DT)
    stage.tick(t + 2 * DT)
    assert stage.resyncs == 1  # the tracking lag of a moving arm is no jump


@pytest.mark.parametrize('world', ['restarted', 'glitch'])
def test_after_the_clock_goes_back_nothing_until_a_joint_state_of_the_new_clock(library, world):
    """A clock gone back: silence until new joints; a restarted world resyncs, a glitch goes on."""
    stage = make(library)
    reach = (lambda t: edge('home', 'at_object', min(t / 1.5, 1.0), 1 / 1.5))
    run(stage, 0.0, 150, psm=reach)
    last = stage.last.q_cmd.copy()
    assert stage.tick(0.0) is None  # the new clock: the joints of the old clock are not used
    assert stage.hold_reason == 'the clock went back: waiting for /joint_states'
    assert stage.tick(DT) is None
    home = np.array(Q_HOME, dtype=float)
    measured = home if world == 'restarted' else last
    stage.on_joint_state(measured, np.zeros(7), 0.04, DT)
    stage.on_psm(*reach(150 * DT), DT)
    step = stage.tick(2 * DT)
    assert step is not None and step.hold_reason == ''
    if world == 'restarted':
        assert stage.resyncs == 1
        assert np.max(np.abs(step.output.q_cmd - home)) < 1e-3  # the first command: the joints
    else:
        assert stage.resyncs == 0
        v = np.abs(step.output.q_cmd - last) / DT  # the stream goes on within the limits
        assert np.all(v <= stage.core.filter.limits.v_max + 1e-9)


T_LAST = 1.5  # the last tick before a gap: binary-exact, so that gaps of exact lengths follow


def _reach_until(library, **timing):
    """Return a stage mid-reach whose last tick is at exactly T_LAST, and the reach's inputs."""
    stage = make(library, **timing)
    reach = (lambda t: edge('home', 'at_object', min(t / 2.5, 1.0), 1 / 2.5))
    run(stage, 0.0, int(round(T_LAST / DT)), psm=reach)  # every tick up to T_LAST - DT
    stage.on_joint_state(stage.last.q_cmd, np.zeros(7), 0.04, T_LAST)
    stage.on_psm(*reach(T_LAST), T_LAST)
    stage.tick(T_LAST)
    return stage, reach


@pytest.mark.parametrize('gap', [0.5, 0.625, 1.5])
def test_after_a_gap_longer_than_the_robots_command_timeout_the_stream_starts_at_the_arm(
        library, gap):
    """Frozen for longer than 0.5 s: nothing on the queued joints, then the held arm's start it.

    A gap of exactly the command timeout (0.5 s) continues the stream from its last command.
    """
    stage, reach = _reach_until(library)
    last = stage.last.q_cmd.copy()
    held = last.copy()
    held[1] -= 0.05  # where the robot held the arm, away from the last command
    t = T_LAST + gap
    stage.on_joint_state(last, np.zeros(7), 0.04, t, stamp=T_LAST + DT)  # queued in the gap
    stage.on_psm(*reach(t), t)
    step = stage.tick(t)
    v_max = stage.core.filter.limits.v_max
    if gap > stage.config.command_timeout:
        assert step.output is None and stage.hold_reason.startswith('resuming')
        stage.on_joint_state(held, np.zeros(7), 0.04, t + DT, stamp=t)
        step = stage.tick(t + DT)
        assert stage.resyncs == 1
        assert np.all(np.abs(step.output.q_cmd - held) / DT <= v_max + 1e-9)
    else:
        assert stage.resyncs == 0
        assert np.all(np.abs(step.output.q_cmd - last) / DT <= v_max + 1e-9)


def test_joints_exactly_at_the_limits_after_a_gap_continue_the_stream(library):
    """Joints exactly joint_state_timeout old, exactly command_timeout after the gap: go on.

    Both are in time: the joints are fresh, and the robot had not yet gone longer than its
    command timeout without a command when they were measured.
    """
    stage, reach = _reach_until(library, joint_state_timeout=0.125)
    last = stage.last.q_cmd.copy()
    t = T_LAST + 0.625
    stage.on_joint_state(last, np.zeros(7), 0.04, t, stamp=T_LAST + 0.5)
    stage.on_psm(*reach(t), t)
    step = stage.tick(t)
    assert step.output is not None and stage.resyncs == 0


def test_joint_states_stamped_on_another_clock_hold_a_resumed_stream_for_the_timeout_only(
        library):
    """Never a joint state "of now" after a gap: after the command timeout the latest is used."""
    stage, reach = _reach_until(library)
    held = stage.last.q_cmd.copy()
    held[1] -= 0.05
    t, first = T_LAST + 1.5, None
    for k in range(200):  # 0.8 s of ticks, the joints stamped 1000 s behind
        now = t + k * DT
        stage.on_joint_state(held, np.zeros(7), 0.04, now, stamp=now - 1000.0)
        stage.on_psm(*reach(now), now)
        step = stage.tick(now)
        if now - t <= stage.config.command_timeout:
            assert step.output is None
        elif first is None:
            first = step.output.q_cmd
    assert stage.resyncs == 1 and first is not None
    assert np.all(np.abs(first - held) / DT <= stage.core.filter.limits.v_max + 1e-9)


def test_a_clock_that_jumps_ahead_once_does_not_restart_the_stream(library):
    """A tick 1.5 s ahead sends nothing; the joints kept coming, so the stream goes on after."""
    stage, reach = _reach_until(library)
    last = stage.last.q_cmd.copy()
    stage.on_joint_state(last, np.zeros(7), 0.04, 2 * T_LAST, stamp=T_LAST)
    assert stage.tick(2 * T_LAST).output is None  # the joints are 1.5 s old at that clock
    stage.on_joint_state(last, np.zeros(7), 0.04, T_LAST + DT, stamp=T_LAST + DT)
    stage.on_psm(*reach(T_LAST + DT), T_LAST + DT)
    step = stage.tick(T_LAST + 2 * DT)
    assert stage.resyncs == 0 and step.output is not None
    assert np.all(np.abs(step.output.q_cmd - last) / DT
                  <= stage.core.filter.limits.v_max + 1e-9)


def test_a_clock_that_jumps_back_once_does_not_restart_the_stream(library):
    """One tick 2 s back (a looping bag's glitch) and the clock goes on: no gap, no restart."""
    stage, reach = _reach_until(library)
    last = stage.last.q_cmd.copy()
    stage.tick(T_LAST - 1.0)  # the glitch: the joints are of the later clock, nothing goes out
    t = T_LAST + DT
    stage.on_joint_state(last, np.zeros(7), 0.04, t, stamp=t)
    stage.on_psm(*reach(t), t)
    step = stage.tick(t)
    assert stage.resyncs == 0 and step.output is not None
    assert np.all(np.abs(step.output.q_cmd - last) / DT
                  <= stage.core.filter.limits.v_max + 1e-9)


def test_a_change_of_exactly_the_resync_error_is_no_jump(library):
    """Only a change of the measured joints by more than RESYNC_ERROR restarts the stream."""
    stage = make(library)
    run(stage, 0.0, 5, psm=lambda t: state('home'))
    for jump, resyncs in ((RESYNC_ERROR, 0), (np.nextafter(RESYNC_ERROR, 1.0), 1)):
        base = stage.last.q_cmd.copy()
        base[0] = 0.0
        stage.on_joint_state(base, np.zeros(7), 0.04, 5 * DT)
        jumped = base.copy()
        jumped[0] = jump
        stage.on_joint_state(jumped, np.zeros(7), 0.04, 5 * DT)
        stage.on_psm(*state('home'), 5 * DT)
        stage.tick(6 * DT)
        assert stage.resyncs == resyncs, jump


def test_inputs_exactly_as_old_as_their_timeout_are_fresh_and_later_ones_from_the_future(library):
    """Inputs their timeout old still drive the arm; an input stamped after now has no age (inf).

    Λ/Φ and joint states exactly psm_timeout and joint_state_timeout old are fresh; later Λ/Φ
    are stale.
    """
    stage = make(library, psm_timeout=0.1, joint_state_timeout=0.1)
    stage.on_psm(*state('home'), 0.0)
    stage.on_joint_state(np.array(Q_HOME), np.zeros(7), 0.04, 0.0)
    assert stage.tick(0.1).hold_reason == ''
    stage.on_joint_state(np.array(Q_HOME), np.zeros(7), 0.04, 0.1 + DT)
    assert stage.tick(0.1 + DT).hold_reason == 'stale Λ/Φ'
    assert stage.age('psm', 0.1) == pytest.approx(0.1)
    assert stage.age('psm', -0.5) == math.inf  # the clock went back


def test_a_hand_counts_from_the_tick_after_its_arrival_and_expires(library):
    """A hand arriving at the tick's instant is used by the next tick; hand_timeout drops it."""
    stage = make(library, hand_timeout=0.2)
    hold = lambda t: state('offer_left')  # noqa: E731
    run(stage, 0.0, 5, psm=hold)
    hand = np.array([0.55, 0.25, 0.35])
    t = 5 * DT
    stage.receive_hand('left', hand, t)
    run(stage, t, 1, psm=hold)
    assert stage.core.hand_status['left'] == 'default', 'used in the tick of its arrival'
    run(stage, t + DT, 1, psm=hold)
    assert stage.core.hand_status['left'] in ('converged', 'failed', 'unreachable')
    assert stage.age('left_hand', t + DT) == pytest.approx(DT)
    run(stage, t + 2 * DT, int(0.25 / DT), psm=hold)
    assert stage.core.hand_status['left'] == 'default', 'kept after hand_timeout'


def test_a_tick_after_missed_ones_moves_the_gripper_for_the_time_that_passed(library):
    """The stage gives the controller the time since its last tick: the gripper keeps pace.

    At home the gripper opens at its rate; a tick 3 periods after the last one opens it by
    3 periods' worth, as the controller's catch-up rule says (GRIPPER_CATCH_UP).
    """
    motion, _ = library
    stage = make(library)
    stage.on_joint_state(np.array(Q_HOME), np.zeros(7), 0.0, 0.0)
    stage.on_psm(*state('home'), 0.0)
    first = stage.tick(DT).output.gripper
    stage.on_joint_state(np.array(Q_HOME), np.zeros(7), 0.0, 4 * DT)
    stage.on_psm(*state('home'), 4 * DT)
    late = stage.tick(4 * DT).output.gripper
    assert late - first == pytest.approx(3 * DT * motion.gripper.rate)


def test_a_joint_state_without_fingers_keeps_the_last_finger_opening(library):
    """A joint state without finger joints keeps the last measured finger opening.

    The controller reads the object between the fingers from that opening (held wider than
    commanded), so the object stays held while joint states come without finger joints.
    """
    stage = make(library)
    stage.on_joint_state(np.array(Q_HOME), np.zeros(7), 0.03, 0.0)
    stage.on_psm(*state('holding'), 0.0)
    stage.tick(DT)
    run(stage, DT, 100, psm=lambda t: state('holding'), joints=False)
    for k in range(20):
        t = 101 * DT + k * DT
        stage.on_joint_state(stage.last.q_cmd, np.zeros(7), None if k else 0.03, t)
        stage.on_psm(*state('holding'), t)
        stage.tick(t)
        assert stage.core.holding_object, k


def test_a_hand_is_not_used_at_its_arrival_instant_even_when_that_instant_ticks_twice(library):
    """Two ticks at one instant (a clock that did not advance) leave a hand of that instant.

    The hand counts from the first tick after it; only a clock that went back takes every
    pending hand at once.
    """
    stage = make(library)
    hold = lambda t: state('offer_left')  # noqa: E731
    run(stage, 0.0, 5, psm=hold)
    t = 5 * DT
    stage.receive_hand('left', np.array([0.55, 0.25, 0.35]), t)
    run(stage, t, 1, psm=hold)
    run(stage, t, 1, psm=hold)
    assert stage.core.hand_status['left'] == 'default'
    run(stage, t + DT, 1, psm=hold)
    assert stage.core.hand_status['left'] in ('converged', 'failed', 'unreachable')


def test_a_hand_stamped_ahead_of_the_clock_waits_for_it(library):
    """A hand arriving a few periods ahead of the stage's clock is used once the clock passes."""
    stage = make(library)
    hold = lambda t: state('offer_left')  # noqa: E731
    run(stage, 0.0, 5, psm=hold)
    stage.receive_hand('left', np.array([0.55, 0.25, 0.35]), 8 * DT)
    run(stage, 5 * DT, 4, psm=hold)  # up to the arrival's instant
    assert stage.core.hand_status['left'] == 'default'
    run(stage, 9 * DT, 1, psm=hold)
    assert stage.core.hand_status['left'] in ('converged', 'failed', 'unreachable')


def test_a_hand_from_before_the_clock_went_back_never_overrides_a_newer_one(library):
    """A clock that went back takes the pending hands at once: none waits for its old stamp.

    A hand pose stamped at the last tick (5 s) is pending when the clock goes back to 1 s; a
    newer pose at 1 s follows. When the clock passes 5 s again, the newer pose is still used.
    """
    stage = make(library, hand_timeout=10.0)
    hold = lambda t: state('offer_left')  # noqa: E731
    run(stage, 4.9, 26, psm=hold)
    last = 4.9 + 25 * DT
    stage.receive_hand('left', np.array([3.0, 3.0, 3.0]), last)  # out of reach
    run(stage, 1.0, 1, psm=hold)  # the clock went back
    stage.receive_hand('left', np.array([0.55, 0.25, 0.35]), 1.0)
    run(stage, 1.0 + DT, 500, psm=hold)  # 2 s: the goal has come from the default offer
    assert stage.core.hand_status['left'] == 'converged'
    goal = stage.core.offer_joints['left']
    run(stage, last + DT, 50, psm=hold)
    assert stage.core.hand_status['left'] == 'converged'
    np.testing.assert_array_equal(stage.core.offer_joints['left'], goal)


def test_the_phase_velocities_reach_the_mixer_and_may_be_left_out(library):
    """dΦ/dt given with Λ/Φ drives the mixed velocity; Λ/Φ without it are taken as well."""
    moving, still = make(library), make(library)
    for stage, rate in ((moving, 1 / 1.5), (still, 0.0)):
        run(stage, 0.0, 3, psm=lambda t: edge('home', 'at_object', 0.4, rate))
    assert np.max(np.abs(moving.last.mixed_velocity)) > 1e-3
    assert np.max(np.abs(still.last.mixed_velocity)) < 1e-9
    lam_s, lam_e, phi, _ = edge('home', 'at_object', 0.4, 0.0)
    stage = make(library)
    stage.on_joint_state(np.array(Q_HOME), np.zeros(7), 0.04, 0.0)
    stage.on_psm(lam_s, lam_e, phi, None, 0.0)
    assert stage.tick(DT).hold_reason == ''


def test_a_hand_exactly_hand_timeout_old_is_still_used(library):
    """The hand drops out after hand_timeout, not at it."""
    stage = make(library, hand_timeout=0.25)
    hold = lambda t: state('offer_left')  # noqa: E731
    stage.receive_hand('left', np.array([0.55, 0.25, 0.35]), 0.0)
    run(stage, DT, 62, psm=hold)
    assert stage.core.hand_status['left'] != 'default'
    run(stage, 0.25, 1, psm=hold)
    assert stage.age('left_hand', 0.25) == 0.25
    assert stage.core.hand_status['left'] != 'default'
    assert stage.core._hands['left'].position is not None  # still the target at 0.25 s
    run(stage, 0.25 + DT, 1, psm=hold)
    assert stage.core.hand_status['left'] == 'default'
    assert stage.core._hands['left'].position is None


def test_tcp_pose_at_its_rate_and_the_interlock_once_per_change(library):
    """The TCP pose every rate/tcp_pose_rate ticks (from the first); refused only on change."""
    stage = make(library, tcp_pose_rate=50.0)
    steps = run(stage, 0.0, 20, psm=lambda t: state('home'))
    with_tcp = [k for k, s in enumerate(steps) if s.tcp is not None]
    assert with_tcp == [0, 5, 10, 15] and stage.ticks == 20
    pos, rot = steps[0].tcp
    expected = stage.kin.fk(Q_HOME)
    np.testing.assert_allclose(pos, expected[0], atol=1e-12)
    np.testing.assert_allclose(rot, expected[1], atol=1e-12)
    changes = [s.release_refused for s in steps if s.release_refused is not None]
    assert changes == [False], 'the first tick reports the interlock once, then only changes'


def test_a_new_graph_continues_the_command_stream(library):
    """Rebuilding the controller on a changed graph does not jump the command."""
    stage = make(library)
    run(stage, 0.0, 120, psm=lambda t: edge('home', 'at_object', min(t / 1.2, 1.0), 1 / 1.2))
    last = stage.last
    assert stage.set_graph(STATES, EDGES[:-1], 120 * DT)
    assert not stage.set_graph(STATES, EDGES[:-1], 121 * DT), 'the same graph is no change'
    edges = EDGES[:-1]
    k = edges.index(('home', 'at_object'))
    lam_e, phi, dphi = np.zeros(len(edges)), np.zeros(len(edges)), np.zeros(len(edges))
    lam_e[k], phi[k], dphi[k] = 1.0, 1.0, 0.0
    stage.on_joint_state(last.q_cmd, last.dq_cmd, 0.04, 121 * DT)
    stage.on_psm(np.zeros(N), lam_e, phi, dphi, 121 * DT)
    nxt = stage.tick(121 * DT).output
    limits = stage.core.filter.limits
    assert np.all(np.abs(nxt.q_cmd - last.q_cmd) / DT <= limits.v_max + 1e-9)
    assert np.all(np.abs(nxt.dq_cmd - last.dq_cmd) / DT <= limits.a_max + 1e-6)


def test_bad_graph_and_timeouts_are_config_errors(library):
    """A graph the motion config cannot serve, or a bad timeout, raise ConfigError naming it."""
    stage = make(library)
    with pytest.raises(ConfigError, match='dance'):
        stage.set_graph(STATES + ['dance'], EDGES + [('home', 'dance')], 0.0)
    assert stage.graph[0] == STATES, 'the old controller is kept'
    with pytest.raises(ConfigError, match='hand_timeout'):
        stage.set_timeouts(hand_timeout=-1.0)
    with pytest.raises(ConfigError, match='rate'):
        StageConfig(rate=0.5)
