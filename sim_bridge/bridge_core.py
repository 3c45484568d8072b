"""The sim bridge's loop logic without ROS: command checks, timeout hold, pacing, statistics.

``bridge_node`` is a thin adapter around :class:`BridgeCore` (commands in, physics ticks, readouts
out) and :class:`Pacer` (wall-clock deadlines for a real-time factor).
"""

from __future__ import annotations

import collections
import dataclasses
from typing import Optional, Sequence

import numpy as np

from handover_node.decision.cues import MAX_COORDINATE
from handover_node.robot import BASE_FRAME, GRIPPER_MAX_OPENING, V_MAX
from sim_bridge.physics import HandoverSim, SimConfig, check_vector, steps_per_period

#: m: a gripper command up to this far outside [0, GRIPPER_MAX_OPENING] is clamped (rounding);
#: farther, no controller of this gripper sent it, and it is rejected
GRIPPER_BEYOND = 0.005


@dataclasses.dataclass(frozen=True)
class BridgeConfig:
    """Configuration of the bridge loop.

    Attributes
    ----------
    sim : SimConfig
        Physics configuration (its ``timestep`` is 1 / physics_rate).
    control_period : float
        Sim time (s) advanced per loop tick; a whole multiple of ``sim.timestep``. ``/clock`` is
        published every tick.
    joint_state_period, object_pose_period : float
        Publication periods (s), whole multiples of ``control_period``.
    command_timeout : float
        Sim time (s) without an arm command after which the arm holds its current pose; 0: never.
    velocity_feedforward : bool
        Feed the finite-difference velocity of successive arm commands forward (low-passed).
    feedforward_time_constant : float
        Time constant (s) of that low-pass filter, > 0.
    start_when_connected : bool
        Keep the physics (and the clock) at time 0 until :meth:`BridgeCore.inputs_connected`
        reports that the robot's controller and the person are there, so that every part starts
        at the same instant of simulated time.
    start_paused : bool
        Start paused; :meth:`BridgeCore.set_paused` resumes.
    lockstep : bool
        Step the physics only once the arm command of the current period has arrived: the
        simulation waits for the nodes instead of running ahead of a node that falls behind
        (:meth:`BridgeCore.ready_to_step`). Off, it runs at its real-time factor whatever the
        nodes do, as a robot would.
    command_jump_limit : float
        A discontinuity guard, as a robot's own controller has: an arm command farther than
        this (rad, on some joint) from the measured joints, and faster than the Panda's
        velocity limit from the last accepted command, is rejected (``discontinuity``) and the
        arm keeps its target. A controller's stream passes (each step is within the velocity
        limit of the one before), and so does a restarted controller's first command (the
        measured joints). 0: off (any finite command is a target, beyond the limits clamped).

    """

    sim: SimConfig = SimConfig()
    control_period: float = 0.004
    joint_state_period: float = 0.004
    object_pose_period: float = 0.02
    command_timeout: float = 0.5
    velocity_feedforward: bool = True
    feedforward_time_constant: float = 0.02
    start_when_connected: bool = True
    start_paused: bool = False
    lockstep: bool = False
    command_jump_limit: float = 0.2

    def __post_init__(self) -> None:
        """Validate the periods (whole multiples) and the timeout."""
        steps_per_period(self.control_period, self.sim.timestep)
        for name in ('joint_state_period', 'object_pose_period'):
            try:
                steps_per_period(getattr(self, name), self.control_period)
            except ValueError as exc:
                raise ValueError(f'{name}: expected a whole multiple of control_period '
                                 f'{self.control_period} s, got {getattr(self, name)!r}') from exc
        if not (np.isfinite(self.command_timeout) and self.command_timeout >= 0):
            raise ValueError(f'command_timeout: expected a number >= 0 s, got '
                             f'{self.command_timeout!r}')
        if not (np.isfinite(self.command_jump_limit) and self.command_jump_limit >= 0):
            raise ValueError(f'command_jump_limit: expected a number >= 0 rad, got '
                             f'{self.command_jump_limit!r}')
        if not (np.isfinite(self.feedforward_time_constant)
                and self.feedforward_time_constant > 0):
            raise ValueError('feedforward_time_constant: expected a positive number, got '
                             f'{self.feedforward_time_constant!r}')


@dataclasses.dataclass
class BridgeStats:
    """Counters reported on /diagnostics."""

    rejected_arm: int = 0
    #: arm commands rejected by the discontinuity guard (also counted in rejected_arm)
    discontinuities: int = 0
    rejected_gripper: int = 0
    rejected_human: int = 0
    clamped_arm: int = 0
    clamped_gripper: int = 0
    timeouts: int = 0
    arm_commands: int = 0
    #: arm command streams started (after a reset or a timeout hold) and how far the latest and
    #: the farthest first command were from the measured joints, in velocity-limit periods
    stream_starts: int = 0
    stream_start_step: float = 0.0
    stream_start_step_max: float = 0.0


class VelocityFeedForward:
    """The joint velocity feed-forward derived from a stream of position-only arm commands.

    The command message carries positions only (like ros2_control's forward position
    controller); the bridge differentiates consecutive commands (clipped to the Panda's
    velocity limits) and low-passes them with ``time_constant``. A gap longer than ``timeout``
    (> 0) resets it to zero. The lock-step evaluation uses the same object, so both drive the
    simulated arm the same way.
    """

    def __init__(self, control_period: float, time_constant: float, timeout: float = 0.0,
                 enabled: bool = True) -> None:
        """Configure; see the class docstring."""
        self.control_period = float(control_period)
        self.time_constant = float(time_constant)
        self.timeout = float(timeout)
        self.enabled = bool(enabled)
        self.reset()

    def reset(self) -> None:
        """Forget the command history."""
        self.value = np.zeros(7)
        self._last: Optional[np.ndarray] = None
        self.last_time: Optional[float] = None

    def update(self, q: np.ndarray, now: float) -> np.ndarray:
        """Take the command ``q`` received at ``now`` (s); return the feed-forward (rad/s)."""
        if self.enabled and self._last is not None:
            dt = now - self.last_time
            if 0 < self.timeout < dt:
                self.value = np.zeros(7)
            elif dt > 0.5 * self.control_period:
                raw = np.clip((q - self._last) / dt, -V_MAX, V_MAX)
                alpha = dt / (dt + self.time_constant)
                self.value = self.value + alpha * (raw - self.value)
        if self._last is None or now > self.last_time:
            self.last_time = now
        self._last = q
        return self.value


class BridgeCore:
    """Commands in, physics ticks, readouts out.

    Parameters
    ----------
    config : BridgeConfig

    """

    def __init__(self, config: BridgeConfig = BridgeConfig()) -> None:
        """Build the physics and the tick schedule."""
        self.config = config
        self.sim = HandoverSim(config.sim)
        self.steps = steps_per_period(config.control_period, config.sim.timestep)
        self.joint_state_every = steps_per_period(config.joint_state_period,
                                                  config.control_period)
        self.object_pose_every = steps_per_period(config.object_pose_period,
                                                  config.control_period)
        self.stats = BridgeStats()
        self.ticks = 0
        self.feedforward = VelocityFeedForward(
            config.control_period, config.feedforward_time_constant, config.command_timeout,
            config.velocity_feedforward)
        self._holding = False
        self._waiting = bool(config.start_when_connected)
        self._paused = bool(config.start_paused)
        # an arm command arrived since the last tick (lockstep); the first period runs on the
        # home keyframe's hold, before any node can have commanded
        self._commanded = True
        self._pending_human: list = []  # (stamp, part, pos, quat) not applied yet
        self._last_command: Optional[tuple] = None  # (sim time, q) of the last accepted one

    @property
    def paused(self) -> bool:
        """Tell whether the physics stands still (paused, or waiting for its inputs)."""
        return self._waiting or self._paused

    @property
    def waiting(self) -> bool:
        """Tell whether the physics waits for its inputs to be connected."""
        return self._waiting

    def set_paused(self, paused: bool) -> None:
        """Pause or resume the physics (a wait for the inputs goes on until they are there)."""
        self._paused = bool(paused)

    def inputs_connected(self, connected: bool) -> bool:
        """Report whether the controller and the person are connected; return if it started now."""
        if self._waiting and connected:
            self._waiting = False
            return True
        return False

    def ready_to_step(self) -> bool:
        """Tell whether the next period may run: always, or in lockstep once commanded."""
        return not self.config.lockstep or self._commanded

    def reset(self) -> None:
        """Reset the physics to ``home`` and forget the command history (not the counters)."""
        self.sim.reset()
        self.feedforward.reset()
        self._holding = False
        self._last_command = None

    def on_arm_command(self, values: Sequence[float]) -> str:
        """Apply an arm command; return ``'ok'``, ``'clamped'`` or ``'rejected'``."""
        try:
            q = check_vector(values, 7, 'arm command')
        except ValueError:
            self.stats.rejected_arm += 1
            return 'rejected'
        if self._discontinuous(q):
            self.stats.rejected_arm += 1
            self.stats.discontinuities += 1
            return 'rejected'
        if self._last_command is None or self._holding:
            self._stream_start(q)
        self._last_command = (self.sim.time, q.copy())
        dq_ff = self.feedforward.update(q, self.sim.time)
        clamped = self.sim.set_arm_command(q, dq_ff)
        self._holding = False
        self._commanded = True
        self.stats.arm_commands += 1
        if np.any(clamped):
            self.stats.clamped_arm += 1
            return 'clamped'
        return 'ok'

    def _stream_start(self, q: np.ndarray) -> None:
        """Measure how far a command stream's first command is from the measured joints.

        A stream starts with the first command after a reset and after a timeout hold (a
        restarted controller). Its step is counted in velocity-limit periods: above 1 the arm
        would have to outrun its velocity limit to be where it is told (libfranka refuses such a
        start); the bridge reports it and leaves the refusal of gross jumps to
        :meth:`_discontinuous`.
        """
        step = float(np.max(np.abs(q - self.sim.joint_positions()[:7]) / V_MAX)
                     / self.config.control_period)
        s = self.stats
        s.stream_starts += 1
        s.stream_start_step = step
        s.stream_start_step_max = max(s.stream_start_step_max, step)

    def _discontinuous(self, q: np.ndarray) -> bool:
        """Tell whether ``q`` jumps: far from the measured joints and from the last command."""
        limit = self.config.command_jump_limit
        if limit <= 0.0 or np.max(np.abs(q - self.sim.joint_positions()[:7])) <= limit:
            return False
        if self._last_command is None:
            return True
        t, last = self._last_command
        reach = V_MAX * max(self.config.control_period, self.sim.time - t) * 1.1
        return bool(np.any(np.abs(q - last) > reach))

    def on_gripper_command(self, values: Sequence[float]) -> str:
        """Apply a gripper command (1 value); return ``'ok'``, ``'clamped'`` or ``'rejected'``.

        A command farther than :data:`GRIPPER_BEYOND` outside [0, GRIPPER_MAX_OPENING] is
        rejected, not clamped: clamped, 0.1 m or 1e300 (a second publisher, a fuzzed message)
        would open the gripper fully and drop what it holds.
        """
        try:
            opening = check_vector(values, 1, 'gripper command')[0]
        except ValueError:
            self.stats.rejected_gripper += 1
            return 'rejected'
        if not -GRIPPER_BEYOND <= opening <= GRIPPER_MAX_OPENING + GRIPPER_BEYOND:
            self.stats.rejected_gripper += 1
            return 'rejected'
        if self.sim.set_gripper_command(opening):
            self.stats.clamped_gripper += 1
            return 'clamped'
        return 'ok'

    def on_human(self, part: str, pos: Sequence[float],
                 quat_xyzw: Optional[Sequence[float]] = None) -> bool:
        """Move ``'torso'``, ``'left_hand'`` or ``'right_hand'``; False if rejected (counted)."""
        try:
            if part == 'torso':
                self.sim.set_human(torso_pos=pos, torso_quat_xyzw=quat_xyzw)
            elif part in ('left_hand', 'right_hand'):
                self.sim.set_human(**{f'{part.split("_")[0]}_pos': pos})
            else:
                raise ValueError(f'part: unknown {part!r}')
        except ValueError:
            self.stats.rejected_human += 1
            return False
        return True

    def receive_human(self, part: str, pos: Sequence[float],
                      quat_xyzw: Optional[Sequence[float]], stamp: float,
                      frame_id: str = BASE_FRAME) -> bool:
        """Take a pose of the person stamped ``stamp`` (s); False if rejected (counted).

        It moves the simulated person from the first period that starts after its stamp, so
        that a pose published at the instant the physics steps takes effect one period later
        whether it arrives before or after that step (a stamp more than a second ahead of the
        simulation, or not finite, counts as now). A pose in another frame than the world's
        (``BASE_FRAME``), an empty message's ``''`` among them, is rejected: read as a base-frame
        position it would carry the person's hand, and an object it holds, to the robot's base.
        """
        if frame_id != BASE_FRAME:
            self.stats.rejected_human += 1
            return False
        try:
            check_vector(pos, 3, f'/human/{part}')
            if quat_xyzw is not None:
                check_vector(quat_xyzw, 4, f'/human/{part} orientation')
        except ValueError:
            self.stats.rejected_human += 1
            return False
        if np.max(np.abs(np.asarray(pos, dtype=float))) > MAX_COORDINATE:
            self.stats.rejected_human += 1
            return False
        if part not in ('torso', 'left_hand', 'right_hand'):
            self.stats.rejected_human += 1
            return False
        if not np.isfinite(stamp) or stamp > self.sim.time + 1.0:
            stamp = -np.inf
        self._pending_human.append((stamp, part, pos, quat_xyzw))
        return True

    def _apply_human(self) -> None:
        """Move the person to the poses stamped before the period that starts now."""
        t, keep = self.sim.time, []
        for item in self._pending_human:
            if item[0] < t - 1e-9:
                self.on_human(*item[1:])
            else:
                keep.append(item)
        self._pending_human = keep

    def command_age(self) -> float:
        """Return the sim time (s) since the last arm command (inf if none yet)."""
        last = self.feedforward.last_time
        return float('inf') if last is None else self.sim.time - last

    def tick(self) -> list[tuple[float, str]]:
        """Advance one control period; hold the pose on a command timeout; return the events."""
        timeout = self.config.command_timeout
        if timeout > 0 and not self._holding and self.command_age() > timeout:
            self.sim.hold()
            self.feedforward.value = np.zeros(7)
            self._holding = True
            self.stats.timeouts += 1
        if self._pending_human:
            self._apply_human()
        self.sim.step(self.steps)
        self.ticks += 1
        self._commanded = False
        return self.sim.pop_events()

    def publish_joint_states_now(self) -> bool:
        """Return whether this tick's joint states are due."""
        return self.ticks % self.joint_state_every == 0

    def publish_object_pose_now(self) -> bool:
        """Return whether this tick's object pose is due."""
        return self.ticks % self.object_pose_every == 0


class Pacer:
    """Wall-clock deadlines for ticks of ``period`` sim seconds at a real-time factor.

    Parameters
    ----------
    period : float
        Sim time per tick (s), > 0.
    real_time_factor : float
        Sim seconds per wall second; 0 runs as fast as possible.
    max_lag : float
        Wall seconds behind schedule after which the schedule restarts (counted in ``overruns``)
        instead of bursting to catch up.

    """

    def __init__(self, period: float, real_time_factor: float = 1.0, max_lag: float = 0.1,
                 history: int = 20000) -> None:
        """Set up an unstarted schedule."""
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f'period: expected a positive number of seconds, got {period!r}')
        self.period = period
        self.max_lag = max_lag
        self.real_time_factor = 1.0
        self.set_real_time_factor(real_time_factor)
        self.overruns = 0
        self._deadline: Optional[float] = None
        self.tick_times: collections.deque = collections.deque(maxlen=history)

    def set_real_time_factor(self, rtf: float) -> None:
        """Change the real-time factor (>= 0) and restart the schedule."""
        if not (np.isfinite(rtf) and rtf >= 0):
            raise ValueError(f'real_time_factor: expected a number >= 0, got {rtf!r}')
        self.real_time_factor = float(rtf)
        self._deadline = None

    def restart(self) -> None:
        """Forget the schedule (after a pause): the next tick is due at once."""
        self._deadline = None

    def wait_time(self, now: float) -> float:
        """Return the wall time (s) until the next tick is due (0 if due)."""
        if self._deadline is None or self.real_time_factor == 0:
            return 0.0
        return max(0.0, self._deadline - now)

    def mark_tick(self, now: float) -> None:
        """Record a tick at wall time ``now`` and set the next deadline."""
        self.tick_times.append(now)
        if self.real_time_factor == 0:
            return
        wall_period = self.period / self.real_time_factor
        if self._deadline is None or now - self._deadline > self.max_lag:
            if self._deadline is not None:
                self.overruns += 1
            self._deadline = now
        self._deadline += wall_period

    def loop_periods(self) -> np.ndarray:
        """Return the recorded wall periods between ticks (s)."""
        times = np.asarray(self.tick_times)
        return np.diff(times) if times.size > 1 else np.zeros(0)
