"""Behaviour of HandoverPSM (cues + mapping + PSM) in lock step, without ROS."""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Callable, Dict, List, Optional

import numpy as np
import pytest
import yaml

from handover_node.decision.cues import CUE_NAMES
from handover_node.decision.config import HandoverConfig, load_handover_config
from handover_node.decision.handover_psm import HandoverPSM, TEMPO_TIMEOUT
from handover_node.errors import ConfigError
from sim_bridge.person import hand_position, TORSO_HEIGHT
from handover_node.quaternions import yaw_to_quat_xyzw
from conftest import REPO

DT = 0.004          # 250 Hz ticks
POSE_PERIOD = 1 / 30.0
Script = Callable[[float], Optional[Dict[str, float]]]


def person(left: float = 0.0, right: float = 0.0, x: float = 1.1, y: float = 0.0,
           yaw: float = math.pi) -> Dict[str, float]:
    """Return one person state."""
    return {'left': left, 'right': right, 'x': x, 'y': y, 'yaw': yaw}


class Run:
    """A lock-step run: the person script at 30 Hz, ticks at 250 Hz, outputs recorded."""

    def __init__(self, behaviour: str = 'psm') -> None:
        """Build a runner from the project configuration."""
        self.psm = HandoverPSM(load_handover_config(REPO / 'config' / 'handover.yaml'),
                               behaviour=behaviour)
        self.t = 0.0
        self.next_pose = 0.0
        self.out: List = []
        self.tcp: Optional[Callable[[float, object], Optional[np.ndarray]]] = None
        #: how old (s) each TCP pose is when it arrives: beyond the stale timeout, a stale TCP
        self.tcp_age = 0.0

    def run(self, script: Script, until: float) -> 'Run':
        """Advance to time ``until`` (s) with the given person script."""
        while self.t < until - 1e-9:
            if self.t >= self.next_pose - 1e-9:
                self.next_pose += POSE_PERIOD
                p = script(self.t)
                if p is not None:
                    q = yaw_to_quat_xyzw(p['yaw'])
                    self.psm.update_pose('torso', (p['x'], p['y'], TORSO_HEIGHT), q, self.t)
                    for side in ('left', 'right'):
                        pos = hand_position(p['x'], p['y'], p['yaw'], p[side], side)
                        self.psm.update_pose(side + '_hand', pos, q, self.t)
                if self.tcp is not None:
                    tcp = self.tcp(self.t, self.psm)
                    if tcp is not None:
                        self.psm.update_tcp(tcp, self.t - self.tcp_age)
            self.t += DT
            self.out.append(self.psm.tick(self.t, DT))
        return self

    def edge(self, name: str) -> np.ndarray:
        """Return the recorded activation of one transition."""
        k = self.psm.edge_names.index(name)
        return np.array([o.edge_activations[k] for o in self.out])

    def phase(self, name: str) -> np.ndarray:
        """Return the recorded phase of one transition."""
        k = self.psm.edge_names.index(name)
        return np.array([o.edge_phases[k] for o in self.out])

    def state(self, name: str) -> np.ndarray:
        """Return the recorded activation of one state."""
        k = self.psm.states.index(name)
        return np.array([o.state_activations[k] for o in self.out])

    def dominant(self) -> str:
        """Return the current dominant name."""
        return self.out[-1].dominant[1]

    def times(self) -> np.ndarray:
        """Return the tick times."""
        return np.array([o.now for o in self.out])


_HOLDING: Dict[str, Run] = {}


def holding_run(behaviour: str = 'psm', **gains: float) -> Run:
    """Return (a copy of) a run that has picked up the object with the person ready.

    ``gains`` are set from the start (the robot leans towards its preference while it waits).
    """
    key = (behaviour, tuple(sorted(gains.items())))
    if key not in _HOLDING:
        r = Run(behaviour)
        for name, value in gains.items():
            r.psm.set_gain(name, value)
        r.run(lambda t: person(), 7.0)
        assert r.dominant() == 'holding', r.out[-1].dominant
        _HOLDING[key] = r
    return copy.deepcopy(_HOLDING[key])


def mid_reach(phase: float) -> Run:
    """Return a holding run continued with the left hand out until the reach passes ``phase``."""
    r = holding_run()
    while r.phase('holding->offer_left')[-1] < phase:
        r.run(lambda t: person(left=1.0), r.t + 0.02)
        assert r.t < 10.0
    return r


def test_start_picks_up_the_object_and_waits():
    """On start: home -> at_object -> holding, then it waits while no hand is out.

    Waiting, it leans towards its preferred hand: holding peaks a little below 0.9 (0.94 without
    the lean, ``b_lead`` 0).
    """
    r = Run().run(lambda t: person(), 12.0)
    t = r.times()
    at_obj = t[np.argmax(r.state('at_object') > 0.7)]
    hold = t[np.argmax(r.state('holding') > 0.85)]
    assert 0.5 < at_obj < hold < 7.0
    assert r.state('holding')[-1] > 0.5
    assert max(r.state('offer_left').max(), r.state('offer_right').max()) < 0.5


def test_nobody_there_holds_forever():
    """With no person at all the robot picks up and stays in holding."""
    r = Run().run(lambda t: None, 15.0)
    assert r.dominant() == 'holding' and r.state('holding')[-1] > 0.95


@pytest.mark.parametrize('side, other', [('left', 'right'), ('right', 'left')])
def test_one_hand_out_reaches_that_side(side, other):
    """One hand out: the dominant transition goes towards that side within about 1.5 s."""
    r = holding_run()
    r.run(lambda t: person(**{side: min(1.0, (t - 7.0) / 0.5)}), 12.0)
    t = r.times()
    k0 = np.searchsorted(t, 7.0)
    edge = r.edge(f'holding->offer_{side}')[k0:]
    assert t[k0 + np.argmax(edge > 0.5)] - 7.0 < 1.5
    assert r.edge(f'holding->offer_{other}')[k0:].max() < 0.2
    assert r.state(f'offer_{side}')[-1] > 0.9
    ph = r.phase(f'holding->offer_{side}')[k0:]
    active = edge > 0.3
    assert np.all(np.diff(ph[active]) > -1e-6)  # the phase rises monotonically


def test_both_hands_out_chooses_one_swiftly():
    """Both hands out (0.1 s apart): one side is chosen and the other dies out."""
    r = holding_run()
    r.run(lambda t: person(left=min(1.0, max(0.0, (t - 7.0) / 0.4)),
                           right=min(1.0, max(0.0, (t - 7.1) / 0.4))), 11.0)
    left, right = r.state('offer_left')[-1], r.state('offer_right')[-1]
    assert max(left, right) > 0.9 and min(left, right) < 0.05
    t = r.times()
    k0 = np.searchsorted(t, 7.0)
    both = np.minimum(r.edge('holding->offer_left'), r.edge('holding->offer_right'))[k0:]
    assert np.sum(both > 0.2) * DT < 1.0  # co-active for less than a second


def _offer_time(r: Run, side: str, t0: float) -> float:
    """Return how long after ``t0`` the offer of ``side`` first dominates its reach (Λ > 0.5)."""
    t = r.times()
    k = np.argmax(r.state(f'offer_{side}') > 0.5)
    assert r.state(f'offer_{side}')[k] > 0.5, f'offer_{side} never reached'
    return float(t[k] - t0)


@pytest.mark.parametrize('preference, side', [(1.0, 'right'), (-1.0, 'left')])
def test_a_symmetric_tie_goes_to_the_preferred_hand_swiftly(preference, side):
    """Both hands out in the same instant: the preferred hand, about as fast as one hand out."""
    single = holding_run()
    single.run(lambda t: person(**{side: min(1.0, max(0.0, (t - 7.0) / 0.4))}), 11.0)
    r = holding_run(preference=preference)
    r.run(lambda t: person(left=min(1.0, max(0.0, (t - 7.0) / 0.4)),
                           right=min(1.0, max(0.0, (t - 7.0) / 0.4))), 11.0)
    other = 'left' if side == 'right' else 'right'
    assert r.state(f'offer_{side}')[-1] > 0.9 and r.state(f'offer_{other}')[-1] < 0.05
    assert _offer_time(r, side, 7.0) <= _offer_time(single, side, 7.0) + 0.3


def test_hesitant_when_ready_without_hands():
    """Ready, no hand out: both offers biased a little, halting greediness, only a slow creep.

    With the shipped b_lead 0 neither side is preferred; with a lean (b_lead > 0) the robot
    creeps towards its preferred hand (the person's right), and without a preference again
    neither side is.
    """
    r = holding_run()
    r.run(lambda t: person(), 15.0)
    k = r.psm.states.index('offer_left')
    assert 0.0 <= r.out[-1].greediness[k] <= 1.0
    assert 0.0 < r.out[-1].bias[r.psm.edge_names.index('holding->offer_left')] < 0.01
    left, right = r.edge('holding->offer_left'), r.edge('holding->offer_right')
    assert np.allclose(left, right) and 0.0 < right[-1] < 0.5
    r = holding_run()
    r.psm.set_gain('b_lead', 0.004)
    r.run(lambda t: person(), 15.0)
    left, right = r.edge('holding->offer_left'), r.edge('holding->offer_right')
    assert np.all(right >= left - 1e-12) and right[-1] > left[-1]  # leans to the preference
    assert 0.0 < left[-1] < right[-1] < 0.5 and r.state('offer_right')[-1] < 0.5
    r = Run()
    r.psm.set_gain('b_lead', 0.004)
    r.psm.set_gain('preference', 0.0)
    r.run(lambda t: person(), 15.0)
    assert np.allclose(r.edge('holding->offer_left'), r.edge('holding->offer_right'))


@pytest.mark.parametrize('preference, side', [(1.0, 'right'), (-1.0, 'left')])
def test_a_decisive_robot_leads_to_its_preferred_hand(preference, side):
    """Decisiveness 1: ready, no hand out, a committed reach to the preferred offer, kept.

    As fast as a reach to a hand that is out; a hand out on the other side then takes it back
    and over there.
    """
    follow = holding_run().run(lambda t: person(**{side: 1.0}), 11.0)
    r = holding_run()
    r.psm.set_gain('preference', preference)
    r.psm.set_gain('decisiveness', 1.0)
    r.run(lambda t: person(), 11.0)
    other = 'left' if side == 'right' else 'right'
    assert r.state(f'offer_{side}')[-1] > 0.95 and r.state(f'offer_{other}').max() < 0.05
    assert _offer_time(r, side, 7.0) <= _offer_time(follow, side, 7.0) + 0.3
    r.run(lambda t: person(**{other: 1.0}), 16.0)
    assert r.state(f'offer_{other}')[-1] > 0.95


def test_the_timeout_baseline_commits_to_the_preferred_hand_irreversibly():
    """fsm_timeout: ready with no hand out for fsm_commit_timeout, it offers the right hand.

    The plain baseline waits; the timeout one completes its reach to the right, and the left
    hand then makes it retract to holding and offer again on the left.
    """
    timeout = load_handover_config(REPO / 'config' / 'handover.yaml').fsm_commit_timeout
    runs = {}
    for behaviour in ('fsm', 'fsm_timeout'):
        r = Run(behaviour).run(lambda t: person(yaw=0.0), 6.0)  # not ready: holds the object
        assert r.dominant() == 'holding'
        runs[behaviour] = r.run(lambda t: person(), 6.0 + timeout + 1.5)
    assert runs['fsm'].state('holding')[-1] > 0.99
    r = runs['fsm_timeout']
    t = r.times()
    start = t[np.argmax(r.edge('holding->offer_right') > 0.5)]
    assert 6.0 + timeout - 0.1 <= start <= 6.0 + timeout + 0.6, start
    r.run(lambda t: person(), 12.0)
    assert r.state('offer_right')[-1] > 0.99
    r.run(lambda t: person(left=1.0), 20.0)
    assert r.edge('offer_right->holding').max() > 0.99  # it completed, then retracted
    assert r.state('offer_left')[-1] > 0.99
    with pytest.raises(ConfigError, match='handover.fsm_commit_timeout'):
        HandoverConfig.from_dict({**yaml.safe_load((REPO / 'config' / 'handover.yaml')
                                                   .read_text()),
                                  'handover': {'fsm_commit_timeout': 0.0}})


def test_turn_away_mid_reach_aborts_to_holding():
    """Turning away mid-reach reverses the reach: back in holding, the offer never completes."""
    r = mid_reach(0.4)
    t_turn = r.t
    r.run(lambda t: person(left=1.0, yaw=math.pi - min(math.pi, (t - t_turn) / 0.5 * math.pi)),
          t_turn + 6.0)
    k = np.searchsorted(r.times(), t_turn)
    assert r.state('offer_left')[k:].max() < 0.6
    assert r.dominant() == 'holding' and r.state('holding')[-1] > 0.9
    ph = r.phase('holding->offer_left')[k:]
    act = r.edge('holding->offer_left')[k:]
    assert ph[act > 0.3][-1] < ph[0]  # the phase went back


def test_a_glance_mid_reach_halts_and_resumes():
    """A look away of 1 s mid-reach halts the reach where it is; facing again completes it."""
    r = mid_reach(0.4)
    t_turn = r.t

    def yaw(t: float) -> float:  # 0.5 s turn away, 0.5 s away, 0.5 s turn back
        u = t - t_turn
        return math.pi - math.pi * min(1.0, u / 0.5, max(0.0, (1.5 - u) / 0.5))

    r.run(lambda t: person(left=1.0, yaw=yaw(t)), t_turn + 1.5)
    k = np.searchsorted(r.times(), t_turn)
    cues = np.array([o.cues for o in r.out[k:]])
    away = cues[:, CUE_NAMES.index('readiness')] == 0.0  # from ~0.2 s into the turn
    ph = r.phase('holding->offer_left')[k:]
    assert cues[:, CUE_NAMES.index('disengaged')].max() == 0.0
    assert away.sum() * DT > 0.8
    assert np.ptp(ph[away]) < 0.01 and ph.min() >= ph[0]  # halted, and never went back
    assert r.state('holding')[k:].max() < 0.5  # not back
    r.run(lambda t: person(left=1.0), r.t + 2.0)
    assert r.state('offer_left')[-1] > 0.9


def test_walk_away_after_completed_reach_returns_to_holding():
    """At offer_left, the person turns away: the bidirectional edge brings the robot back."""
    r = holding_run()
    r.run(lambda t: person(left=1.0), 11.0)
    assert r.state('offer_left')[-1] > 0.9
    r.run(lambda t: person(left=0.0, x=1.1 + min(1.4, (t - 11.0)), yaw=0.0), 17.0)
    assert r.dominant() == 'holding' and r.state('holding')[-1] > 0.9
    assert r.state('home')[-1] < 0.05


def test_stale_perception_aborts_the_reach():
    """Perception goes silent mid-reach: readiness fades and the reach is aborted."""
    r = mid_reach(0.3)
    t_stop = r.t
    r.run(lambda t: None, t_stop + 6.0)
    k = np.searchsorted(r.times(), t_stop)
    assert r.out[-1].cues[0] == 0.0  # readiness
    assert r.state('offer_left')[k:].max() < 0.6
    assert r.dominant() == 'holding'


def test_contact_releases_and_goes_home_once():
    """Hand at the TCP in offer_left: release, retract home, count one handover, stay home."""
    r = holding_run()
    r.run(lambda t: person(left=1.0), 11.0)
    assert r.state('offer_left')[-1] > 0.9
    hand = hand_position(1.1, 0.0, math.pi, 1.0, 'left')

    def tcp(t, psm):
        """Put the TCP at the hand while offering, else far away."""
        s = psm.psm.state_activations[psm.states.index('offer_left')]
        return hand + [0.0, 0.0, 0.05] if s > 0.5 else np.array([0.3, 0.0, 0.4])
    r.tcp = tcp
    r.run(lambda t: person(left=1.0), 20.0)
    assert r.out[-1].handovers == 1 and r.out[-1].last_handover == 'offer_left'
    assert r.dominant() == 'home' and r.state('home')[-1] > 0.9
    assert r.edge('offer_left->home').max() > 0.5
    k = np.searchsorted(r.times(), 17.0)
    assert r.state('at_object')[k:].max() < 0.05  # stays home after max_handovers


def test_offer_waits_without_contact():
    """An offer the person does not take is a resting state: no release, no drift, for 30 s.

    With home's plain greediness 1 the offer was a saddle towards home: after ~8 s of waiting
    the machine left for home (a release) without any contact.
    """
    r = holding_run()
    r.tcp = lambda t, psm: np.array([0.3, 0.0, 0.4])  # the TCP never reaches the hand
    r.run(lambda t: person(left=1.0), 40.0)
    k = np.searchsorted(r.times(), 12.0)
    assert r.state('offer_left')[k:].min() > 0.99
    assert r.edge('offer_left->home').max() < 1e-6
    assert r.out[-1].handovers == 0 and not r.psm.release_latched


def test_an_offer_at_partial_readiness_rests():
    """A person 1.4 m away (readiness ~0.94) offers a hand: the offer rests, no cycling.

    Before the abort's dead zone, the small abort bias made the offer leave for holding every
    ~6 s and come back.
    """
    r = holding_run()
    r.tcp = lambda t, psm: np.array([0.3, 0.0, 0.4])  # out of reach: no contact
    r.run(lambda t: person(left=1.0, x=1.4), 40.0)
    assert 0.9 < r.out[-1].cues[CUE_NAMES.index('readiness')] < 0.99
    k = np.searchsorted(r.times(), 12.0)
    assert r.state('offer_left')[k:].min() > 0.99
    assert r.edge('offer_left->holding').max() < 1e-3


def test_a_begun_release_completes_when_the_contact_ends():
    """Contact starts the release; it completes (latched) although the hand left at once."""
    r = holding_run()
    r.run(lambda t: person(left=1.0), 11.0)
    hand = hand_position(1.1, 0.0, math.pi, 1.0, 'left')
    left_at = []

    def tcp(t, psm):
        """Return the TCP at the hand until the release has begun, then far away."""
        if psm.release_latched and not left_at:
            left_at.append(t)
        return np.array([0.3, 0.0, 0.4]) if left_at else hand + [0.0, 0.0, 0.05]
    r.tcp = tcp
    r.run(lambda t: person(left=1.0), 20.0)
    assert left_at, 'the release never began'
    k = np.searchsorted(r.times(), left_at[0])
    assert r.out[k].handovers == 0                 # not yet counted when the contact ended
    assert r.dominant() == 'home' and r.state('home')[-1] > 0.99
    assert r.out[-1].handovers == 1 and not r.psm.release_latched


def test_a_release_the_interlock_refuses_goes_back_to_the_offer():
    """A release the interlock refuses is reversed to the offer; with the hand back it completes.

    The hand leaves as the release begins and the interlock keeps the gripper closed: no
    handover is counted until the hand is back.
    """
    r = holding_run()
    r.run(lambda t: person(left=1.0), 11.0)
    hand = hand_position(1.1, 0.0, math.pi, 1.0, 'left')
    far = np.array([0.3, 0.0, 0.4])
    left_at = []

    def tcp(t, psm):
        """Play the controller: the hand leaves once the release has begun; refused then."""
        if psm.release_latched and not left_at:
            left_at.append(t)
        away = bool(left_at) and t < left_at[0] + 4.0
        psm.set_release_refused(away, t)
        return far if away else hand + [0.0, 0.0, 0.05]
    r.tcp = tcp
    r.run(lambda t: person(left=1.0), r.t + 1.0)
    assert left_at, 'the release never began'
    r.run(lambda t: person(left=1.0), left_at[0] + 3.9)
    k = np.searchsorted(r.times(), left_at[0])
    assert r.psm.blocked_releases == 1 and not r.psm.release_latched
    assert r.dominant() == 'offer_left' and r.state('offer_left')[-1] > 0.9
    assert max(o.handovers for o in r.out[k:]) == 0
    assert r.state('home')[k:].max() < 0.1
    r.run(lambda t: person(left=1.0), left_at[0] + 10.0)  # the hand is back at the gripper
    assert r.out[-1].handovers == 1 and r.out[-1].last_handover == 'offer_left'
    assert r.dominant() == 'home' and r.psm.blocked_releases == 1


@pytest.mark.parametrize('side', ('left', 'right'))
def test_a_stale_contact_never_releases(side):
    """A TCP pose at the offered hand that is stale when it arrives never starts a release.

    The TCP pose arrives on every perception period, 1 s old (beyond the stale timeout and its
    fade): the contact cue stays 0, the offer waits and no handover is counted.
    """
    r = holding_run()
    r.run(lambda t: person(**{side: 1.0}), 11.0)
    assert r.state('offer_' + side)[-1] > 0.9
    hand = hand_position(1.1, 0.0, math.pi, 1.0, side)
    r.tcp = lambda t, psm: hand + [0.0, 0.0, 0.05]
    r.tcp_age = 1.0
    r.run(lambda t: person(**{side: 1.0}), 21.0)
    assert max(o.cues[CUE_NAMES.index('contact_' + side)] for o in r.out) == 0.0
    assert r.edge(f'offer_{side}->home').max() < 1e-3
    assert r.out[-1].handovers == 0 and not r.psm.release_latched
    assert r.state('offer_' + side)[-1] > 0.99


def refused_release(side: str, tcp_after: np.ndarray, refusal: float = math.inf,
                    after: float = 1.0, counted: bool = False) -> Run:
    """Return a run whose release of ``side`` began and is refused from then on for ``after`` s.

    The TCP is at that side's hand until the release has latched (with ``counted``: until it
    is counted as a handover), then at ``tcp_after``; the controller says the interlock holds
    the gripper from then on, for ``refusal`` s.
    """
    r = holding_run()
    r.run(lambda t: person(**{side: 1.0}), 11.0)
    hand = hand_position(1.1, 0.0, math.pi, 1.0, side)
    latched_at = []

    def tcp(t, psm):
        """Play the controller: refuse the release from its latch (or count) on."""
        if psm.release_latched and not latched_at and (psm.handovers > 0 or not counted):
            latched_at.append(t)
        psm.set_release_refused(bool(latched_at) and t < latched_at[0] + refusal, t)
        return tcp_after if latched_at else hand + [0.0, 0.0, 0.05]
    r.tcp = tcp
    while not latched_at:
        r.run(lambda t: person(**{side: 1.0}), r.t + 0.02)
        assert r.t < 20.0, 'the release never began'
    r.run(lambda t: person(**{side: 1.0}), latched_at[0] + after)
    return r


@pytest.mark.parametrize('side', ('left', 'right'))
def test_a_refusal_with_the_hand_at_the_gripper_is_not_reversed(side):
    """The interlock refuses while that side's hand is still at the gripper: no block.

    The person still holds the object at the gripper (contact 1 on that side), so the release
    is not turned back to the offer, however long the refusal lasts.
    """
    hand = hand_position(1.1, 0.0, math.pi, 1.0, side)
    r = refused_release(side, hand + [0.0, 0.0, 0.05])
    assert r.out[-1].cues[CUE_NAMES.index('contact_' + side)] == pytest.approx(1.0)
    assert r.psm.release_refused
    assert r.psm.blocked_releases == 0 and not r.psm.release_blocked


@pytest.mark.parametrize('side, other', [('left', 'right'), ('right', 'left')])
def test_a_refusal_reads_the_contact_of_its_own_side(side, other):
    """A refused release of one side is reversed even while the other hand is at the gripper.

    Only the contact of the released side's hand keeps a refused release going: the other
    hand at the TCP (contact 1 on the other side) does not.
    """
    r = refused_release(side, hand_position(1.1, 0.0, math.pi, 0.0, other) + [0.0, 0.0, 0.05])
    assert r.out[-1].cues[CUE_NAMES.index('contact_' + other)] == pytest.approx(1.0)
    assert r.out[-1].cues[CUE_NAMES.index('contact_' + side)] == 0.0
    assert r.psm.blocked_releases == 1
    assert r.out[-1].handovers == 0


def test_a_refusal_shorter_than_the_block_time_is_not_a_block():
    """A refusal that ends within release_block_time (0.1 s) leaves the release latched."""
    r = refused_release('left', np.array([0.3, 0.0, 0.4]), refusal=0.05)
    assert r.psm.config.release_block_time == pytest.approx(0.1)
    assert r.psm.blocked_releases == 0 and not r.psm.release_blocked
    assert r.out[-1].handovers == 1


@pytest.mark.parametrize('side', ('left', 'right'))
def test_a_block_after_the_count_takes_the_handover_back(side):
    """A release refused after it was counted is blocked and its handover is taken back.

    The hand leaves once the release has passed count_phase (one handover counted) and the
    interlock keeps the gripper closed: the block sets the count and the last handover back.
    """
    r = refused_release(side, np.array([0.3, 0.0, 0.4]), counted=True)
    assert max(o.handovers for o in r.out) == 1
    assert r.psm.blocked_releases == 1 and r.psm.release_blocked
    assert r.out[-1].handovers == 0 and r.out[-1].last_handover is None


@pytest.mark.parametrize('side', ('left', 'right'))
def test_a_release_resumed_after_a_block_is_counted_again(side):
    """The hand back while a counted, blocked release reverses: the resumed release counts.

    The block takes the handover back; the release driven anew by the contact is counted once
    more when it passes count_phase; the release transition dominates throughout.
    """
    hand = hand_position(1.1, 0.0, math.pi, 1.0, side)
    r = refused_release(side, np.array([0.3, 0.0, 0.4]), refusal=0.15, after=0.15,
                        counted=True)
    assert r.psm.release_blocked and r.out[-1].handovers == 0
    k = len(r.out)
    r.tcp = lambda t, psm: hand + [0.0, 0.0, 0.05]
    r.run(lambda t: person(**{side: 1.0}), r.t + 3.0)
    release = f'offer_{side}->home'
    assert {o.dominant[1] for o in r.out[k - 1:]} == {release, 'home'}  # never back at the offer
    assert r.out[-1].handovers == 1 and r.out[-1].last_handover == 'offer_' + side
    assert r.dominant() == 'home'


def test_a_refusal_blocks_once_it_has_lasted_the_block_time():
    """A refusal since t0 blocks (the hand away) from t0 + release_block_time on, not before.

    The age of the refusal is the time since its stamp, whatever the clock reads.
    """
    r = refused_release('left', np.array([0.3, 0.0, 0.4]), after=0.0)
    assert r.psm.release_latched and not r.psm.release_blocked
    cues = dict(zip(CUE_NAMES, r.out[-1].cues))
    assert cues['contact_left'] == 0.0
    block = r.psm.config.release_block_time
    r.psm.set_release_refused(False, 0.0)
    r.psm.set_release_refused(True, 0.0)
    r.psm._check_blocked(block * (1.0 - 1e-9), cues)
    assert r.psm.release_latched and not r.psm.release_blocked
    r.psm._check_blocked(block, cues)
    assert r.psm.release_blocked and not r.psm.release_latched


@pytest.mark.parametrize('side', ('left', 'right'))
def test_a_block_ends_on_the_tick_the_hand_is_back_at_the_gripper(side):
    """A blocked release ends its block at the first tick with that hand's contact >= 0.5.

    The hand comes back while the release is being reversed, before the offer has settled:
    the block ends at once (not when the offer dominates again) and the release starts anew.
    """
    hand = hand_position(1.1, 0.0, math.pi, 1.0, side)
    r = refused_release(side, np.array([0.3, 0.0, 0.4]), after=0.3)
    assert r.psm.release_blocked and r.state('offer_' + side)[-1] < 0.99
    r.tcp = lambda t, psm: hand + [0.0, 0.0, 0.05]
    contact = CUE_NAMES.index('contact_' + side)
    while r.out[-1].cues[contact] < 0.5:
        assert r.psm.release_blocked
        r.run(lambda t: person(**{side: 1.0}), r.t + DT)
    assert not r.psm.release_blocked


@pytest.mark.parametrize('side', ('left', 'right'))
def test_a_contact_of_one_half_counts_as_the_hand_at_the_gripper(side):
    """At the contact threshold itself (0.5) a refusal does not block and a block ends."""
    r = refused_release(side, np.array([0.3, 0.0, 0.4]), after=0.3)
    assert r.psm.release_blocked
    cues = dict(zip(CUE_NAMES, r.out[-1].cues))
    cues['contact_' + side] = 0.5
    r.psm._check_blocked(r.t, cues)
    assert not r.psm.release_blocked
    r = refused_release(side, np.array([0.3, 0.0, 0.4]), after=0.0)
    assert r.psm.release_latched and not r.psm.release_blocked
    r.psm._check_blocked(r.t + 1.0, cues)
    assert r.psm.release_latched and not r.psm.release_blocked


def test_a_refusal_without_a_begun_release_changes_nothing():
    """A refusal while offering (no release latched) neither blocks nor moves the machine."""
    r = holding_run()
    r.run(lambda t: person(left=1.0), 11.0)
    r.psm.set_release_refused(True, r.t)
    r.run(lambda t: person(left=1.0), 14.0)
    assert r.psm.blocked_releases == 0 and not r.psm.release_blocked
    assert r.state('offer_left')[-1] > 0.99
    with pytest.raises(ValueError, match='stamp'):
        r.psm.set_release_refused(True, math.nan)


def test_deterministic():
    """Two identical runs from scratch give identical outputs."""
    a = Run().run(lambda t: person(left=float(t > 4.0)), 9.0)
    b = Run().run(lambda t: person(left=float(t > 4.0)), 9.0)
    assert np.array_equal(np.array([o.activations for o in a.out]),
                          np.array([o.activations for o in b.out]))


def test_fsm_behaviour_is_discrete():
    """The hybrid baseline on the same inputs: one-hot activations, ends in offer_left."""
    r = holding_run('fsm')
    r.run(lambda t: person(left=1.0), 12.0)
    assert r.state('offer_left')[-1] > 0.99
    acts = np.array([o.activations for o in r.out])
    assert np.all(np.isclose(acts.max(axis=(1, 2)), 1.0))


def test_fsm_reads_cues_as_conditions():
    """The baseline's guard is the cue threshold: a hand 30 % out starts nothing, 60 % does."""
    r = holding_run('fsm')
    r.run(lambda t: person(left=0.3), 9.0)
    assert r.state('holding')[-1] > 0.99
    ext = r.out[-1].cues[CUE_NAMES.index('extension_left')]
    assert 0.05 < ext < 0.95  # the published cues stay graded
    r.run(lambda t: person(left=0.6), 9.5)
    assert r.edge('holding->offer_left')[-1] > 0.99
    # threshold 0: the graded cues, any trace of a drive commits (the hair-trigger variant)
    cfg = load_handover_config(REPO / 'config' / 'handover.yaml')
    hair = Run('fsm')
    hair.psm = HandoverPSM(dataclasses.replace(cfg, fsm_cue_threshold=0.0), behaviour='fsm')
    hair.run(lambda t: person(), 7.0).run(lambda t: person(left=0.3), 9.0)
    assert hair.edge('holding->offer_left')[-1] > 0.99 or hair.state('offer_left')[-1] > 0.99


def test_the_reach_activation_peaks_half_way_as_its_phase_passes():
    """Along the reach Λ rises to 1 at phase 0.5 and falls, as the phase passes 0 -> 1 once.

    Every output stays finite; the reach's activation leaves the state of holding and hands
    over to offer_left.
    """
    r = holding_run().run(lambda t: person(left=1.0), 10.0)
    assert all(np.all(np.isfinite(o.activations)) and np.all(np.isfinite(o.phases))
               for o in r.out)
    lam, phi = r.edge('holding->offer_left'), r.phase('holding->offer_left')
    k = int(np.argmax(lam))
    assert lam[k] > 0.95 and 0.4 < phi[k] < 0.6
    active = np.flatnonzero(lam > 0.05)
    assert np.all(np.diff(active) == 1)                    # one passage, no return
    assert phi[active[0]] < 0.1 and phi[active[-1]] > 0.9
    assert np.all(np.diff(phi[active]) > -1e-6)            # the phase only advances
    assert np.all(np.diff(lam[active[0]:k + 1]) > -1e-3)   # rises to the peak ...
    assert np.all(np.diff(lam[k:active[-1] + 1]) < 1e-3)   # ... then falls
    assert r.state('holding')[active[0]] > 0.5 and r.state('offer_left')[active[-1]] > 0.5


def test_config_errors_name_the_field(tmp_path):
    """Bad handover files raise ConfigError naming the field."""
    data = yaml.safe_load((REPO / 'config' / 'handover.yaml').read_text())
    bad = dict(data, mapping=dict(data['mapping'], bias=dict(data['mapping']['bias'])))
    bad['mapping']['bias']['holding->offer_left'] = 'b_reach * extention_left'
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match=r"mapping.bias\['holding->offer_left'\]: unknown "
                       r"name 'extention_left'"):
        HandoverPSM(load_handover_config(path))
    with pytest.raises(ConfigError, match='handover.start_transitions'):
        HandoverPSM(HandoverConfig.from_dict(dict(data, handover={
            'start_transitions': ['home->holding']})))
    with pytest.raises(ConfigError, match='^psm: '):
        HandoverPSM(HandoverConfig.from_dict(dict(data, psm={'alpha': -1.0})))
    with pytest.raises(ConfigError, match='^graph: '):
        HandoverPSM(HandoverConfig.from_dict(dict(data, graph={'states': ['a'],
                                                               'transitions': [['a', 'b']]})))
    with pytest.raises(ConfigError, match='mapx: unknown top-level key'):
        HandoverConfig.from_dict(dict(data, mapx={}))
    path.write_text('graph: [unclosed')
    with pytest.raises(ConfigError, match='invalid YAML'):
        load_handover_config(path)


def _reach_phase_after(tempo: Optional[float], duration: float) -> float:
    """Return the left reach's phase ``duration`` s after it passed 0.2, at a given tempo."""
    r = mid_reach(0.2)
    end = r.t + duration
    while r.t < end - 1e-9:
        if tempo is not None:
            r.psm.set_tempo(tempo, r.t)
        r.run(lambda t: person(left=1.0), r.t + DT)
    return float(r.phase('holding->offer_left')[-1])


def test_the_tempo_scales_the_time_of_the_dynamics():
    full = _reach_phase_after(None, 0.4)
    half = _reach_phase_after(0.5, 0.8)          # half the tempo, twice the time: same phase
    assert half == pytest.approx(full, abs=0.02)
    slow = _reach_phase_after(0.5, 0.4)
    assert 0.2 < slow < full - 0.05


def test_a_controller_that_goes_silent_stops_the_dynamics_until_it_asks_again():
    """Full tempo before any controller; 0 once its tempo is TEMPO_TIMEOUT old; on again after."""
    assert Run().psm.tempo(100.0) == 1.0
    r = mid_reach(0.2)
    t0 = r.t
    r.psm.set_tempo(1.0, t0)
    assert r.psm.tempo(t0 + TEMPO_TIMEOUT) == 1.0
    assert r.psm.tempo(t0 + TEMPO_TIMEOUT + 0.01) == 0.0
    r.run(lambda t: person(left=1.0), t0 + TEMPO_TIMEOUT)
    phase = float(r.phase('holding->offer_left')[-1])
    assert phase > 0.2
    r.run(lambda t: person(left=1.0), t0 + 3.0)  # silent for 2.5 s: the reach waits
    assert float(r.phase('holding->offer_left')[-1]) == pytest.approx(phase, abs=0.01)
    r.psm.set_tempo(1.0, r.t)  # asked again: the reach goes on
    r.run(lambda t: person(left=1.0), r.t + 0.3)
    assert float(r.phase('holding->offer_left')[-1]) > phase + 0.1


@pytest.mark.parametrize('bad', [0.0, -0.5, 1.5, math.nan, math.inf])
def test_a_tempo_outside_0_1_is_refused(bad):
    with pytest.raises(ValueError, match='tempo'):
        Run().psm.set_tempo(bad, 0.0)
