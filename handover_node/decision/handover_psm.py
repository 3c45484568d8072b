"""The handover decision core: cues -> mapping -> phase-state machine, ROS-free and deterministic.

:class:`HandoverPSM` is shared by ``psm_node`` (live, over DDS) and the lock-step evaluation
runner: poses go in with :meth:`HandoverPSM.update_pose` / :meth:`HandoverPSM.update_tcp`, and
:meth:`HandoverPSM.tick` advances the PSM by ``dt`` and returns a :class:`PSMOutputs` snapshot.
Stale perception needs no special path: a stale input fades the readiness to 0, and the mapping
turns "not ready" into an abort (offer biases 0, negative greediness). The runner counts
completed handovers (a release transition ``offer_* -> home`` dominant past ``count_phase``) and,
after ``max_handovers``, forces the start biases to 0 and the greediness of their targets to
``done_greediness`` (-1: any started departure reverses) so the robot stays home. A release
that has begun (a release transition dominant past ``release_latch_phase``) holds the greediness
of ``home`` at ``release_greediness`` (1, the plain channel) until it has settled in ``home``
(activation 0.99), whatever the cues say. The mapping keeps ``home`` neutral without a contact,
so that an offer waits; but the gripper opens during the release, so a release must not stop
half-way when the person's hand (with the object) leaves the gripper.

The controller asks for a *tempo* κ in (0, 1] (:mod:`handover_node.motion.tempo`): each tick
advances the dynamics by ``κ dt``, a time scaling that slows the phases where the arm could not
follow them, without changing where Λ and Φ go. Until a controller has asked, the tempo is 1 (a
controller of another kind, or none). A tempo older than :data:`TEMPO_TIMEOUT` is 0: the
controller that asked has gone silent (killed, frozen), the arm stands held by the robot's own
command timeout, and a task that went on without it would leave the arm behind (a grasp passed
while the arm stood, a release begun away from the hand). The dynamics wait, as the arm does,
until the controller asks again.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from handover_node.decision.config import HandoverConfig
from handover_node.decision.cues import CUE_NAMES, CueConfig, CueEstimator
from handover_node.decision.mapping import CueMapping
from handover_node.decision.resume import ResumePoint, resume_point
from handover_node.errors import ConfigError, MappingError

__all__ = ['PSMOutputs', 'HandoverPSM', 'BEHAVIOURS', 'STAMP_SOURCES', 'TEMPO_TIMEOUT']

#: behaviour -> the core's mode: the continuous PSM, and the discrete baseline that waits for a
#: definite cue (``fsm``) or also commits to the preferred hand after a timeout
#: (``fsm_timeout``, a state machine's default transition)
#: the gains with which ``fsm_timeout`` maps the cues once it commits
_COMMIT = {'decisiveness': 1.0}
BEHAVIOURS = {'psm': 'continuous', 'fsm': 'hybrid', 'fsm_timeout': 'hybrid'}
#: What a pose's time is for staleness: when it arrived, or its header stamp.
STAMP_SOURCES = ('arrival', 'header')
#: s: a tempo the controller has not renewed for this long is 0 (the dynamics wait for it).
TEMPO_TIMEOUT = 0.5


@dataclasses.dataclass(frozen=True)
class PSMOutputs:
    """One tick's snapshot (arrays are copies; edge arrays in graph edge order).

    The n x n matrices :attr:`activations`, :attr:`phases` and :attr:`phase_velocities`
    (``[j, i]`` = transition ``i -> j``, the diagonal = states) are built from the edge arrays
    on first access (``cells``: the flat positions ``j * n + i`` of the edges).
    """

    t: float
    now: float
    cues: np.ndarray
    bias: np.ndarray
    greediness: np.ndarray
    edge_activations: np.ndarray
    edge_phases: np.ndarray
    edge_phase_velocities: np.ndarray
    state_activations: np.ndarray
    dominant: Tuple[str, str, float, Optional[float]]
    handovers: int
    last_handover: Optional[str]
    cells: np.ndarray = dataclasses.field(repr=False, compare=False)

    @classmethod
    def _of(cls, **fields: Any) -> 'PSMOutputs':
        """Build from every field by name, without the frozen ``__init__`` (cheaper per tick).

        The generated ``__init__`` sets each field through ``object.__setattr__``; this fills
        the instance dictionary in one update and gives the same object.
        """
        out = cls.__new__(cls)
        out.__dict__.update(fields)
        return out

    def _matrix(self, key: str, edge_values: np.ndarray,
                diagonal: Optional[np.ndarray] = None) -> np.ndarray:
        """Return the n x n matrix of per-edge values (and a diagonal), built once."""
        m = self.__dict__.get(key)  # a cache beside the frozen fields
        if m is None:
            n = self.state_activations.size
            m = np.zeros(n * n)
            m[self.cells] = edge_values
            if diagonal is not None:
                m[::n + 1] = diagonal
            m = m.reshape(n, n)
            self.__dict__[key] = m
        return m

    @property
    def activations(self) -> np.ndarray:
        """Λ, shape (n, n): transitions off the diagonal, states on it."""
        return self._matrix('_activations', self.edge_activations, self.state_activations)

    @property
    def phases(self) -> np.ndarray:
        """Φ, shape (n, n) (0 off the edges)."""
        return self._matrix('_phases', self.edge_phases)

    @property
    def phase_velocities(self) -> np.ndarray:
        """dΦ/dt, shape (n, n) (0 off the edges)."""
        return self._matrix('_phase_velocities', self.edge_phase_velocities)


class HandoverPSM:
    """Cue estimator + cue mapping + phase-state machine + handover bookkeeping.

    Parameters
    ----------
    config : HandoverConfig
        Graph, PSM parameters, mapping.
    cue_config : CueConfig, optional
        Cue thresholds (defaults of :class:`CueConfig`).
    behaviour : str
        ``'psm'`` (continuous phase-state machine) or ``'fsm'`` (the core's hybrid mode: instant,
        irreversible switching; the discrete baseline), or ``'fsm_timeout'``: the baseline that,
        once the person has been ready with no hand out for ``fsm_commit_timeout`` while it
        holds the object, commits to the preferred hand (it maps the cues with the gain
        ``decisiveness`` at 1).
    max_dt : float
        Longer ticks (s) are clipped to this (a paused clock must not jump the dynamics).
    stamp_source : str
        The time a pose counts from for staleness: ``'arrival'`` (when it reached the stage,
        the default: a tracker's clock need not agree with the robot's) or ``'header'`` (its
        header stamp).
    exact_phase_velocity : bool
        Take dPhi/dt from the core's drift (exact, about 60 us a tick) instead of the backward
        difference of the phases over the tick (default; what the 250 Hz node publishes).

    """

    def __init__(self, config: HandoverConfig, cue_config: Optional[CueConfig] = None,
                 behaviour: str = 'psm', max_dt: float = 0.1, stamp_source: str = 'arrival',
                 exact_phase_velocity: bool = False) -> None:
        """Build the graph, the PSM and the mapping; ConfigError names the failing field."""
        from phase_state_machine import Graph, PSMParams, PhaseStateMachine
        if behaviour not in BEHAVIOURS:
            raise ConfigError(f'behaviour: expected one of {sorted(BEHAVIOURS)}, got '
                              f'{behaviour!r}')
        if not (math.isfinite(max_dt) and max_dt > 0.0):
            raise ConfigError(f'max_dt: expected a positive number, got {max_dt!r}')
        if stamp_source not in STAMP_SOURCES:
            raise ConfigError(f"stamp_source: expected 'arrival' or 'header', got "
                              f'{stamp_source!r}')
        self.stamp_source = stamp_source
        self.config = config
        self.behaviour = behaviour
        discrete = BEHAVIOURS[behaviour] == 'hybrid'
        self._guard_threshold = float(config.fsm_cue_threshold) if discrete else 0.0
        self.max_dt = float(max_dt)
        self.exact_phase_velocity = bool(exact_phase_velocity)
        self._prev_phi: Optional[np.ndarray] = None
        try:
            self.graph = Graph.from_dict(dict(config.graph))
        except (ValueError, TypeError, KeyError) as exc:
            raise ConfigError(f'graph: {exc}') from exc
        try:
            self.params = PSMParams.from_dict(dict(config.psm))
        except (ValueError, TypeError) as exc:
            raise ConfigError(f'psm: {exc}') from exc
        self.states = list(self.graph.states)
        self.transitions = [tuple(t) for t in self.graph.transitions]
        self.edge_names = [f'{a}->{b}' for a, b in self.transitions]
        for name, value in (('home', [config.home]), ('release_states', config.release_states)):
            for state in value:
                if state not in self.states:
                    raise ConfigError(f'handover.{name}: unknown state {state!r} (graph has: '
                                      f'{", ".join(self.states)})')
        self._start_edges = []
        for edge in config.start_transitions:
            if edge not in self.edge_names:
                raise ConfigError(f'handover.start_transitions: unknown transition {edge!r} '
                                  f'(graph has: {", ".join(self.edge_names)})')
            self._start_edges.append(self.edge_names.index(edge))
        self._start_targets = [self.states.index(self.transitions[k][1])
                               for k in self._start_edges]
        try:
            self.mapping = CueMapping(self.states, self.transitions, CUE_NAMES, config.mapping)
        except MappingError as exc:
            raise ConfigError(str(exc)) from exc
        self.psm = PhaseStateMachine(self.graph, self.params, initial=config.home,
                                     mode=BEHAVIOURS[behaviour])
        if config.speed:
            try:
                self.psm.set_speed(dict(config.speed))
            except (ValueError, TypeError, KeyError) as exc:
                raise ConfigError(f'speed: {exc}') from exc
        self.cue_estimator = CueEstimator(cue_config)
        # B[j, i] for edge k = (i -> j)
        n = len(self.states)
        self._succ = np.array([self.states.index(b) for _, b in self.transitions], dtype=int)
        self._pred = np.array([self.states.index(a) for a, _ in self.transitions], dtype=int)
        self._bias_matrix = np.zeros((n, n))
        self._diag = np.arange(n)
        self._inputs_key: Optional[tuple] = None
        self._inputs_value: Tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._release_edges = {f'{s}->{config.home}': s for s in config.release_states
                               if f'{s}->{config.home}' in self.edge_names}
        self._home_index = self.states.index(config.home)
        #: release state -> the contact cue of its hand ('offer_left' -> 'contact_left')
        self._release_contact = {s: 'contact_' + s.rsplit('_', 1)[-1]
                                 for s in config.release_states}
        self.blocked_releases = 0
        self._holding = self.holding_state
        self._start_task(0)
        self.now: Optional[float] = None
        #: received messages not applied yet: (arrival, method, arguments)
        self._pending: List[Tuple[float, Any, tuple]] = []
        self._tempo, self._tempo_stamp = 1.0, -math.inf

    # --- inputs -------------------------------------------------------------------------------
    def update_pose(self, which: str, pos: Sequence[float], quat_xyzw: Sequence[float],
                    stamp: float, frame_id: Optional[str] = None,
                    arrival: Optional[float] = None) -> Optional[str]:
        """Offer a body pose; return the rejection reason or None if accepted.

        ``which`` is ``'torso'``, ``'left_hand'`` or ``'right_hand'``; ``stamp`` is its header
        stamp and ``arrival`` when it arrived (s, the clock of :meth:`tick`; default
        ``stamp``); ``stamp_source`` picks the one staleness counts from.
        """
        if which not in ('torso', 'left_hand', 'right_hand'):
            raise ValueError(f"which: expected 'torso', 'left_hand' or 'right_hand', got "
                             f'{which!r}')
        return self.cue_estimator.update(which, pos, quat_xyzw, self._pose_time(stamp, arrival),
                                         frame_id)

    def update_tcp(self, pos: Sequence[float], stamp: float, frame_id: Optional[str] = None,
                   quat_xyzw: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
                   arrival: Optional[float] = None) -> Optional[str]:
        """Offer the robot TCP position; return the rejection reason or None if accepted."""
        return self.cue_estimator.update('tcp', pos, quat_xyzw, self._pose_time(stamp, arrival),
                                         frame_id)

    def receive_pose(self, which: str, pos: Sequence[float], quat_xyzw: Sequence[float],
                     stamp: float, frame_id: Optional[str], arrival: float) -> None:
        """Take a body pose as a message that arrived at ``arrival`` (s, the clock of tick).

        Messages are applied by the first :meth:`tick` after their arrival (``now >
        arrival``), so a pose published at the instant of a tick is used by the next tick
        whether it reaches the node before or after that tick: the decision does not depend on
        the order in which DDS delivers messages of the same instant.
        """
        self._pending.append((arrival, self.update_pose,
                              (which, pos, quat_xyzw, stamp, frame_id, arrival)))

    def receive_tcp(self, pos: Sequence[float], stamp: float, frame_id: Optional[str],
                    quat_xyzw: Sequence[float], arrival: float) -> None:
        """Take the robot TCP pose as a message that arrived at ``arrival`` (see receive_pose)."""
        self._pending.append((arrival, self.update_tcp,
                              (pos, stamp, frame_id, quat_xyzw, arrival)))

    # --- restart ------------------------------------------------------------------------------
    @property
    def holding_state(self) -> Optional[str]:
        """Return the state the release states are offered from (``holding``), if it is one."""
        release = set(self.config.release_states)
        sources = {a for a, b in self.transitions if b in release and a not in release}
        sources.discard(self.config.home)
        return sources.pop() if len(sources) == 1 else None

    def resume(self, events: Sequence[str]) -> ResumePoint:
        """Take the task up where the run's ``events`` left it (a restart, or a reset world).

        See :mod:`handover_node.decision.resume`. The PSM starts at the resume point and the
        task's bookkeeping (the release latch and block, the handover count) starts from it;
        returns the point.
        """
        point = resume_point(events, self.config.home, self.holding_state or self.config.home)
        self.psm.reset(point.state)
        self._start_task(point.handovers)
        self._prev_phi = None
        return point

    def _start_task(self, handovers: int) -> None:
        """Start the task's bookkeeping with ``handovers`` done and no release under way."""
        self._counting = False
        self._previous_handover: Optional[str] = None
        #: a release has begun: home's greediness is held at release_greediness until it ends
        self.release_latched = False
        self._latched_side: Optional[str] = None  # the release state of the latched release
        #: the controller's release interlock holds the gripper closed, since this time (s)
        self._refused_since: Optional[float] = None
        #: a latched release the interlock blocked is being reversed to its offer (home's
        #: greediness blocked_greediness) until the hand is back or the offer dominates again
        self.release_blocked = False
        self.handovers = handovers
        self.last_handover: Optional[str] = None
        #: the last tick's dominant state or transition, and since when (s) the person has been
        #: ready with no hand out while the robot holds the object (``fsm_timeout``)
        self._dominant: Optional[str] = None
        self._waiting_since: Optional[float] = None

    def set_tempo(self, tempo: float, stamp: float) -> None:
        """Set the tempo κ in (0, 1] the controller asks for, at ``stamp`` (s, tick clock).

        ValueError for a tempo outside (0, 1] or a non-finite stamp.
        """
        if not (isinstance(tempo, (int, float)) and 0.0 < tempo <= 1.0):
            raise ValueError(f'tempo: expected a number in (0, 1], got {tempo!r}')
        if not math.isfinite(stamp):
            raise ValueError(f'stamp: expected a finite time, got {stamp!r}')
        self._tempo, self._tempo_stamp = float(tempo), float(stamp)

    def receive_tempo(self, tempo: float, arrival: float) -> None:
        """Take the controller's tempo as a message that arrived at ``arrival``."""
        self._pending.append((arrival, self.set_tempo, (tempo, arrival)))

    def tempo(self, now: float) -> float:
        """Return the tempo in force at ``now``: 1 before any, 0 once older than TEMPO_TIMEOUT."""
        if self._tempo_stamp == -math.inf:
            return 1.0
        if not now - self._tempo_stamp <= TEMPO_TIMEOUT:
            return 0.0
        return self._tempo

    def receive_release_refused(self, refused: bool, arrival: float) -> None:
        """Take the interlock's state as a message that arrived at ``arrival``."""
        self._pending.append((arrival, self.set_release_refused, (refused, arrival)))

    def _apply_received(self, now: float) -> None:
        """Apply the messages that arrived before ``now`` (all of them after a jump back)."""
        pending = self._pending
        if not pending:
            return
        due = [m for m in pending if m[0] < now]
        if len(due) == len(pending):
            pending.clear()
        else:
            self._pending = [m for m in pending if not m[0] < now]
        for _, apply, args in due:
            apply(*args)

    def _pose_time(self, stamp: float, arrival: Optional[float]) -> float:
        """Return the time a pose counts from: its arrival or its stamp (``stamp_source``)."""
        if arrival is None or self.stamp_source == 'header' or not math.isfinite(stamp):
            return stamp  # a non-finite stamp stays, so that the pose is rejected and counted
        return arrival

    def set_release_refused(self, refused: bool, stamp: float) -> None:
        """Tell whether the controller's release interlock holds the gripper closed now.

        ``stamp`` (s, the clock of :meth:`tick`) is when this became so. A release that has
        begun but is refused for ``release_block_time`` while the hand is away is reversed to
        its offer instead of ending at home with the object still in the gripper.
        """
        if not math.isfinite(stamp):
            raise ValueError(f'stamp: expected a finite time, got {stamp!r}')
        if not refused:
            self._refused_since = None
        elif self._refused_since is None:
            self._refused_since = float(stamp)

    @property
    def release_refused(self) -> bool:
        """Return whether the controller last said its release interlock holds the gripper."""
        return self._refused_since is not None

    def set_cue_config(self, cue_config: CueConfig) -> None:
        """Replace the cue thresholds (run-time parameter change)."""
        self.cue_estimator.set_config(cue_config)

    def set_gain(self, name: str, value: float) -> None:
        """Set one mapping gain (run-time parameter change); MappingError for a bad one."""
        self.mapping.set_gain(name, value)

    # --- stepping -----------------------------------------------------------------------------
    def inputs(self, now: float) -> Tuple[Dict[str, float], np.ndarray, np.ndarray]:
        """Return ``(cues, bias per edge, greediness per state)`` at time ``now`` (s)."""
        cues, bias, greed, _ = self._inputs(now)
        return cues, bias.copy(), greed.copy()

    def _inputs(self, now: float) -> Tuple[Dict[str, float], np.ndarray, np.ndarray, bool]:
        """Return the inputs and whether they changed since the last call (cached arrays).

        The discrete baseline reads its cues as conditions: each is 1 at or above
        ``fsm_cue_threshold`` and 0 below (0 turns this off), as a state machine's guards would.
        """
        cues = self.cue_estimator.cues(now)
        seen = cues
        if self._guard_threshold > 0.0:
            th = self._guard_threshold
            seen = {k: (1.0 if v >= th else 0.0) for k, v in cues.items()}
        self._check_blocked(now, cues)
        done = self.handovers >= self.config.max_handovers
        latched, blocked = self.release_latched, self.release_blocked
        committed = self._commits(now, seen)
        key = (tuple(seen.values()), tuple(self.mapping.gains.values()), done, latched, blocked,
               committed)
        changed = key != self._inputs_key
        if changed:
            self._inputs_key = key
            bias, greed = self.mapping.evaluate(seen, _COMMIT if committed else None)
            if latched:
                greed[self._home_index] = self.config.release_greediness
            elif blocked:
                greed[self._home_index] = self.config.blocked_greediness
            if done:
                bias[self._start_edges] = 0.0
                greed[self._start_targets] = self.config.done_greediness
            self._inputs_value = (bias, greed)
        return (cues, *self._inputs_value, changed)

    def _commits(self, now: float, seen: Dict[str, float]) -> bool:
        """Return whether ``fsm_timeout`` commits to the preferred hand now (see the class)."""
        if self.behaviour != 'fsm_timeout':
            return False
        waiting = (self._dominant == self._holding and seen['readiness'] >= 0.5
                   and seen['extension_left'] < 0.5 and seen['extension_right'] < 0.5)
        if not waiting:
            self._waiting_since = None
            return False
        if self._waiting_since is None:
            self._waiting_since = float(now)
        return now - self._waiting_since >= self.config.fsm_commit_timeout

    def tick(self, now: float, dt: Optional[float] = None) -> PSMOutputs:
        """Compute the cues at ``now``, map them to B and g, advance the PSM by ``dt`` (s).

        ``dt`` defaults to the time since the last tick (0 on the first tick and when the clock
        went back); it is clipped to ``[0, max_dt]``, and a non-positive ``dt`` only refreshes
        the inputs.
        """
        if not math.isfinite(now):
            raise ValueError(f'now: expected a finite time, got {now!r}')
        went_back = self.now is not None and now < self.now
        if dt is None:
            dt = 0.0 if self.now is None else max(float(now) - self.now, 0.0)
        if not math.isfinite(dt):
            raise ValueError(f'dt: expected a finite number, got {dt!r}')
        self.now = float(now)
        self._apply_received(math.inf if went_back else self.now)
        cues, bias, greed, changed = self._inputs(now)
        if changed:
            self._bias_matrix[self._succ, self._pred] = bias
            # = set_bias(self._bias_matrix) and set_greediness(greed), without the matrix
            self.psm.set_inputs(bias, greed)
        dt = min(float(dt), self.max_dt)
        psm = self.psm
        tempo = self.tempo(self.now)
        if dt > 0.0 and tempo > 0.0:
            psm.step(dt * tempo)
        lam, phi, st = psm.outputs()
        if self.exact_phase_velocity:
            dphi = psm.edge_phase_velocities * tempo
        elif dt > 0.0 and self._prev_phi is not None:
            dphi = (phi - self._prev_phi) / dt
        else:
            dphi = np.zeros_like(phi)
        if dt > 0.0:
            self._prev_phi = phi
        cells = self.__dict__.get('_tick_cells')
        if cells is None or cells[0] is not self._succ:
            # flat positions j * n + i of the edges [succ, pred] in an n x n matrix
            cells = (self._succ, self._succ * len(self.states) + self._pred)
            self._tick_cells = cells
        i = int(st.argmax())
        if lam.size and float(lam.max()) > float(st[i]):
            e = int(lam.argmax())
            dominant = ('transition', self.edge_names[e], float(lam[e]), float(phi[e]))
        else:
            dominant = ('state', self.states[i], float(st[i]), None)
        self._count(dominant)
        self._dominant = dominant[1]
        return PSMOutputs._of(
            t=float(psm.t), now=float(now),
            cues=np.array([cues[k] for k in CUE_NAMES]), bias=bias.copy(),
            greediness=greed.copy(), edge_activations=lam, edge_phases=phi,
            edge_phase_velocities=dphi, state_activations=st, dominant=dominant,
            handovers=self.handovers, last_handover=self.last_handover, cells=cells[1])

    def _check_blocked(self, now: float, cues: Dict[str, float]) -> None:
        """Turn a latched release the interlock refuses into a blocked one, or end a block.

        Blocked: the release was latched, the interlock has refused to open the gripper for
        ``release_block_time`` and the hand of that side is not at the gripper (contact < 0.5).
        A handover already counted for it is taken back. The block ends once that hand is at the
        gripper again (the mapping then drives the release anew) or, in :meth:`_count`, once
        the machine has settled back in the offer (activation 0.99) or gone elsewhere.
        """
        side = self._latched_side
        if side is None:
            return
        contact = cues.get(self._release_contact[side], 0.0)
        if self.release_latched and self._refused_since is not None:
            if now - self._refused_since >= self.config.release_block_time and contact < 0.5:
                self.release_latched = False
                self.release_blocked = True
                self.blocked_releases += 1
                if self._counting:
                    self._counting = False
                    self.handovers -= 1
                    self.last_handover = self._previous_handover
        elif self.release_blocked and contact >= 0.5:
            self.release_blocked = False

    def _count(self, dominant: Sequence[Any]) -> None:
        """Count a handover once per run of a dominant release transition past count_phase.

        Also latches a begun release (dominant past ``release_latch_phase``) until it has
        settled in ``home`` (activation 0.99) or another transition or state dominates. A
        blocked release (:meth:`_check_blocked`) is neither latched nor counted while it is
        reversed.
        """
        kind, name, act, phase = dominant
        if kind == 'transition' and name in self._release_edges:
            if self.release_blocked:
                return  # reversing to the offer: neither latched nor counted
            if phase is not None and phase >= self.config.release_latch_phase:
                self.release_latched = True
                self._latched_side = self._release_edges[name]
            if not self._counting and phase is not None and phase >= self.config.count_phase:
                self._counting = True
                self._previous_handover = self.last_handover
                self.handovers += 1
                self.last_handover = self._release_edges[name]
        else:
            self._counting = False
            if not (kind == 'state' and name == self._latched_side and act < 0.99):
                self.release_blocked = False  # back at the offer (settled), or elsewhere
            if not (kind == 'state' and name == self.config.home and act < 0.99):
                self.release_latched = False
