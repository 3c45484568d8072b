"""The handover controller core: Λ/Φ → mixed ProMPs and state goals → limit-filtered commands.

Every tick the components of the graph (state goals on the diagonal of Λ, transition ProMPs at
their phase) are mixed by the normalised activations (see :mod:`handover_node.motion.mixer`),
the result is clipped into the joint limits and tracked by the jerk-limited :class:`LimitFilter`.
The offer states follow the perceived hands: their goal and the ProMPs into (phase 1) and out
of (phase 0) them are conditioned on the IK of ``hand + (0, 0, tcp_offset)``, gripper pointing
down (on the default offer pose while no hand is perceived). A robot that has gone far enough to
an offer before the person's hand comes out leads: that offer holds for the hand to come
(``HandConfig``). No ROS.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from handover_node.motion.kinematics import DOWN, IKStatus, PandaKinematics
from handover_node.motion.limits import JointLimits, LimitFilter
from handover_node.motion.mixer import mix_unchecked
from handover_node.motion.config import MotionConfig
from handover_node.motion.library import MotionLibrary
from handover_node.motion.promp import ProMP
from handover_node.motion.tempo import TempoGovernor
from handover_node.robot import GRIPPER_MAX_OPENING

__all__ = ['ControllerOutput', 'HandoverController']


@dataclasses.dataclass(frozen=True)
class ControllerOutput:
    """One tick's command.

    Attributes
    ----------
    q_cmd, dq_cmd, ddq_cmd : ndarray, shape (7,)
        Commanded joint position (rad), velocity, acceleration of the limit filter.
    gripper : float
        Finger opening per finger (m).
    mixed_mean, mixed_velocity : ndarray, shape (7,)
        The mixer's target before the limit filter (NaN when holding).
    components : dict of str to float
        Normalised weight of every active component (empty when holding).
    held : bool
        True when the tick decelerated to a hold (stale or invalid input).
    tempo : float
        The tempo asked of the phase for the next ticks (see :mod:`handover_node.motion.tempo`).

    """

    q_cmd: np.ndarray
    dq_cmd: np.ndarray
    ddq_cmd: np.ndarray
    gripper: float
    mixed_mean: np.ndarray
    mixed_velocity: np.ndarray
    components: dict[str, float]
    held: bool
    tempo: float = 1.0


@dataclasses.dataclass
class _Hand:
    state: str
    side: str
    default_q: np.ndarray
    q: np.ndarray
    position: np.ndarray | None = None      # perceived hand (m) or None
    solved_at: np.ndarray | None = None     # hand position of the last IK
    last_time: float = -np.inf
    status: str = 'default'
    settled: bool = True
    offered: bool = True                    # the person offers this hand (cues), or no cues yet
    ready_peak: float = 0.0                 # highest readiness since the hand came out
    default_point: np.ndarray | None = None  # the hand position the default offer pose is for
    came_out: bool = False                  # offered since the last tick (the lead is decided)
    lead_until: float = -np.inf             # controller time (s) the offer leads until
    velocity: np.ndarray | None = None      # perceived hand velocity (m/s), None: not known
    seen_at: float = -np.inf                # controller time (s) the position last changed
    track: list = dataclasses.field(default_factory=list)  # recent (time, position) changes


#: m: an opening the interlock holds back counts as a refused release from this size on, and
#: fingers this much wider than commanded are held apart by the object
RELEASE_REQUEST_MIN = 1e-3
#: The longest time (s) one tick's gripper step may make up for (missed ticks, not a stall).
GRIPPER_CATCH_UP = 0.1
#: s: a hand's velocity is its displacement over the newest span of its perceived positions
#: at least this long (four frames at 30 Hz: the noise of one position weighs a quarter)
HAND_VELOCITY_BASELINE = 0.1
#: s: a hand whose perceived position has not changed for this long is at rest (velocity None),
#: and changes further apart than this start a new track
HAND_VELOCITY_STALE = 0.1


class HandoverController:
    """Mix the graph's motion components by Λ and filter them into Panda joint commands.

    Parameters
    ----------
    config : MotionConfig
    states : list of str
        State names in graph order (index i of Λ[i, i]).
    transitions : list of (str, str)
        Edges ``(from, to)``; Λ[j, i] is the activation of ``states[i] → states[j]``.
    library : MotionLibrary, optional
        Learned primitives (learned from ``config`` when None, about 0.4 s).
    kinematics : PandaKinematics, optional
        Shared kinematics (built with the configured margin when None).

    """

    def __init__(self, config: MotionConfig, states: list[str],
                 transitions: list[tuple[str, str]], library: MotionLibrary | None = None,
                 kinematics: PandaKinematics | None = None) -> None:
        self.config = config
        self.kin = kinematics or PandaKinematics(config.limits.position_margin)
        self.library = library or MotionLibrary.learn(config, self.kin)
        self.states = list(states)
        self.n = len(self.states)
        idx = {s: i for i, s in enumerate(self.states)}
        for s in self.states:
            if s not in config.states:
                raise ValueError(f'state {s!r} of the graph has no entry in the motion config')
        self._edges: list[tuple[str, int, int]] = []
        for src, dst in transitions:
            name = f'{src}->{dst}'
            if src not in idx or dst not in idx:
                raise ValueError(f'transition {name!r} names a state not in the graph')
            if name not in self.library.primitives or name not in config.transitions:
                raise ValueError(f'no ProMP for transition {name!r}')
            self._edges.append((name, idx[dst], idx[src]))
        self._prims: dict[str, ProMP] = dict(self.library.primitives)
        self._goals = {s: self.library.state_goals[s].copy() for s in self.states}
        self._hands: dict[str, _Hand] = {}
        offset = np.array([0.0, 0.0, config.hand.tcp_offset])
        for s in self.states:
            spec = config.states[s]
            if spec.hand is not None:
                q0 = self._goals[s].copy()
                point = self.kin.fk(q0)[0] - offset
                self._hands[spec.hand] = _Hand(s, spec.hand, q0, q0.copy(), default_point=point)
        self.dt = 1.0 / config.command_rate
        limits = JointLimits.franka(config.limits)
        self.filter = LimitFilter(limits, self.dt, config.limits)
        self.tempo = TempoGovernor(config.tempo, limits.v_max, self.dt, limits.a_max)
        mc = config.mixer
        self._goal_cov = mc.goal_std ** 2 * np.eye(7)
        self._min_var = mc.min_std ** 2
        self._regularised = mc.method == 'regularised'
        self._via_var = config.hand.via_std ** 2
        self._pending: dict[str, tuple[float, np.ndarray, bool]] = {}
        self._reach_cells: dict[str, list[tuple[int, int]]] = {
            h.state: [(j, i) for _, j, i in self._edges if self.states[j] == h.state]
            for h in self._hands.values()}
        # the primitives into and out of every offer start conditioned on its default pose: a
        # release from an offer that waits there must start where the arm is
        for hand in self._hands.values():
            self._apply_hand(hand, hand.default_q)
        while self._pending:
            self._run_pending()
        self._time = 0.0
        self._gripper = config.gripper.open
        self._gripper_measured: float | None = None
        self._object = False        # an object was detected between the fingers, not released
        self._object_opening = 0.0  # m: the opening the object last held the fingers at
        self._gripper_before = self._gripper  # the command of the tick before (m)
        self.release_blocked = 0    # ticks the release interlock kept the gripper from opening
        #: the last tick's gripper command asked to open (by more than RELEASE_REQUEST_MIN), the
        #: object still held the fingers apart, and the release interlock held the gripper
        self.release_refused = False
        self.rejected = 0

    # ------------------------------------------------------------------ inputs
    def reset(self, q_measured: np.ndarray, dq_measured: np.ndarray | None = None,
              gripper: float | None = None, ddq: np.ndarray | None = None) -> None:
        """Start the command stream at the measured joint state (never jump to a target).

        ``ddq`` (default 0) lets a new core continue a previous command stream seamlessly.
        """
        self.filter.reset(q_measured, dq_measured, ddq)
        g = self.config.gripper.open if gripper is None else float(gripper)
        if not np.isfinite(g):
            g = self.config.gripper.open
        self._gripper = min(max(g, 0.0), GRIPPER_MAX_OPENING)
        self._gripper_before = self._gripper

    def set_hand_positions(self, left: np.ndarray | None = None,
                           right: np.ndarray | None = None) -> None:
        """Set the perceived hand positions (3,) in ``panda_link0`` (None: not perceived)."""
        for side, pos in (('left', left), ('right', right)):
            if side not in self._hands:
                continue
            if pos is None:
                self._hands[side].position = None
                continue
            p = np.asarray(pos, dtype=float).reshape(-1)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise ValueError(f'{side} hand position must be a finite (3,) vector, got {pos}')
            self._track_hand(self._hands[side], p)

    def _track_hand(self, hand: _Hand, p: np.ndarray) -> None:
        """Take a perceived position; estimate the hand's velocity from its changes.

        The displacement over the newest span of changes at least HAND_VELOCITY_BASELINE long
        (or the longest there is), per second; a position given again each tick is no change.
        """
        if hand.position is None or np.any(p != hand.position):
            now = self._time
            if hand.position is None or now - hand.seen_at > HAND_VELOCITY_STALE:
                hand.track = []
            hand.track.append((now, p.copy()))
            older = [k for k, (t, _) in enumerate(hand.track) if now - t >= HAND_VELOCITY_BASELINE]
            first = older[-1] if older else 0
            del hand.track[:first]
            t0, p0 = hand.track[0]
            hand.velocity = (p - p0) / (now - t0) if now > t0 else None
            hand.seen_at = now
        hand.position = p.copy()

    def _hand_velocity(self, hand: _Hand) -> np.ndarray | None:
        """Return the hand's velocity (m/s) if known and recent, else None (at rest or lost)."""
        if hand.velocity is None or self._time - hand.seen_at > HAND_VELOCITY_STALE:
            return None
        return hand.velocity

    def set_cues(self, cues: Mapping[str, float]) -> None:
        """Take psm_node's cues: which hands the person offers (``hand.follow_min_*``).

        Uses ``readiness`` and ``extension_left`` / ``extension_right`` (in [0, 1]); a hand
        not offered (see HandConfig) keeps its last offer goal instead of following the
        perceived hand. Missing names leave that side as it was; a non-finite value raises
        ValueError.
        """
        hc = self.config.hand
        ready = cues.get('readiness')
        for side, hand in self._hands.items():
            ext = cues.get(f'extension_{side}')
            if ext is None or ready is None:
                continue
            if not (math.isfinite(ext) and math.isfinite(ready)):
                raise ValueError(f'cues: expected finite readiness and extension_{side}, got '
                                 f'{ready!r}, {ext!r}')
            was = hand.offered
            if ext >= hc.follow_min_extension:
                hand.ready_peak = max(hand.ready_peak, ready)
                hand.offered = ready >= hand.ready_peak - hc.follow_readiness_drop
            else:
                hand.ready_peak, hand.offered = 0.0, False
            if hand.offered and not was:
                hand.came_out = True

    def set_measured_gripper(self, opening: float | None) -> None:
        """Set the measured finger opening (m per finger; None: unknown, interlock off)."""
        if opening is None or not math.isfinite(opening):
            self._gripper_measured = None
        else:
            self._gripper_measured = float(opening)

    @property
    def holding_object(self) -> bool:
        """Tell whether an object is held (fingers held wider than commanded, not yet reopened)."""
        return self._object

    def _update_object(self) -> None:
        m, gc = self._gripper_measured, self.config.gripper
        cmd, rising = self._gripper, self._gripper > self._gripper_before
        self._gripper_before = cmd
        if m is None:
            self._object = False
        elif m > cmd + gc.grasp_detect and (self._object or (
                not rising and cmd < gc.open - gc.grasp_detect)):
            # held apart: an object in the fingers, or one they are closing on (an opening
            # gripper grasps nothing: fingers pushed apart then are the hand taking the object)
            self._object = True
            self._object_opening = m
        elif cmd >= min(self._object_opening + gc.grasp_detect, gc.open - 1e-6):
            self._object = False  # the fingers have let go of it (see GripperConfig)

    def _hand_distance(self, tcp: np.ndarray) -> float | None:
        """Return the distance (m) from ``tcp`` to the nearest perceived hand (None: none)."""
        hands = [h.position for h in self._hands.values() if h.position is not None]
        if not hands:
            return None
        return min(float(np.linalg.norm(tcp - p)) for p in hands)

    def _release_allowed(self, hand_distance: float | None) -> bool:
        """Return whether the gripper may open now (release interlock, see GripperConfig).

        ``hand_distance`` is the TCP's distance to the nearest hand if this tick knows it
        already (None: computed here from the commanded joints).
        """
        gc = self.config.gripper
        if gc.release_radius <= 0.0 or not self._object:
            return True
        if hand_distance is None:
            hand_distance = self._hand_distance(self.kin.fk(self.filter.p)[0])
        return hand_distance is not None and hand_distance <= gc.release_radius

    @property
    def offer_joints(self) -> dict[str, np.ndarray]:
        """Return the joint goal of each hand side (IK of the hand, or the default offer pose)."""
        return {s: h.q.copy() for s, h in self._hands.items()}

    @property
    def hand_status(self) -> dict[str, str]:
        """Per side: 'default', 'converged', 'unreachable' or 'failed' (last IK outcome).

        'failed' means the bounded online solve has not settled yet: it continues, warm started,
        on the next hand update.
        """
        return {s: h.status for s, h in self._hands.items()}

    # ------------------------------------------------------------------ hands
    def _progress(self, lam: np.ndarray, phi: np.ndarray, state: str) -> float:
        """Return how far the arm has gone to ``state``: Λ of it plus Λ·Φ of the edges into it."""
        i = self.states.index(state)
        gone = float(lam[i, i])
        for j, k in self._reach_cells[state]:
            gone += float(lam[j, k]) * min(max(float(phi[j, k]), 0.0), 1.0)
        return gone

    def _decide_leads(self, lam: np.ndarray, phi: np.ndarray) -> None:
        """For a hand just offered: lead (hold the offer) if the arm had gone far enough to it."""
        hc = self.config.hand
        for hand in self._hands.values():
            if hand.came_out:
                hand.came_out = False
                if hc.lead_patience > 0.0 and \
                        self._progress(lam, phi, hand.state) >= hc.lead_progress:
                    hand.lead_until = self._time + hc.lead_patience

    def _leads(self, hand: _Hand) -> bool:
        """Return whether ``hand``'s offer holds for the person's hand to come (HandConfig)."""
        if self._time >= hand.lead_until or hand.position is None:
            return False
        point = hand.default_point if hand.solved_at is None else hand.solved_at
        if float(np.linalg.norm(hand.position - point)) > self.config.hand.lead_radius:
            hand.lead_until = -np.inf  # the hand is elsewhere: follow it from now on
            return False
        return True

    def _update_hands(self) -> None:
        hc = self.config.hand
        for hand in self._hands.values():
            if hand.position is None:
                if hand.solved_at is not None:
                    hand.solved_at, hand.status = None, 'default'
                    self._apply_hand(hand, hand.default_q)
                continue
            if hand.solved_at is not None and hand.settled and \
                    np.linalg.norm(hand.position - hand.solved_at) <= hc.min_move:
                continue
            if not hand.offered and hand.settled:
                continue  # hold the goal where the hand was last offered (or the default)
            if hand.settled and self._leads(hand):
                continue  # the robot leads: its offer waits for the hand to come
            if self._time - hand.last_time < hc.min_interval:
                continue
            goal = hand.position
            start = hand.default_point if hand.solved_at is None else hand.solved_at
            offset = np.array([0.0, 0.0, hc.tcp_offset])
            velocity = self._hand_velocity(hand)
            if hc.max_speed > 0.0:
                # the goal moves towards the hand at most max_speed (see HandConfig), from the
                # default offer pose on the first solve
                delta = goal - start
                dist = float(np.linalg.norm(delta))
                speed = hc.max_speed
                if hc.catch_up > 0.0 and velocity is not None:
                    speed = min(speed, float(np.linalg.norm(velocity)) + hc.catch_up)
                # (time since the last solve, at most one solve interval: a goal that rested or
                # was held for a while must not jump when the hand starts to move)
                step = speed * self.tempo.tempo * min(self._time - hand.last_time,
                                                      max(hc.min_interval, self.dt))
                if dist > step:
                    goal = start + delta * (step / dist)
            if hc.wait_speed > 0.0 and velocity is not None:
                goal = self._wait_for(hand, velocity, start, goal, offset)
            target = goal + offset
            # Continue an unsettled solve from where it stopped; otherwise seed from the default
            # offer pose: chaining seeds through far (unreachable) hand positions drifted into
            # another IK branch, a joint-space detour of ~1 rad through the reach.
            continuing = hand.solved_at is not None and not hand.settled
            seed = hand.q if continuing else hand.default_q
            # a bounded number of iterations per tick: an unsettled solve continues next time
            res = self.kin.solve(target, DOWN, q_seed=seed, max_iter=30)
            hand.solved_at, hand.last_time = goal.copy(), self._time
            hand.settled = res.status is not IKStatus.FAILED
            hand.status = res.status.value
            self._apply_hand(hand, res.q)

    def _wait_for(self, hand: _Hand, velocity: np.ndarray, start: np.ndarray, goal: np.ndarray,
                  offset: np.ndarray) -> np.ndarray:
        """Return ``goal`` without its move away from the TCP while the hand comes to the TCP.

        A hand within ``hand.lead_radius`` of the goal that comes towards the TCP faster than
        ``hand.wait_speed`` will stop nearer the arm than it is now: a goal moved out to meet
        it would have to come back (see HandConfig).
        """
        hc = self.config.hand
        if float(np.linalg.norm(hand.position - start)) > hc.lead_radius:
            return goal  # a hand far from the goal (out of reach, say) is followed
        tcp = self.kin.fk(self.filter.p)[0]
        to_tcp = tcp - (hand.position + offset)  # from where the TCP meets the hand
        if float(velocity @ to_tcp) <= hc.wait_speed * float(np.linalg.norm(to_tcp)):
            return goal  # not coming towards the TCP faster than wait_speed
        away = start + offset - tcp  # from the TCP to where it goes now
        out = float((goal - start) @ away)
        return goal if out <= 0.0 else goal - away * (out / float(away @ away))

    def _apply_hand(self, hand: _Hand, q: np.ndarray) -> None:
        """Move the offer goal now; queue the re-conditioning of the ProMPs into/out of it.

        One conditioning runs per tick (amortised after the IK tick); a newer request for the
        same primitive replaces a queued one.
        """
        hand.q = q.copy()
        self._goals[hand.state] = q.copy()
        for name, j, i in self._edges:
            if self.states[j] == hand.state:
                self._pending[name] = (1.0, q.copy())
            elif self.states[i] == hand.state:
                self._pending[name] = (0.0, q.copy())

    def _run_pending(self) -> None:
        if not self._pending:
            return
        name = next(iter(self._pending))
        z, q = self._pending.pop(name)
        self._prims[name] = self.library.primitives[name].condition(z, q, self._via_var)

    # ------------------------------------------------------------------ ticks
    def _check_matrix(self, m: np.ndarray | None, name: str) -> np.ndarray | None:
        if m is None:
            return None
        a = np.asarray(m, dtype=float)
        if a.shape != (self.n, self.n):
            raise ValueError(f'{name} must be ({self.n}, {self.n}), got {a.shape}')
        return a

    def tick(self, activations: np.ndarray, phases: np.ndarray,
             phase_velocities: np.ndarray | None = None,
             dt: float | None = None, elapsed: float | None = None) -> ControllerOutput:
        """One command tick from Λ (n, n), Φ (n, n) and optionally dΦ/dt (n, n).

        Non-finite Λ or Φ, or no positive activation, make the tick a :meth:`hold` (counted in
        ``rejected``). ``dt`` must be the command period ``1 / command_rate`` if given.
        ``elapsed`` is the time since the last tick (s; more than a period after missed ticks):
        the gripper moves at its rate over that time (at most :data:`GRIPPER_CATCH_UP`), so
        that it keeps pace with the PSM's phases, which run on the clock; the arm's limit filter
        steps one period per tick whatever the elapsed time.
        """
        if dt is not None and abs(dt - self.dt) > 1e-6 * self.dt:
            raise ValueError(f'dt must be the command period {self.dt} s, got {dt}')
        lam = self._check_matrix(activations, 'activations')
        phi = self._check_matrix(phases, 'phases')
        dphi = self._check_matrix(phase_velocities, 'phase_velocities')
        if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(phi))):
            self.rejected += 1
            return self.hold()
        if dphi is not None and not np.all(np.isfinite(dphi)):
            dphi = None
        self._time += self.dt
        self._decide_leads(lam, phi)
        if self._pending:
            self._run_pending()
        else:
            self._update_hands()
        names, weights, means, covs, vels, grips = [], [], [], [], [], []
        # the governor's acceleration bound needs the path's curvature (states have none)
        accs = [] if self.tempo.cfg.enabled else None
        # Components below min_weight of the total are left out: with the λ^p-regularised
        # mixer their pull is below ~(min_weight)^p times the variance ratio (< 1e-6 rad at
        # 1e-4), far under what the limit filter passes in a tick, and skipping them saves
        # most of the ProMP evaluations of a tick.
        floor = self.config.mixer.min_weight * float(np.sum(lam))
        for i, s in enumerate(self.states):
            w = lam[i, i]
            if w > floor and w > 0:
                names.append(s)
                weights.append(w)
                means.append(self._goals[s])
                covs.append(self._goal_cov)
                vels.append(np.zeros(7))
                if accs is not None:
                    accs.append(np.zeros(7))
                grips.append(self.config.states[s].gripper)
        for name, j, i in self._edges:
            w = lam[j, i]
            if w > floor and w > 0:
                z = min(max(phi[j, i], 0.0), 1.0)
                zdot = 0.0 if dphi is None else dphi[j, i]
                mu, cov, vel = self._prims[name].evaluate(z, zdot)
                names.append(name)
                weights.append(w)
                means.append(mu)
                covs.append(cov)
                vels.append(vel)
                if accs is not None:
                    accs.append(self._prims[name].acceleration(z, zdot))
                grips.append(self.config.transitions[name].gripper.value(z))
        if not names:
            self.rejected += 1
            return self.hold()
        wts = np.array(weights)
        wn = wts / wts.sum()
        res = mix_unchecked(np.array(means), np.array(covs), wn, self._regularised,
                            self._min_var, np.array(vels), self.config.mixer.exponent,
                            None if accs is None else np.array(accs))
        vel = res.velocity
        grip = float(wn @ np.array(grips))
        hand_distance = None
        tempo = 1.0  # the governor off: it never leaves full tempo
        if self.tempo.cfg.enabled:
            # the TCP where the command is, and the velocity the reference gives it
            tcp, tcp_velocity = self.kin.tcp_motion(self.filter.p, vel)
            hand_distance = self._hand_distance(tcp)
            tempo = self.tempo.update(vel, tcp_velocity, hand_distance, elapsed,
                                      res.acceleration)
        self._update_object()
        self.release_refused = False
        if grip > self._gripper and not self._release_allowed(hand_distance):
            # refused: a release asked for a real opening while the object is still in the
            # fingers. The mixed holding goals ask for a fraction of a millimetre now and then,
            # which is not a release. Fingers held apart by more than RELEASE_REQUEST_MIN hold
            # it; fingers that follow a command well inside the object's width hold nothing
            # (the hand has taken it and the retracting arm has left it behind); fingers open
            # to the object's width follow their command either way and are taken to hold it
            # until they have let go of it (_update_object), so that a release stopped there
            # is reported and reversed instead of ending at home with the object.
            m = self._gripper_measured
            self.release_refused = (
                grip > self._gripper + RELEASE_REQUEST_MIN and m is not None
                and (m > self._gripper + RELEASE_REQUEST_MIN
                     or self._gripper >= self._object_opening - RELEASE_REQUEST_MIN))
            grip = self._gripper
            self.release_blocked += 1
        self._rate_limit_gripper(grip, elapsed)
        q, dq, ddq = self.filter.step(res.mean, vel)
        return ControllerOutput(q, dq, ddq, self._gripper, res.mean, vel,
                                dict(zip(names, wn.tolist())), False, tempo)

    def hold(self, dt: float | None = None) -> ControllerOutput:
        """Decelerate to a hold within the limits (stale inputs); the gripper keeps its value."""
        if dt is not None and abs(dt - self.dt) > 1e-6 * self.dt:
            raise ValueError(f'dt must be the command period {self.dt} s, got {dt}')
        self._time += self.dt
        self.release_refused = False
        q, dq, ddq = self.filter.hold()
        nan = np.full(7, np.nan)
        return ControllerOutput(q, dq, ddq, self._gripper, nan, nan, {}, True,
                                self.tempo.tempo)

    def _rate_limit_gripper(self, target: float, elapsed: float | None = None) -> None:
        span = self.dt if elapsed is None else min(max(elapsed, self.dt), GRIPPER_CATCH_UP)
        step = self.config.gripper.rate * span
        g = self._gripper + min(max(target - self._gripper, -step), step)
        self._gripper = min(max(g, 0.0), GRIPPER_MAX_OPENING)
