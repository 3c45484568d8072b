"""Metrics of one handover run, from time series: outcome, timing, reactions, limits, smoothness.

The same functions serve the lock-step evaluation (`psm_tools.lockstep`) and the analysis of a
recorded bag (`psm_tools.bag_analysis`), so both report identical figures for identical data.
All times are simulated seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from handover_node.decision.cues import CueConfig
from handover_node.robot import Q_MAX, Q_MIN
from handover_node.robot import A_MAX, J_MAX, V_MAX

__all__ = ['CueChange', 'RunLog', 'derivatives', 'outcome_from_events', 'handover_time',
           'handover_duration', 'count_reversals', 'limit_ratios', 'min_position_margin',
           'reaction_latency', 'divergence_latency', 'travel_towards', 'path_length',
           'jerk_integral', 'cap_shares', 'tcp_speed', 'arrival_speed', 'peak_speed_near',
           'log_dimensionless_jerk', 'MIN_JERK_LDLJ', 'reach_smoothness', 'motion_metrics',
           'APPROACH_KEYS', 'approach_phases', 'first_offer_time', 'cue_changes', 'summarize']

#: Speed (m/s) along the new direction above which the end effector counts as moving that way.
REACTION_SPEED = 0.05
#: A joint command at or above this share of a limit is "at the cap": the limit filter works at
#: 0.9 of Franka's limits, so 0.89 is a command the filter has pressed against its bound.
CAP_SHARE = 0.89
#: A tick is "moving" when some joint's commanded velocity exceeds this share of its limit.
MOVING_SHARE = 0.01
#: m: the TCP counts as near the person within this distance of either hand.
NEAR_PERSON = 0.30
#: m: the TCP arrives at the receiving hand when it first comes this close to it.
ARRIVAL_DISTANCE = 0.10
#: m: psm_node's contact cue (the release's drive) is full from this TCP–hand distance on.
CONTACT_DISTANCE = CueConfig().contact_near
#: s: the TCP's speed is taken by central differences over this span
TCP_SMOOTH = 0.02
#: s: a hand's velocity over this span (three frames of a 30 Hz perception stream)
HAND_SMOOTH = 0.1
#: the parts of the time from the first offer to the transfer (:func:`approach_phases`)
APPROACH_KEYS = ('offer_to_arrival_s', 'arrival_to_contact_s', 'contact_to_transfer_s')


@dataclass
class CueChange:
    """A change of what the person indicates, at time `t` (s).

    `kind` is 'left' or 'right' (that hand became the one offered), 'both' (both hands came out
    together), or 'away' (the person turned or walked away).
    """

    t: float
    kind: str


@dataclass
class RunLog:
    """Time series of one run, sampled at the control ticks.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Tick times (s).
    q_cmd : ndarray, shape (T, 7)
        Joint position commands (rad).
    ee : ndarray, shape (T, 3)
        End-effector (TCP) position of the measured robot, robot base frame (m).
    hands : dict of str to ndarray, shape (T, 3)
        True positions of the person's 'left' and 'right' hands.
    edge_names : list of str
        Transition names 'from->to', in the column order of `edge_act` and `edge_phase`.
    edge_act, edge_phase : ndarray, shape (T, E)
        Transition activations and phases.
    state_names : list of str
        State names, column order of `state_act`.
    state_act : ndarray, shape (T, n)
        State activations.
    events : list of (float, str)
        Simulator events (time, name), e.g. (12.3, 'handed_over:left').
    cue_changes : list of CueChange
        What the person indicated, and when.

    """

    t: np.ndarray
    q_cmd: np.ndarray
    ee: np.ndarray
    hands: dict
    edge_names: list
    edge_act: np.ndarray
    edge_phase: np.ndarray
    state_names: list
    state_act: np.ndarray
    events: list = field(default_factory=list)
    cue_changes: list = field(default_factory=list)


def outcome_from_events(events: Sequence[tuple], final_holder: Optional[str] = None) -> str:
    """Return 'left', 'right', 'dropped' or 'none': where the object ended up.

    `final_holder` (the simulator's holder at the end) wins when given; otherwise the last
    transfer event decides.
    """
    if final_holder is not None:
        return final_holder if final_holder in ('left', 'right', 'dropped') else 'none'
    outcome = 'none'
    for _, name in events:
        if name.startswith('handed_over:'):
            outcome = name.split(':', 1)[1]
        elif name == 'dropped':
            outcome = 'dropped'
        elif name == 'reset':
            outcome = 'none'
    return outcome


def handover_time(events: Sequence[tuple]) -> Optional[float]:
    """Return the simulated time of the first transfer to a hand, or None."""
    for t, name in events:
        if name.startswith('handed_over:'):
            return float(t)
    return None


def first_offer_time(changes: Sequence[CueChange]) -> Optional[float]:
    """Return the time (s) of the person's first offer (first hand cue), or None."""
    return next((c.t for c in changes if c.kind in ('left', 'right', 'both')), None)


def handover_duration(events: Sequence[tuple], changes: Sequence[CueChange]) -> Optional[float]:
    """Return the time (s) from the person's first offer (first hand cue) to the transfer.

    The interaction as the person lives it: the scripted wait before anyone offers a hand is the
    same for every behaviour and is left out. None without a transfer or an offer before it.
    """
    done = handover_time(events)
    first = first_offer_time(changes)
    if done is None or first is None or first > done:
        return None
    return float(done - first)


def count_reversals(edge_act: np.ndarray, edge_phase: np.ndarray, columns: Sequence[int],
                    on: float = 0.3, off: float = 0.05, back: float = 0.5) -> int:
    """Count transition episodes that were reversed before completion.

    An episode of a transition starts when its activation exceeds `on` and ends when it falls
    below `off`; it was reversed if its phase at the end is below `back` (the system went back to
    the predecessor) instead of near 1 (it reached the successor).
    """
    count = 0
    for c in columns:
        act, phase = edge_act[:, c], edge_phase[:, c]
        active = False
        for a, p in zip(act, phase):
            if not active and a > on:
                active = True
            elif active and a < off:
                active = False
                if p < back:
                    count += 1
    return count


def derivatives(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return velocity, acceleration and jerk by backward differences at a fixed period."""
    dq = np.diff(q, axis=0) / dt
    ddq = np.diff(dq, axis=0) / dt
    dddq = np.diff(ddq, axis=0) / dt
    return dq, ddq, dddq


def limit_ratios(q_cmd: np.ndarray, dt: float) -> dict:
    """Return the largest |value| / limit over all joints and ticks, per derivative order.

    The command stream is differentiated at its own period `dt`, as a robot consuming it would.
    """
    dq, ddq, dddq = derivatives(np.asarray(q_cmd, dtype=float), dt)
    out = {}
    for name, values, limit in (('velocity', dq, V_MAX), ('acceleration', ddq, A_MAX),
                                ('jerk', dddq, J_MAX)):
        out[name] = float(np.max(np.abs(values) / limit)) if len(values) else 0.0
    return out


def min_position_margin(q_cmd: np.ndarray) -> float:
    """Return the smallest distance (rad) of any command to its joint's position limits."""
    q = np.asarray(q_cmd, dtype=float)
    return float(min(np.min(q - Q_MIN), np.min(Q_MAX - q)))


def _velocity(t: np.ndarray, x: np.ndarray, smooth: float = 0.1) -> np.ndarray:
    """Return the end-effector velocity by central differences over about `smooth` s."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    k = max(1, int(round(smooth / dt / 2)))
    v = np.zeros_like(x)
    if len(t) > 2 * k:
        v[k:-k] = (x[2 * k:] - x[:-2 * k]) / (t[2 * k:] - t[:-2 * k])[:, None]
    return v


def _direction(log: RunLog, i: int, change: CueChange) -> np.ndarray:
    """Return the unit direction the robot should move in after `change`, from tick `i`."""
    if change.kind == 'away':
        return -np.array([1.0, 0.0, 0.0])  # back towards the robot base, away from the person
    if change.kind == 'both':  # towards the person, between the hands
        d = 0.5 * (log.hands['left'][i] + log.hands['right'][i]) - log.ee[i]
        d[1] = d[2] = 0.0
        norm = np.linalg.norm(d)
        return d / norm if norm > 1e-9 else np.zeros(3)
    d = log.hands[change.kind][i] - log.ee[i]
    if abs(d[1]) > 0.02:
        # sideways towards that hand: what tells the hands apart (moving forward towards the
        # person also approaches the other hand, and must not count as turning towards it)
        return np.array([0.0, float(np.sign(d[1])), 0.0])
    d[2] = 0.0
    norm = np.linalg.norm(d)
    return d / norm if norm > 1e-9 else np.zeros(3)


def reaction_latency(log: RunLog, change: CueChange, horizon: float = 5.0,
                     speed: float = REACTION_SPEED) -> Optional[float]:
    """Return the time from `change` until the end effector moves the newly indicated way.

    For a hand, "that way" is sideways towards that hand (horizontally towards it when the end
    effector is already within 2 cm of its side); for 'away' it is back, away from the person.
    The end effector counts as moving that way once its velocity along the direction exceeds
    `speed` (m/s). Returns None when it does not happen within `horizon` seconds.
    """
    v = _velocity(log.t, log.ee)
    start = int(np.searchsorted(log.t, change.t))
    for i in range(start, len(log.t)):
        if log.t[i] - change.t > horizon:
            break
        if float(v[i] @ _direction(log, start, change)) > speed:
            return float(log.t[i] - change.t)
    return None


def divergence_latency(log: RunLog, counterfactual: RunLog, change: CueChange,
                       speed: float = REACTION_SPEED, window: float = 0.02,
                       horizon: float = 5.0) -> Optional[float]:
    """Return the time from `change` until the end effector's motion turns the new way.

    Turns relative to the motion it would have had without the change: `counterfactual` is the
    same run with the person's timeline cut just before the change (they hold still instead).
    Both runs are deterministic and identical until the person differs, so the difference of the
    two end-effector paths is what the change caused. The motion has turned once the velocity of
    that difference (a backward difference over `window` s, so it never looks ahead) exceeds
    `speed` (m/s) along "the new way" of :func:`reaction_latency` (sideways towards the new
    hand, or back, away from the person). Unlike the plain velocity test it does not credit the
    end of a curved reach that bends that way anyway. None if not within `horizon` seconds.
    """
    start = int(np.searchsorted(log.t, change.t))
    n = min(len(log.t), len(counterfactual.t))
    if start >= n or n < 2:
        return None
    direction = _direction(log, start, change)
    dt = float(np.median(np.diff(log.t[:n])))
    k = max(1, int(round(window / dt)))
    diff = (log.ee[:n] - counterfactual.ee[:n]) @ direction
    for i in range(max(start, k), n):
        if log.t[i] - change.t > horizon:
            break
        if (diff[i] - diff[i - k]) / (log.t[i] - log.t[i - k]) >= speed:
            return float(log.t[i] - change.t)
    return None


def travel_towards(log: RunLog, change: CueChange, horizon: float = 5.0,
                   until: Optional[float] = None) -> float:
    """Return how far (m) the end effector went on towards the person after an 'away' change.

    Counted while the person is away: up to `until` (the next cue change, when they offer a hand
    again) or `horizon` seconds, whichever comes first. A reach resumed after they came back is
    not "going on towards a person who turned away".
    """
    start = int(np.searchsorted(log.t, change.t))
    end = change.t + horizon if until is None else min(until, change.t + horizon)
    stop = int(np.searchsorted(log.t, end))
    if start >= len(log.t):
        return 0.0
    x = log.ee[start:max(stop, start + 1), 0]
    return float(max(0.0, np.max(x) - x[0]))


def path_length(ee: np.ndarray) -> float:
    """Return the length (m) of the end-effector path."""
    return float(np.sum(np.linalg.norm(np.diff(ee, axis=0), axis=1))) if len(ee) > 1 else 0.0


def jerk_integral(q_cmd: np.ndarray, dt: float) -> float:
    """Return the integral of the squared joint jerk of the commands, summed over joints."""
    _, _, dddq = derivatives(np.asarray(q_cmd, dtype=float), dt)
    return float(np.sum(dddq ** 2) * dt)


def cap_shares(q_cmd: np.ndarray, dt: float) -> dict:
    """Return the shares of moving ticks with some joint at the acceleration and velocity cap.

    A tick moves when some joint's velocity (differences of the commands at `dt`) exceeds
    :data:`MOVING_SHARE` of its limit; it is at a cap when some joint's |acceleration| (or
    |velocity|) is at least :data:`CAP_SHARE` of its limit.
    """
    dq, ddq, _ = derivatives(np.asarray(q_cmd, dtype=float), dt)
    if len(ddq) == 0:
        return {'moving_ticks': 0, 'acceleration': 0.0, 'velocity': 0.0}
    v = np.abs(dq[1:]) / V_MAX
    moving = np.max(v, axis=1) > MOVING_SHARE
    n = int(moving.sum())
    if n == 0:
        return {'moving_ticks': 0, 'acceleration': 0.0, 'velocity': 0.0}
    acc = np.any(np.abs(ddq) / A_MAX >= CAP_SHARE, axis=1)
    vel = np.any(v >= CAP_SHARE, axis=1)
    return {'moving_ticks': n, 'acceleration': float(acc[moving].mean()),
            'velocity': float(vel[moving].mean())}


def tcp_speed(t: np.ndarray, ee: np.ndarray, smooth: float = TCP_SMOOTH) -> np.ndarray:
    """Return the TCP speed (m/s) by central differences over about `smooth` s."""
    return np.linalg.norm(_velocity(np.asarray(t, dtype=float), np.asarray(ee, dtype=float),
                                    smooth), axis=1)


def arrival_speed(log: RunLog, side: Optional[str], distance: float = ARRIVAL_DISTANCE,
                  relative: bool = False) -> Optional[float]:
    """Return the TCP speed when it first comes within `distance` of the `side` hand.

    ``relative``: the TCP's speed relative to that hand, the speed that speed and separation
    monitoring bounds (the same as the TCP's own for a hand at rest; for a hand that moves
    it leaves out the part of the TCP's motion that follows the hand). The hand's velocity
    is taken over :data:`HAND_SMOOTH` (a recorded hand is a 30 Hz stream held between frames).
    None without a receiving hand or if the TCP never comes that close.
    """
    if side not in ('left', 'right'):
        return None
    hand = log.hands[side]
    inside = np.flatnonzero(np.linalg.norm(log.ee - hand, axis=1) <= distance)
    if inside.size == 0:
        return None
    t = np.asarray(log.t, dtype=float)
    v = _velocity(t, np.asarray(log.ee, dtype=float), TCP_SMOOTH)
    if relative:
        v = v - _velocity(t, np.asarray(hand, dtype=float), HAND_SMOOTH)
    return float(np.linalg.norm(v[inside[0]]))


def peak_speed_near(log: RunLog, radius: float = NEAR_PERSON) -> Optional[float]:
    """Return the highest TCP speed while within `radius` of either hand (None: never)."""
    d = np.minimum(np.linalg.norm(log.ee - log.hands['left'], axis=1),
                   np.linalg.norm(log.ee - log.hands['right'], axis=1))
    near = d <= radius
    if not near.any():
        return None
    return float(np.max(tcp_speed(log.t, log.ee)[near]))


def log_dimensionless_jerk(speed: np.ndarray, dt: float) -> float:
    """Return the log dimensionless jerk of a speed profile sampled at `dt`.

    ``-ln(T³ / v_peak² ∫ (d²v/dt²)² dt)`` over the profile's duration ``T``: 0 is not reachable,
    smoother movements are closer to it (a minimum-jerk reach gives :data:`MIN_JERK_LDLJ`).
    """
    v = np.asarray(speed, dtype=float)
    if v.size < 5 or not np.max(v) > 0.0:
        return float('nan')
    duration = (v.size - 1) * dt
    jerk = np.diff(v, 2) / dt ** 2
    return float(-math.log(duration ** 3 / np.max(v) ** 2 * np.sum(jerk ** 2) * dt))


def _min_jerk_ldlj(samples: int = 1001) -> float:
    """Return the log dimensionless jerk of a minimum-jerk reach (amplitude and time free)."""
    tau = np.linspace(0.0, 1.0, samples)
    return log_dimensionless_jerk(30.0 * tau ** 2 * (1.0 - tau) ** 2, 1.0 / (samples - 1))


#: The log dimensionless jerk of a minimum-jerk reach of any amplitude and duration.
MIN_JERK_LDLJ = _min_jerk_ldlj()


def reach_smoothness(log: RunLog, edges: Sequence[int], rest: float = 0.05) -> list:
    """Return one record per reach (an episode of the `edges` columns above activation 0.5).

    A reach's movement runs from the last tick before its speed peak at which the TCP speed
    was below `rest` of the peak to the first such tick after it, or to the end of the episode
    if that comes first (a release that follows at once). Each record has the times,
    the amplitude (m), the peak speed, and the log dimensionless jerk of the speed profile
    beside that of a minimum-jerk reach (:data:`MIN_JERK_LDLJ`).
    """
    speed = tcp_speed(log.t, log.ee)
    dt = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1.0
    out = []
    for c in edges:
        active = log.edge_act[:, c] > 0.5
        starts = np.flatnonzero(active[1:] & ~active[:-1]) + 1
        for s in starts:
            stop = s + int(np.argmax(~active[s:])) if (~active[s:]).any() else len(active)
            peak = s + int(np.argmax(speed[s:stop])) if stop > s else s
            floor = rest * speed[peak]
            before = np.flatnonzero(speed[:peak] < floor)
            after = np.flatnonzero(speed[peak:] < floor)
            i0 = int(before[-1]) if before.size else 0
            i1 = peak + int(after[0]) if after.size else len(speed) - 1
            i1 = min(i1, max(stop, peak + 1), len(speed) - 1)
            out.append({'edge': log.edge_names[c], 't0': float(log.t[i0]),
                        't1': float(log.t[i1]),
                        'amplitude_m': float(np.linalg.norm(log.ee[i1] - log.ee[i0])),
                        'peak_speed': float(speed[peak]),
                        'ldlj': log_dimensionless_jerk(speed[i0:i1 + 1], dt),
                        'ldlj_min_jerk': MIN_JERK_LDLJ})
    return out


def _reach_columns(log: RunLog) -> list:
    """Return the columns of the reaches: transitions from ``holding`` to an offer."""
    return [i for i, n in enumerate(log.edge_names)
            if n.split('->')[0] == 'holding' and n.split('->')[1].startswith('offer_')]


def approach_phases(log: RunLog, receiving: Optional[str]) -> dict:
    """Return where the time from the first offer to the transfer goes (s, None: not reached).

    ``offer_to_arrival_s``: from the person's first offer to the TCP's first coming within
    :data:`ARRIVAL_DISTANCE` of the receiving hand; ``arrival_to_contact_s``: from there to
    :data:`CONTACT_DISTANCE`, where the contact cue that drives the release is full;
    ``contact_to_transfer_s``: from there to the transfer.
    """
    out = dict.fromkeys(APPROACH_KEYS)
    first = first_offer_time(log.cue_changes)
    if receiving not in ('left', 'right') or first is None:
        return out
    d = np.linalg.norm(log.ee - log.hands[receiving], axis=1)
    after = log.t >= first
    marks = [first]
    for radius in (ARRIVAL_DISTANCE, CONTACT_DISTANCE):
        inside = np.flatnonzero(after & (log.t >= marks[-1]) & (d <= radius))
        if inside.size == 0:
            break
        marks.append(float(log.t[inside[0]]))
    done = handover_time(log.events)
    if done is not None and len(marks) == 3 and done >= marks[-1]:
        marks.append(done)
    for key, a, b in zip(out, marks, marks[1:]):
        out[key] = float(b - a)
    return out


def motion_metrics(log: RunLog, dt: float, receiving: Optional[str]) -> dict:
    """Return how the arm moved: cap shares, speeds near the person, smoothness of the reaches."""
    reach_cols = _reach_columns(log)
    return {'cap_share': cap_shares(log.q_cmd, dt),
            'arrival_speed_mps': arrival_speed(log, receiving),
            'arrival_relative_speed_mps': arrival_speed(log, receiving, relative=True),
            'peak_speed_near_person_mps': peak_speed_near(log),
            'reaches': reach_smoothness(log, reach_cols),
            'approach': approach_phases(log, receiving)}


def cue_changes(times: np.ndarray, left: np.ndarray, right: np.ndarray, ready: np.ndarray,
                on: float = 0.5) -> list:
    """Derive cue changes from sampled intents of the person.

    Parameters
    ----------
    times : ndarray, shape (T,)
        Sample times (s).
    left, right : ndarray, shape (T,)
        Hand extension in [0, 1].
    ready : ndarray, shape (T,)
        Whether the person faces the robot and is near (1) or not (0), in [0, 1].
    on : float
        Threshold for a hand counting as offered and the person as ready.

    Returns
    -------
    list of CueChange
        A 'left'/'right' change when that hand becomes the only one out (while the person is
        ready) and was not the one indicated before; a 'both' change when both hands come out
        together while none was indicated (both out after one changes nothing); an 'away'
        change when readiness drops below `on` while a hand was indicated.

    """
    changes = []
    indicated = None  # the hand the person offers: 'left', 'right', 'both' or None
    for t, el, er, r in zip(times, left, right, ready):
        out_l, out_r, is_ready = el > on, er > on, r > on
        if indicated is not None and not is_ready:
            changes.append(CueChange(float(t), 'away'))
            indicated = None
        elif is_ready and out_l != out_r:  # exactly one hand out
            side = 'left' if out_l else 'right'
            if side != indicated:
                changes.append(CueChange(float(t), side))
                indicated = side
        elif is_ready and out_l and out_r and indicated is None:
            changes.append(CueChange(float(t), 'both'))
            indicated = 'both'
    return changes


def summarize(log: RunLog, dt: float, final_holder: Optional[str] = None) -> dict:
    """Return the evaluation record of one run (the `psm-handover-eval --json` content)."""
    reach_cols = _reach_columns(log)
    reactions = []
    for k, change in enumerate(log.cue_changes):
        entry = {'t': change.t, 'cue': change.kind,
                 'latency_s': reaction_latency(log, change)}
        if change.kind == 'away':
            later = log.cue_changes[k + 1:]
            entry['travel_towards_person_m'] = travel_towards(
                log, change, until=later[0].t if later else None)
        reactions.append(entry)
    outcome = outcome_from_events(log.events, final_holder)
    return {
        'outcome': outcome,
        'handover_time_s': handover_time(log.events),
        'handover_duration_s': handover_duration(log.events, log.cue_changes),
        'reversals': count_reversals(log.edge_act, log.edge_phase, reach_cols),
        'limit_ratio': limit_ratios(log.q_cmd, dt),
        'min_position_margin_rad': min_position_margin(log.q_cmd),
        'reactions': reactions,
        'path_length_m': path_length(log.ee),
        'jerk_integral': jerk_integral(log.q_cmd, dt),
        'motion': motion_metrics(log, dt, outcome),
        'events': [[float(t), n] for t, n in log.events],
    }
