"""The reactive person: watches the robot, reads where it is heading, and offers a hand (numpy).

A person stage like :class:`~sim_bridge.person.PersonPlayer` (same ``sample``, same body model
and perception), whose hands are its own: it sees what the robot publishes, the TCP pose and
the PSM's dominant state, each after its ``reaction_time``, and decides with its
:class:`~sim_bridge.profile.PersonProfile`:

1. It becomes *ready* when it sees the robot hold the object (the dominant state or transition
   is ``holding`` or starts from it, or is an offer); from there a
   :class:`~sim_bridge.observer.GoalObserver` reads the TCP's path towards the two handover
   points, in front of its hands.
2. A ``leader`` then offers its hand (its preference, or a hand drawn from the seed) at once. A
   ``follower`` or ``undecided`` person waits: once the observer's belief in a hand reaches
   ``belief_threshold`` it offers that hand (it follows the robot); once its ``patience`` is over
   it offers its own.
3. With a hand out, it changes to the other hand if the robot visibly heads there
   (``yield_belief``), at most twice, and with probability ``change_of_mind`` once of its own
   accord; each change starts the observer anew. Once the gripper has stopped within
   ``meet_distance`` of the offered hand (it is presented), the hand moves to meet it (under
   the object it holds), at the speed of a reach; once there it stays, also while the gripper
   opens and leaves (it has the object). It stops deciding once it sees the robot release (an
   ``offer_* -> home``).

Hands move with minimum-jerk profiles of ``motion_time`` from where they are. The decisions,
with their times, are kept in :attr:`ReactivePerson.decisions`. The person is deterministic for
its scenario and seed, whatever order the robot's messages of one instant arrive in.
"""

from __future__ import annotations

import collections
import dataclasses
from typing import Deque, List, Optional, Sequence, Tuple

import numpy as np

from sim_bridge.observer import GoalObserver
from sim_bridge.person import hand_position, PersonPlayer, person_state, PersonState, poses_of
from sim_bridge.scenario import Scenario

__all__ = ['HANDS', 'PALM_BELOW_GRIPPER', 'Decision', 'ReactivePerson', 'holds_object',
           'releases', 'person_stage']

HANDS = ('left', 'right')
#: m: a hand meeting the gripper holds its palm this far below the gripper's TCP.
PALM_BELOW_GRIPPER = 0.05
#: at most this many changes of hand to follow the robot
_MAX_YIELDS = 2
#: m/s: a gripper slower than this is presented, still, and the hand may move to meet it
_STILL = 0.05
#: m: a hand this close to where it meets the gripper has met it (and stays)
_MET = 0.005
#: s: a change of mind comes this long after the hand is out (uniform in the interval)
_CHANGE_DELAY = (0.5, 2.0)


def holds_object(dominant: str) -> bool:
    """Return True if the PSM's dominant state or transition shows the robot holding the object."""
    return dominant == 'holding' or dominant.startswith('holding->') or \
        (dominant.startswith('offer_') and not releases(dominant))


def releases(dominant: str) -> bool:
    """Return True if the dominant transition is a release (``offer_* -> home``)."""
    return dominant.startswith('offer_') and dominant.endswith('->home')


@dataclasses.dataclass(frozen=True)
class Decision:
    """One decision of the person: from ``t`` (s, timeline) on it offers ``hand``, for ``reason``.

    ``reason`` is ``lead`` (a leader's own hand), ``follow`` (the hand the robot heads to),
    ``patience`` (its own hand, after waiting), ``yield`` (changed to the robot's hand) or
    ``change_of_mind``.
    """

    t: float
    hand: str
    reason: str


@dataclasses.dataclass
class _Move:
    """A minimum-jerk change of one hand's extension from ``e0`` at ``t0`` to ``e1`` in ``T``."""

    t0: float
    e0: float
    e1: float
    duration: float

    def at(self, t: float) -> float:
        """Return the extension at time t."""
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        return self.e0 + (self.e1 - self.e0) * s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)


class ReactivePerson(PersonPlayer):
    """The person stage of a ``person.model: reactive`` scenario (see the module docstring).

    Parameters are those of :class:`~sim_bridge.person.PersonPlayer`; the profile is the
    scenario's. The robot's messages come in through :meth:`see_tcp` and :meth:`see_state`.
    """

    #: the system hands it what the robot publishes
    watches_robot = True

    def __init__(self, scenario: Scenario, seed: Optional[int] = None,
                 rate: Optional[float] = None, start_ns: Optional[int] = None) -> None:
        """Create the person, not ready yet, both hands at its sides."""
        super().__init__(scenario, seed, rate, start_ns)
        self.profile = scenario.profile
        self.restart()

    def restart(self) -> None:
        """Start the person over: hands at the sides, nothing seen, nothing decided."""
        super().restart()
        p = self.profile
        rng = np.random.default_rng([self.seed, 1])  # the decisions' own stream
        drawn = HANDS[int(rng.integers(2))]
        #: the hand it offers when it leads
        self.own = drawn if p.preference == 'none' else p.preference
        changes = rng.random() < p.change_of_mind
        delay = float(rng.uniform(*_CHANGE_DELAY))
        self._change_delay = delay if changes else None
        self._moves = {hand: _Move(0.0, 0.0, 0.0, p.motion_time) for hand in HANDS}
        self._meet = {hand: np.zeros(3) for hand in HANDS}
        #: the hand that has met the gripper (it stays there), or None
        self.met: Optional[str] = None
        self._seen: Deque[Tuple[float, str, object]] = collections.deque()
        self.observer = GoalObserver(HANDS, p.rationality)
        self.tcp: Optional[np.ndarray] = None
        self._tcp_t = 0.0
        #: m/s: the speed of the gripper as last seen
        self.tcp_speed = 0.0
        #: timeline time (s) it saw the robot hold the object, or None
        self.ready_at: Optional[float] = None
        self.choice: Optional[str] = None
        self.offered_at: Optional[float] = None
        self.released = False
        self.yields = 0
        self.changed_mind = False
        self.decisions: List[Decision] = []
        self._last_t: Optional[float] = None

    # --- what the person sees -----------------------------------------------------------------
    def see_tcp(self, pos: Sequence[float], stamp_ns: int) -> None:
        """Take the robot's TCP position (m) published at clock time ``stamp_ns``."""
        self._see(stamp_ns, 'tcp', np.array(pos, dtype=float))

    def see_state(self, dominant: str, stamp_ns: int) -> None:
        """Take the PSM's dominant state or transition published at clock time ``stamp_ns``."""
        self._see(stamp_ns, 'state', str(dominant))

    def _see(self, stamp_ns: int, kind: str, value: object) -> None:
        """Queue one observation until the reaction time has passed (before the start: dropped)."""
        if self.start_ns is None or stamp_ns < self.start_ns:
            return
        self._seen.append(((stamp_ns - self.start_ns) * 1e-9, kind, value))

    # --- the person stage ---------------------------------------------------------------------
    def sample(self, now_ns: int):
        """Return ``(t, poses)`` as :meth:`PersonPlayer.sample`, after deciding at ``t``."""
        t = self.timeline_time(now_ns)
        self._advance(t)
        return super().sample(now_ns)

    def state_at(self, t: float) -> PersonState:
        """Return the person at timeline time t (s): the torso's timeline, its own hands."""
        s = person_state(self.scenario, t)
        return dataclasses.replace(s, left=self._moves['left'].at(t),
                                   right=self._moves['right'].at(t))

    def true_poses(self, t: float):
        """Return the true body poses at t (s), a hand that meets the gripper moved there."""
        torso, quat, left, right = poses_of(self.state_at(t))
        return torso, quat, left + self._meet['left'], right + self._meet['right']

    def goals(self, t: float) -> dict:
        """Return where the gripper would hand over to each hand, ``{hand: (3,)}`` at t."""
        s = person_state(self.scenario, t)
        reach = self.profile.reach
        return {hand: hand_position(s.x, s.y, s.yaw, reach, hand)
                + np.array([0.0, 0.0, PALM_BELOW_GRIPPER]) for hand in HANDS}

    def belief(self, t: float) -> dict:
        """Return the observer's ``{hand: probability}`` that the robot heads to it, at t."""
        return self.observer.belief(self.goals(t))

    # --- deciding -----------------------------------------------------------------------------
    def _advance(self, t: float) -> None:
        """Take in what has been seen a reaction time before t, then decide and move at t."""
        cutoff = t - self.profile.reaction_time
        seen = self._seen
        while seen and seen[0][0] <= cutoff:
            stamp, kind, value = seen.popleft()
            if kind == 'tcp':
                if self.tcp is not None and stamp > self._tcp_t:
                    moved = float(np.linalg.norm(value - self.tcp))
                    self.tcp_speed = moved / (stamp - self._tcp_t)
                self.tcp, self._tcp_t = value, stamp
                self.observer.see(value)
            elif releases(value):
                self.released = True
            elif self.ready_at is None and holds_object(value):
                self.ready_at = t
        if self.ready_at is not None and self.observer.start is None and self.tcp is not None:
            self.observer.begin(self.tcp)
        if self.ready_at is not None and not self.released:
            self._decide(t)
        self._meet_gripper(t)
        self._last_t = t

    def _decide(self, t: float) -> None:
        """Offer, follow, yield or change its mind at t (see the module docstring)."""
        p = self.profile
        belief = self.belief(t)
        if self.choice is None:
            if p.role == 'leader':
                self._offer(t, self.own, 'lead')
                return
            lead = max(HANDS, key=lambda h: belief[h])
            if self.observer.start is not None and belief[lead] >= p.belief_threshold:
                self._offer(t, lead, 'follow')
            elif t - self.ready_at >= p.patience:
                self._offer(t, self.own, 'patience')
            return
        other = _other(self.choice)
        if p.firmness < 1.0 and self.yields < _MAX_YIELDS and belief[other] >= p.yield_belief:
            self.yields += 1
            self._offer(t, other, 'yield')
        elif (self._change_delay is not None and not self.changed_mind
              and t - self.offered_at >= p.motion_time + self._change_delay):
            self.changed_mind = True
            self._offer(t, other, 'change_of_mind')

    def _offer(self, t: float, hand: str, reason: str) -> None:
        """Move ``hand`` out and the other one back, from where they are; watch anew."""
        duration = self.profile.motion_time
        for side, target in ((hand, self.profile.reach), (_other(hand), 0.0)):
            self._moves[side] = _Move(t, self._moves[side].at(t), target, duration)
        self._meet[_other(hand)] = np.zeros(3)
        self.met = None
        self.choice = hand
        self.offered_at = t
        self.decisions.append(Decision(t, hand, reason))
        if self.tcp is not None:
            self.observer.begin(self.tcp)

    def _meet_gripper(self, t: float) -> None:
        """Move an offered hand that is out towards the gripper once it is near (rate-limited)."""
        hand, p = self.choice, self.profile
        if hand is None or self.tcp is None or self._last_t is None or p.meet_distance <= 0.0:
            return
        if self.met == hand:
            return  # it has met the gripper: it stays, whatever the gripper does now
        if t < self.offered_at + p.motion_time:
            return  # still moving out
        nominal = poses_of(self.state_at(t))[2 if hand == 'left' else 3]
        palm = self.tcp - np.array([0.0, 0.0, PALM_BELOW_GRIPPER])
        wanted = palm - nominal
        if float(np.linalg.norm(wanted)) > p.meet_distance or self.tcp_speed > _STILL:
            wanted = np.zeros(3)  # the gripper is not near or still moving: hold the hand out
        step = wanted - self._meet[hand]
        most = p.reach * 0.4 / p.motion_time * (t - self._last_t)  # the speed of a reach
        size = float(np.linalg.norm(step))
        if size > most > 0.0:
            step *= most / size
        self._meet[hand] = self._meet[hand] + step
        if float(np.linalg.norm(wanted)) > 0.0 and \
                float(np.linalg.norm(wanted - self._meet[hand])) <= _MET:
            self.met = hand


def _other(hand: str) -> str:
    """Return the other hand."""
    return 'right' if hand == 'left' else 'left'


def person_stage(scenario: Scenario, seed: Optional[int] = None, rate: Optional[float] = None,
                 start_ns: Optional[int] = None) -> PersonPlayer:
    """Return the person stage of a scenario: its ``person.model``'s player, built alike."""
    cls = ReactivePerson if scenario.model == 'reactive' else PersonPlayer
    return cls(scenario, seed, rate=rate, start_ns=start_ns)
