"""Turn a recorded handover bag into a :class:`~psm_tools.analysis.RunLog` and extra series.

The time base is the controller's ticks: the header stamps of
``/handover_controller/desired_joint_states`` (the commanded joints of every tick), or, in a bag
without it, the receive stamps of the arm commands. Every other series is put on it by holding
the last value, each at its own header stamp where the message has one (the receive stamp of a
recorder under load lags by a period or more); only the events use their receive stamps.
"""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from handover_node import interfaces as ifc
from handover_node.motion.kinematics import PandaKinematics
from psm_tools.analysis import RunLog, cue_changes
from psm_tools.bagio import read_messages

__all__ = ['BagRun', 'load_run', 'hold_last']

ARM_TOPIC = ifc.ARM_COMMANDS
#: how handover_controller's ``/diagnostics`` status is named
CONTROLLER_STATUS = 'handover_controller:'


@dataclass
class BagRun:
    """A run read from a bag: the metric log and what plots need besides."""

    log: RunLog
    cue_names: list
    cues: np.ndarray
    q_meas: np.ndarray
    gripper_cmd: np.ndarray
    dominant: list
    graph: Optional[dict]
    topics: dict
    #: the last ``/diagnostics`` values of handover_controller (empty: none recorded)
    controller: dict = field(default_factory=dict)


def hold_last(t_query: np.ndarray, t_src: np.ndarray, values: np.ndarray,
              default: float = np.nan) -> np.ndarray:
    """Sample `values` (rows at times `t_src`) at `t_query` holding the last value before."""
    values = np.asarray(values, dtype=float)
    out_shape = (len(t_query),) + values.shape[1:]
    if len(t_src) == 0:
        return np.full(out_shape, default)
    idx = np.searchsorted(t_src, t_query, side='right') - 1
    out = values[np.clip(idx, 0, None)].copy()
    out[idx < 0] = default
    return out


def _series(msgs, topic, fn):
    """Return the (times, values) of a topic: header stamps where there is a header."""
    rows = [(_stamp(m, t), fn(m)) for top, t, m in msgs if top == topic]
    if not rows:
        return np.zeros(0), []
    return np.array([r[0] for r in rows]), [r[1] for r in rows]


def _stamp(msg, received_ns: int) -> float:
    """Return a message's header stamp (s), or its receive stamp if it has no header."""
    header = getattr(msg, 'header', None)
    if header is None:
        return received_ns * 1e-9
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def _xyz(p):
    return [p.x, p.y, p.z]


def load_run(bag_dir: str | pathlib.Path, arm_topic: str = ARM_TOPIC) -> BagRun:
    """Read a handover bag (as written by the demo's recorder) into a :class:`BagRun`.

    Raises
    ------
    ValueError
        If the bag holds no arm commands or no `/psm/named` messages.

    """
    msgs = read_messages(bag_dir)
    topics: dict = {}
    for top, _, _ in msgs:
        topics[top] = topics.get(top, 0) + 1
    t, desired = _series(msgs, ifc.DESIRED_JOINT_STATES, lambda m: list(m.position))
    if len(t) >= 4:
        desired = np.array(desired)
        q_cmd, gripper = desired[:, :7], desired[:, 7]
    else:
        t, q_cmd = _series(msgs, arm_topic, lambda m: list(m.data))
        if len(t) < 4:
            raise ValueError(f'{bag_dir}: fewer than 4 messages on {arm_topic}')
        q_cmd = np.array(q_cmd)
        t_g, g = _series(msgs, ifc.GRIPPER_COMMANDS, lambda m: list(m.data)[:1])
        gripper = hold_last(t, t_g, np.array(g) if g else np.zeros((0, 1)))[:, 0]
    t_named, named = _series(msgs, ifc.NAMED, lambda m: m)
    if not named:
        raise ValueError(f'{bag_dir}: no /psm/named messages')
    names = list(named[0].name)
    edges = [i for i, n in enumerate(names) if '->' in n]
    states = [i for i, n in enumerate(names) if '->' not in n]
    eff = np.array([np.asarray(m.effort, dtype=float) for m in named])
    pos = np.array([np.asarray(m.position, dtype=float) for m in named])
    t_js, js = _series(msgs, ifc.JOINT_STATES, lambda m: list(m.position[:7]))
    q_meas = hold_last(t, t_js, np.array(js) if js else np.zeros((0, 7)))
    kin = PandaKinematics()
    ee = np.array([kin.fk(q)[0] if np.all(np.isfinite(q)) else [np.nan] * 3 for q in q_meas])
    first = np.argmax(np.all(np.isfinite(ee), axis=1))
    ee[:first] = ee[first]
    hands = {}
    for side in ('left', 'right'):
        th, hp = _series(msgs, ifc.HUMAN_TOPICS[f'{side}_hand'], lambda m: _xyz(m.pose.position))
        hands[side] = hold_last(t, th, np.array(hp) if hp else np.zeros((0, 3)))
    t_cue, cue_msgs = _series(msgs, ifc.CUES, lambda m: m)
    cue_names = list(cue_msgs[0].name) if cue_msgs else []
    cues = hold_last(t, t_cue, np.array([list(m.position) for m in cue_msgs])
                     if cue_msgs else np.zeros((0, 0)))
    t_ev, ev = _series(msgs, ifc.EVENTS, lambda m: m.data)
    events = [(float(a), b) for a, b in zip(t_ev, ev)]
    t_st, st = _series(msgs, ifc.STATE, lambda m: m.data)
    graph, controller = None, {}
    for top, _, m in msgs:
        if top == ifc.GRAPH:
            graph = json.loads(m.data)
        elif top == ifc.DIAGNOSTICS:
            for status in m.status:
                if status.name.startswith(CONTROLLER_STATUS):
                    controller = {kv.key: kv.value for kv in status.values}
    log = RunLog(t=t, q_cmd=q_cmd, ee=ee, hands=hands,
                 edge_names=[names[i] for i in edges],
                 edge_act=hold_last(t, t_named, eff[:, edges], 0.0),
                 edge_phase=hold_last(t, t_named, pos[:, edges], 0.0),
                 state_names=[names[i] for i in states],
                 state_act=hold_last(t, t_named, eff[:, states], 0.0),
                 events=events)
    if cue_names:
        c = {n: cues[:, i] for i, n in enumerate(cue_names)}
        if {'extension_left', 'extension_right', 'readiness'} <= set(c):
            log.cue_changes = cue_changes(t, np.nan_to_num(c['extension_left']),
                                          np.nan_to_num(c['extension_right']),
                                          np.nan_to_num(c['readiness']))
    return BagRun(log=log, cue_names=cue_names, cues=cues, q_meas=q_meas, gripper_cmd=gripper,
                  dominant=list(zip(t_st.tolist(), st)), graph=graph, topics=topics,
                  controller=controller)
