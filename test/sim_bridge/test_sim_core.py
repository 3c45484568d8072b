"""The bridge loop without ROS: command checks, timeout hold, velocity feed-forward, pacing."""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.bridge_core import BridgeConfig, BridgeCore, Pacer
from handover_node.robot import BASE_FRAME, Q_HOME

pytestmark = pytest.mark.sim


def test_commands_counted_and_timeout_holds() -> None:
    """Bad commands are rejected and counted; silence beyond the timeout holds the pose."""
    core = BridgeCore(BridgeConfig(command_timeout=0.1, command_jump_limit=0.0))
    assert core.steps == 4 and core.joint_state_every == 1 and core.object_pose_every == 5
    assert core.on_arm_command([0.0] * 3) == 'rejected'
    assert core.on_arm_command([np.inf] * 7) == 'rejected'
    assert core.on_gripper_command([]) == 'rejected'
    assert core.on_human('torso', [np.nan, 0, 0]) is False
    assert core.on_arm_command(np.r_[Q_HOME[:5], 4.0, Q_HOME[6]]) == 'clamped'
    assert core.on_gripper_command([-0.001]) == 'clamped'
    # far beyond the gripper's range: a second publisher or a fuzzed message, not clamped open
    assert core.on_gripper_command([0.1]) == 'rejected'
    assert core.on_gripper_command([1e300]) == 'rejected'
    target = Q_HOME + [0.5, 0, 0, 0, 0, 0, 0]
    assert core.on_arm_command(target) == 'ok'
    s = core.stats
    assert (s.rejected_arm, s.rejected_gripper, s.rejected_human, s.clamped_arm,
            s.clamped_gripper) == (2, 3, 1, 1, 1)
    for _ in range(20):  # 0.08 s: not yet timed out, the arm is on its way
        core.tick()
    assert core.stats.timeouts == 0
    for _ in range(10):
        core.tick()
    assert core.stats.timeouts == 1
    np.testing.assert_allclose(core.sim.arm_command(), core.sim.joint_positions()[:7],
                               atol=0.02)
    assert abs(core.sim.arm_command()[0] - target[0]) > 0.05


def test_velocity_feedforward_tracks_a_ramp() -> None:
    """A ramp command is tracked with a smaller lag with feed-forward than without."""
    lags = []
    for ff in (True, False):
        core = BridgeCore(BridgeConfig(velocity_feedforward=ff))
        for k in range(300):
            q = Q_HOME.copy()
            q[0] = 0.5 * k * core.config.control_period  # 0.5 rad/s
            core.on_arm_command(q)
            core.tick()
        lags.append(q[0] - core.sim.joint_positions()[0])
    assert abs(lags[0]) < 0.01 < lags[1]


def test_the_discontinuity_guard_rejects_a_jump_and_passes_a_stream() -> None:
    """A far command that outruns the velocity limit is rejected; ramps and restarts pass."""
    core = BridgeCore(BridgeConfig())
    jump = Q_HOME.copy()
    jump[3] += 0.5
    assert core.on_arm_command(jump) == 'rejected'  # first command, far from the measured
    assert core.on_arm_command(Q_HOME) == 'ok'  # a restarted controller's first: the measured
    q = Q_HOME.copy()
    for _ in range(150):  # 2 rad/s for 0.6 s: 1.2 rad away, each step within the limit
        q[0] += 2.0 * core.config.control_period
        assert core.on_arm_command(q) == 'ok'
        core.tick()
    far = q.copy()
    far[5] += 0.3
    assert core.on_arm_command(far) == 'rejected'
    assert core.stats.discontinuities == 2 and core.stats.rejected_arm == 2
    assert abs(core.sim.arm_command()[5] - q[5]) < 1e-12  # the arm kept its target
    off = BridgeCore(BridgeConfig(command_jump_limit=0.0))
    assert off.on_arm_command(jump) == 'ok'


def test_each_command_stream_start_is_measured_from_the_measured_joints() -> None:
    """The first command after a reset and after a timeout hold is measured, the rest are not."""
    from handover_node.robot import V_MAX
    core = BridgeCore(BridgeConfig(command_timeout=0.1))
    assert core.on_arm_command(Q_HOME) == 'ok'
    assert core.stats.stream_starts == 1 and core.stats.stream_start_step < 1e-6
    q = Q_HOME.copy()
    for _ in range(10):  # a stream: 1 rad/s, not a start
        q[0] += 1.0 * core.config.control_period
        core.on_arm_command(q)
        core.tick()
    assert core.stats.stream_starts == 1
    for _ in range(40):  # silent for 0.16 s: the bridge holds
        core.tick()
    assert core.stats.timeouts == 1
    jump = core.sim.joint_positions()[:7].copy()
    jump[3] += 0.05
    assert core.on_arm_command(jump) == 'ok'  # within the discontinuity guard's 0.2 rad
    expected = 0.05 / V_MAX[3] / core.config.control_period
    assert core.stats.stream_starts == 2
    assert core.stats.stream_start_step == pytest.approx(expected, rel=1e-6) and expected > 5
    assert core.stats.stream_start_step_max == pytest.approx(expected, rel=1e-6)
    core.tick()
    assert core.on_arm_command(jump) == 'ok' and core.stats.stream_starts == 2
    core.reset()
    assert core.on_arm_command(core.sim.joint_positions()[:7]) == 'ok'
    assert core.stats.stream_starts == 3 and core.stats.stream_start_step < 1e-6
    assert core.stats.stream_start_step_max == pytest.approx(expected, rel=1e-6)


def test_a_person_pose_out_of_range_is_rejected() -> None:
    """A finite but absurd hand position (1e300 m) is counted, not simulated."""
    core = BridgeCore(BridgeConfig())
    assert core.receive_human('left_hand', [1e300, 0.0, 0.9], None, 0.0) is False
    assert core.stats.rejected_human == 1


def test_a_person_pose_in_another_frame_is_rejected() -> None:
    """A pose not in the world's frame (an empty message: frame '') never moves the person."""
    core = BridgeCore(BridgeConfig())
    for frame in ('', 'camera_link', 'world '):
        assert core.receive_human('left_hand', [0.0, 0.0, 0.0], None, 0.0, frame) is False
    assert core.stats.rejected_human == 3
    assert core.receive_human('left_hand', [0.5, 0.2, 0.4], None, 0.0, BASE_FRAME) is True
    assert core.stats.rejected_human == 3


def test_config_validation() -> None:
    """Periods must be whole multiples; the timeout must be >= 0."""
    with pytest.raises(ValueError, match='joint_state_period'):
        BridgeConfig(joint_state_period=0.003)
    with pytest.raises(ValueError, match='period'):
        BridgeConfig(control_period=0.0015)
    with pytest.raises(ValueError, match='command_timeout'):
        BridgeConfig(command_timeout=-1.0)


def test_pacer_schedule() -> None:
    """Deadlines advance by period / rtf; large lags restart the schedule; rtf 0 never waits."""
    pacer = Pacer(0.002, real_time_factor=2.0)
    assert pacer.wait_time(0.0) == 0.0
    pacer.mark_tick(10.0)
    assert pacer.wait_time(10.0) == pytest.approx(0.001)
    pacer.mark_tick(10.001)
    assert pacer.wait_time(10.0015) == pytest.approx(0.0005)
    pacer.mark_tick(11.0)  # far behind: restart, no burst
    assert pacer.overruns == 1 and pacer.wait_time(11.0) == pytest.approx(0.001)
    np.testing.assert_allclose(pacer.loop_periods(), [0.001, 0.999])
    pacer.set_real_time_factor(0.0)
    pacer.mark_tick(12.0)
    assert pacer.wait_time(12.0) == 0.0
    with pytest.raises(ValueError, match='real_time_factor'):
        pacer.set_real_time_factor(-1.0)
