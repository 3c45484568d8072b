"""The motion stage: what ``handover_controller`` decides each tick, without ROS.

:class:`ControllerStage` owns everything between the inputs as they arrive and the command that
goes out: the age of each input and what a stale one means (Λ/Φ or joint states too old: the
arm decelerates to a hold; a hand too old: it is no longer a target), the start of the command
stream at the measured joints, a rebuild of the controller on a new graph that continues from
the last command, the TCP pose for psm_node's contact cue at its own rate, the edge of the
release interlock's state (reported once per change), and silence after the clock went back
until a joint state of the new clock has come (the measured joints before it belong to the old
clock: a restarted simulator's world may be elsewhere). ``handover_controller`` converts messages
into these calls and publishes what :meth:`ControllerStage.tick` returns; the lock-step
evaluation makes the same calls in the same order, so both run the same behaviour.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from handover_node.errors import ConfigError
from handover_node.motion.config import MotionConfig
from handover_node.motion.controller import ControllerOutput, HandoverController
from handover_node.motion.kinematics import PandaKinematics
from handover_node.motion.library import MotionLibrary

__all__ = ['StageConfig', 'ControllerStep', 'ControllerStage', 'INPUTS', 'RESYNC_ERROR',
           'TEMPO_RESOLUTION']

#: Inputs whose age the stage tracks (keys of ages and counts in /diagnostics).
INPUTS = ('graph', 'psm', 'joint_states', 'left_hand', 'right_hand', 'cues')
#: rad: a joint state this far (on some joint) from the one before is a jump no arm makes in a
#: period (75 rad/s at 4 ms): a restarted robot or simulator. The command stream restarts there.
RESYNC_ERROR = 0.3
#: The tempo goes out to the PSM when it changed by more than this (and every gripper_refresh).
TEMPO_RESOLUTION = 0.002
_TIMEOUTS = ('psm_timeout', 'joint_state_timeout', 'hand_timeout', 'command_timeout')


@dataclasses.dataclass(frozen=True)
class StageConfig:
    """Timing of the motion stage.

    Attributes
    ----------
    rate : float
        Command rate (Hz), 1..2000; the limit filter's tick is ``1 / rate``.
    psm_timeout, joint_state_timeout : float
        Λ/Φ or joint states older than this (s) make the arm decelerate to a hold.
    hand_timeout : float
        A hand pose older than this (s) is no longer a target (its offer goal returns to the
        default pose).
    command_timeout : float
        The robot's own command timeout (s; sim_bridge's ``command_timeout``): after a gap in
        the ticks longer than this (the node frozen or starved) the robot has held the arm
        where it was, so the command stream starts again at the measured joints, from the first
        joint state stamped after the gap, instead of going on from its last command.
    tcp_pose_rate : float
        Rate (Hz) of the TCP pose output, at most ``rate``.
    gripper_refresh : float
        The gripper command goes out when it changes, and at least every this many seconds
        while it does not (the gripper holds its last command).

    """

    rate: float = 250.0
    psm_timeout: float = 0.1
    joint_state_timeout: float = 0.1
    hand_timeout: float = 0.5
    command_timeout: float = 0.5
    tcp_pose_rate: float = 50.0
    gripper_refresh: float = 0.1

    def __post_init__(self) -> None:
        """Validate the rate and the timeouts (errors name the field)."""
        if not (math.isfinite(self.rate) and 1.0 <= self.rate <= 2000.0):
            raise ConfigError(f'rate: expected 1..2000 Hz, got {self.rate!r}')
        if not (math.isfinite(self.tcp_pose_rate) and 0.0 < self.tcp_pose_rate <= self.rate):
            raise ConfigError(f'tcp_pose_rate: expected 0 < Hz <= rate ({self.rate:g}), got '
                              f'{self.tcp_pose_rate!r}')
        for name in _TIMEOUTS + ('gripper_refresh',):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v > 0.0):
                raise ConfigError(f'{name}: expected a finite number > 0 s, got {v!r}')

    @property
    def gripper_every(self) -> int:
        """Return the most ticks between two gripper commands."""
        return max(1, int(round(self.gripper_refresh * self.rate)))

    @property
    def tcp_every(self) -> int:
        """Return the number of ticks between two TCP pose outputs."""
        return max(1, int(round(self.rate / self.tcp_pose_rate)))


@dataclasses.dataclass(frozen=True)
class ControllerStep:
    """What one tick of the stage puts out.

    Attributes
    ----------
    output : ControllerOutput or None
        The command (None while there is no graph yet).
    tcp : (ndarray (3,), ndarray (3, 3)) or None
        The TCP position and rotation of the measured joints, when one is due.
    release_refused : bool or None
        The release interlock's new state, when it changed on this tick.
    hold_reason : str
        Why the arm holds ('' while it follows Λ).
    gripper : float or None
        The gripper command (m per finger) when one is due: it changed, or ``gripper_refresh``
        has passed.
    tempo : float or None
        The tempo asked of the PSM when one is due: it changed by more than
        :data:`TEMPO_RESOLUTION`, or ``gripper_refresh`` has passed.

    """

    output: Optional[ControllerOutput]
    tcp: Optional[Tuple[np.ndarray, np.ndarray]]
    release_refused: Optional[bool]
    hold_reason: str
    gripper: Optional[float] = None
    tempo: Optional[float] = None


class ControllerStage:
    """Inputs with their arrival times in, one command per tick out (see the module docstring).

    Parameters
    ----------
    motion : MotionConfig
        Primitives, limits, gripper; its ``command_rate`` is replaced by ``config.rate``.
    config : StageConfig
    library : MotionLibrary, optional
        Learned primitives (learned from ``motion`` when None, about 0.4 s).
    kinematics : PandaKinematics, optional

    """

    def __init__(self, motion: MotionConfig, config: StageConfig = StageConfig(),
                 library: Optional[MotionLibrary] = None,
                 kinematics: Optional[PandaKinematics] = None) -> None:
        """Learn (or take) the motion library; the controller is built by :meth:`set_graph`."""
        self.config = config
        self.motion = dataclasses.replace(motion, command_rate=config.rate)
        self.kin = kinematics or PandaKinematics(self.motion.limits.position_margin)
        self.library = library or MotionLibrary.learn(self.motion, self.kin)
        self.core: Optional[HandoverController] = None
        self.graph: Optional[Tuple[List[str], List[Tuple[str, str]]]] = None
        self._cells: Optional[np.ndarray] = None
        self._arrival: Dict[str, float] = {k: -math.inf for k in INPUTS}
        self._psm: Optional[Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]] = None
        self._q: Optional[np.ndarray] = None
        self._dq: Optional[np.ndarray] = None
        self._finger: Optional[float] = None
        self._hands: Dict[str, Optional[np.ndarray]] = {'left': None, 'right': None}
        self._pending_hands: List[Tuple[str, np.ndarray, float]] = []
        self._last_tick = -math.inf
        self._latest_tick = -math.inf
        self._cues: Optional[Dict[str, float]] = None
        self._refused: Optional[bool] = None
        self._gripper_out = _OnChange(0.0, self.config.gripper_every)
        self._tempo_out = _OnChange(TEMPO_RESOLUTION, self.config.gripper_every)
        self.last: Optional[ControllerOutput] = None
        self.hold_reason = 'waiting for /joint_states'
        self.ticks = 0
        self.held_ticks = 0
        #: ticks that restarted the limit filter from the measured joints (RESYNC_ERROR)
        self.resyncs = 0
        self._jumped = False  # the measured joints jumped since the last tick
        self._joints_stamp = -math.inf  # the latest joint state's own time
        #: the time of the last tick before a gap longer than the robot's command timeout (None:
        #: no gap); the stream restarts at the arm if the robot went that long without commands
        self._resume_from: Optional[float] = None
        self._resumed_at = -math.inf

    # --- configuration --------------------------------------------------------------------------
    def set_timeouts(self, **timeouts: float) -> None:
        """Change ``psm_timeout``, ``joint_state_timeout`` or ``hand_timeout`` (ConfigError)."""
        unknown = set(timeouts) - set(_TIMEOUTS)
        if unknown:
            raise ConfigError(f'{sorted(unknown)[0]}: not a timeout of the motion stage')
        self.config = dataclasses.replace(self.config, **timeouts)

    def set_graph(self, states: Sequence[str], transitions: Sequence[Tuple[str, str]],
                  now: float) -> bool:
        """Build the controller for a graph (or rebuild it on a change); return if it changed.

        A rebuild continues from the last command, so the arm does not jump. ConfigError if the
        motion config has no primitive for a transition or no entry for a state; the current
        controller is then kept.
        """
        graph = (list(states), [tuple(t) for t in transitions])
        if graph == self.graph:
            return False
        try:
            core = HandoverController(self.motion, graph[0], graph[1], library=self.library,
                                      kinematics=self.kin)
        except ValueError as exc:
            raise ConfigError(f'graph: {exc}') from exc
        if self.last is not None:
            core.reset(self.last.q_cmd, self.last.dq_cmd, gripper=self.last.gripper,
                       ddq=self.last.ddq_cmd)
        n = len(graph[0])
        index = {s: i for i, s in enumerate(graph[0])}
        self._cells = np.array([index[b] * n + index[a] for a, b in graph[1]], dtype=int)
        self.core, self.graph, self._psm = core, graph, None
        self._arrival['graph'] = now
        return True

    # --- inputs ---------------------------------------------------------------------------------
    def on_psm(self, state_activations: np.ndarray, edge_activations: np.ndarray,
               edge_phases: np.ndarray, edge_phase_velocities: Optional[np.ndarray],
               now: float) -> None:
        """Take one tick of the decision stage: Λ of the states and (Λ, Φ, dΦ/dt) per edge.

        The arrays are in the order of :meth:`set_graph`'s states and transitions.
        """
        if self._cells is None:
            raise ConfigError('Λ/Φ before a graph')
        n = len(self.graph[0])
        lam = np.zeros(n * n)
        lam[self._cells] = edge_activations
        lam[::n + 1] = state_activations
        phi = np.zeros(n * n)
        phi[self._cells] = edge_phases
        dphi = None
        if edge_phase_velocities is not None:
            dphi = np.zeros(n * n)
            dphi[self._cells] = edge_phase_velocities
            dphi = dphi.reshape(n, n)
        self._psm = (lam.reshape(n, n), phi.reshape(n, n), dphi)
        self._arrival['psm'] = now

    def on_joint_state(self, q: np.ndarray, dq: Optional[np.ndarray], finger: Optional[float],
                       now: float, stamp: Optional[float] = None) -> None:
        """Take the measured arm joints (7,), their velocities and the finger opening (m).

        ``stamp`` is the joint state's own time (its header; ``now`` if not given): a node that
        was stopped receives the joint states queued meanwhile late, stamped when measured.
        """
        if self._q is not None and np.max(np.abs(q - self._q)) > RESYNC_ERROR:
            self._jumped = True
        self._q, self._dq = q, dq
        self._joints_stamp = now if stamp is None else float(stamp)
        if finger is not None:
            self._finger = finger
        self._arrival['joint_states'] = now

    def receive_hand(self, side: str, position: np.ndarray, arrival: float) -> None:
        """Take a perceived hand position (3,) in the robot base frame, arrived at ``arrival``.

        A hand is used from the first tick after its arrival (``now > arrival``), so that a pose
        published at the instant of a tick counts from the next tick whether DDS delivers it
        before or after that tick (the same rule as psm_node's poses).
        """
        self._pending_hands.append((side, position, arrival))

    def _apply_hands(self, now: float) -> None:
        """Take the hands that arrived before ``now`` (all of them if the clock went back)."""
        keep = []
        for side, position, arrival in self._pending_hands:
            if arrival < now or now < self._last_tick:
                self._hands[side] = position
                self._arrival[f'{side}_hand'] = arrival
            else:
                keep.append((side, position, arrival))
        self._pending_hands = keep

    def on_cues(self, cues: Mapping[str, float], now: float) -> None:
        """Take psm_node's cues (readiness, extensions: which hand goals follow their hands)."""
        self._cues = dict(cues)
        self._arrival['cues'] = now

    # --- ticking --------------------------------------------------------------------------------
    def age(self, which: str, now: float) -> float:
        """Return how old (s) the latest input ``which`` is (inf if none or if time went back)."""
        age = now - self._arrival[which]
        return age if age >= 0.0 else math.inf

    def _stale_reason(self, now: float) -> str:
        """Return why the controller must hold ('' when Λ/Φ and joint states are fresh)."""
        cfg = self.config
        if self.age('joint_states', now) > cfg.joint_state_timeout:
            return 'stale /joint_states'
        if self._psm is None:
            return 'waiting for Λ/Φ'
        if self.age('psm', now) > cfg.psm_timeout:
            return 'stale Λ/Φ'
        return ''

    def tick(self, now: float) -> Optional[ControllerStep]:
        """Run one command tick at ``now`` (s).

        None before the first joint state, and after the clock went back until a joint state of
        the new clock has come.
        """
        if self._pending_hands:
            self._apply_hands(now)
        elapsed = now - self._last_tick  # more than a period after missed ticks
        self._last_tick = now
        # the gap since the latest tick on the clock (a glitch back and forth is no gap)
        gap = now - self._latest_tick
        self._latest_tick = max(self._latest_tick, now)
        if self._q is None:
            return None
        if self._arrival['joint_states'] > now:
            # the clock went back (a restarted simulator, a looping bag): the latest joint state
            # is of the old clock, so nothing goes out until one of the new clock has come; a
            # jump of the joints then restarts the stream there (a glitch of the clock alone
            # continues it)
            self.hold_reason = 'the clock went back: waiting for /joint_states'
            return None
        tcp = None
        if self.ticks % self.config.tcp_every == 0:
            tcp = self.kin.fk(self._q)
        self.ticks += 1
        core = self.core
        if core is None:
            self.hold_reason = 'waiting for /psm/graph'
            return ControllerStep(None, tcp, None, self.hold_reason)
        command_timeout = self.config.command_timeout
        if self.last is not None and gap > command_timeout and self._resume_from is None:
            self._resume_from, self._resumed_at = now - gap, now  # the gap's two ends
        if self._resume_from is not None:
            if now - self._joints_stamp > self.config.joint_state_timeout \
                    and now - self._resumed_at <= command_timeout:
                # the joint states queued while this node was stopped: the arm has moved on
                # since (or been held), so nothing goes out until one measured after the gap
                # (for at most the command timeout: joint states stamped on another clock)
                self.hold_reason = 'resuming: waiting for /joint_states of now'
                return ControllerStep(None, tcp, None, self.hold_reason)
            if self._joints_stamp - self._resume_from > command_timeout \
                    or now - self._joints_stamp > self.config.joint_state_timeout:
                # the robot went without commands for longer than it waits: it held the arm
                core.reset(self._q, self._dq, gripper=self._finger)
                self._jumped = False
                self.resyncs += 1
            # else the clock alone jumped (the joints kept coming): the stream goes on
            self._resume_from = None
        if self.last is None:  # the first command starts at the measured joints
            core.reset(self._q, self._dq, gripper=self._finger)
        elif self._jumped:
            # the measured joints jumped (a restarted robot or simulator): a stream continued
            # from the old commands would be a jump too, so it starts again where the arm is
            core.reset(self._q, self._dq, gripper=self._finger)
            self.resyncs += 1
        self._jumped = False
        timeout = self.config.hand_timeout
        hands = {s: (p if self.age(f'{s}_hand', now) <= timeout else None)
                 for s, p in self._hands.items()}
        core.set_hand_positions(hands['left'], hands['right'])
        if self._cues is not None:
            core.set_cues(self._cues)
        core.set_measured_gripper(self._finger)
        reason = self._stale_reason(now)
        if reason:
            out = core.hold()
        else:
            out = core.tick(*self._psm, elapsed=elapsed)
            if out.held:
                reason = 'no positive activation'
        self.hold_reason = reason
        self.last = out
        self.held_ticks += int(out.held)
        refused = None
        if core.release_refused is not self._refused:
            self._refused = refused = core.release_refused
        return ControllerStep(out, tcp, refused, reason, self._gripper_out.due(out.gripper),
                              self._tempo_out.due(out.tempo))


class _OnChange:
    """A value due when it changed by more than ``tolerance``, or every ``every`` ticks."""

    def __init__(self, tolerance: float, every: int) -> None:
        self.tolerance, self.every = tolerance, every
        self._sent: Optional[float] = None
        self._age = 0

    def due(self, value: float) -> Optional[float]:
        """Return ``value`` if it is due on this tick, else None."""
        self._age += 1
        if self._sent is not None and abs(value - self._sent) <= self.tolerance \
                and self._age < self.every:
            return None
        self._sent, self._age = value, 0
        return value
