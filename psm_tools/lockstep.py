"""Run one scenario in lock step, without DDS, and record what the evaluation measures.

The run is :class:`sim_bridge.system.HandoverSystem`, the one wiring of the four stages that the
nodes run over DDS (``make demo``, the integration tests): stepped one control period at a time,
deterministic and faster than real time, so that it measures the behaviour rather than scheduling
noise. This module only records each step into a :class:`~psm_tools.analysis.RunLog` and
computes the metrics (and the counterfactual run of a change of mind).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional

import numpy as np

from handover_node.decision.cues import CUE_NAMES
from psm_tools.analysis import RunLog, cue_changes, divergence_latency, summarize
from sim_bridge.person import person_poses, person_state
from sim_bridge.scenario import Scenario
from sim_bridge.system import HandoverSystem, SystemConfig

__all__ = ['LockstepResult', 'cut_before', 'intent', 'run_scenario']


@dataclasses.dataclass
class LockstepResult:
    """What one lock-step run produced."""

    scenario: str
    behaviour: str
    log: RunLog
    metrics: dict
    cue_names: list
    cues: np.ndarray
    gripper: np.ndarray
    q_meas: np.ndarray
    final_holder: str
    wall_time_s: float
    dt: float

    @property
    def real_time_factor(self) -> float:
        """Return simulated seconds per wall-clock second."""
        return float(self.log.t[-1] / self.wall_time_s) if self.wall_time_s > 0 else math.inf


def intent(scenario: Scenario, t: float, max_distance: float = 1.6,
           max_angle: float = math.radians(60.0)) -> tuple[float, float, float]:
    """Return what the person means at time `t`: (left extension, right extension, ready).

    `ready` is 1 when the torso is within `max_distance` of the robot base and faces it within
    `max_angle`, else 0. This is the ground truth that reaction times are measured from.
    """
    s = person_state(scenario, t)
    to_robot = math.atan2(-s.y, -s.x)
    off = abs((s.yaw - to_robot + math.pi) % (2 * math.pi) - math.pi)
    ready = float(math.hypot(s.x, s.y) <= max_distance and off <= max_angle)
    return s.left, s.right, ready


def cut_before(scenario: Scenario, t: float) -> Scenario:
    """Return `scenario` with the keyframes from time `t` on removed: the person holds still.

    The counterfactual of a change of mind whose cue registers at `t` (the keyframe that starts
    its ramp lies before `t` and is kept, so the person stays where the change began).
    """
    frames = tuple(f for f in scenario.timeline if f.t < t)
    return dataclasses.replace(scenario, name=f'{scenario.name}_cut_{t:g}', timeline=frames)


def run_scenario(scenario: Scenario, behaviour: str = 'psm',
                 config: Optional[SystemConfig] = None,
                 progress: Optional[Callable[[float, float], None]] = None,
                 counterfactual: bool = True) -> LockstepResult:
    """Run `scenario` with the `behaviour` 'psm' or 'fsm' and return the log and metrics.

    Parameters
    ----------
    scenario : Scenario
        The person's timeline.
    behaviour : str
        'psm' (phase-state machine) or 'fsm' (the discrete hybrid-automaton baseline).
    config : SystemConfig, optional
        The nodes' parameters (default: their parameter files); `behaviour` overrides psm_node's.
    progress : callable(t, duration), optional
        Called about once per simulated second.
    counterfactual : bool
        Also run the scenario cut just before the first change of mind (the second cue change)
        and add, to that reaction, ``latency_vs_counterfactual_s``: when the end effector's
        motion turned the new way relative to the run without the change
        (:func:`~psm_tools.analysis.divergence_latency`).

    """
    wall0 = time.perf_counter()
    base = config or SystemConfig()
    cfg = dataclasses.replace(base, psm_node={**base.psm_node, 'behaviour': behaviour})
    system = HandoverSystem(scenario, cfg)
    kin = system.motion.kin
    dt = system.sim.config.control_period
    n_ticks = int(round(scenario.duration / dt))
    rec = {k: [] for k in ('t', 'q', 'qm', 'ee', 'left', 'right', 'eact', 'ephase', 'sact',
                           'cues', 'grip', 'intent')}
    events = []
    next_report = 1.0
    for _ in range(n_ticks):
        step = system.step()
        out, cmd = step.psm, step.command
        events.extend(step.events)
        if out is None or cmd is None or cmd.output is None:
            continue  # the stages tick every period from the first one on
        t = step.t
        _, _, left, right = person_poses(scenario, t)
        rec['t'].append(t)
        rec['q'].append(cmd.output.q_cmd)
        rec['qm'].append(step.q_measured)
        rec['ee'].append(kin.fk(step.q_measured)[0])
        rec['left'].append(left)
        rec['right'].append(right)
        rec['eact'].append(out.edge_activations)
        rec['ephase'].append(out.edge_phases)
        rec['sact'].append(out.state_activations)
        rec['cues'].append(out.cues)
        rec['grip'].append(cmd.output.gripper)
        rec['intent'].append(intent(scenario, t))
        if progress is not None and t >= next_report:
            progress(t, scenario.duration)
            next_report += 1.0
    arr = {k: np.array(v) for k, v in rec.items()}
    d = system.decision
    log = RunLog(t=arr['t'], q_cmd=arr['q'], ee=arr['ee'],
                 hands={'left': arr['left'], 'right': arr['right']},
                 edge_names=list(d.edge_names), edge_act=arr['eact'],
                 edge_phase=arr['ephase'], state_names=list(d.states),
                 state_act=arr['sact'], events=events)
    it = arr['intent']
    log.cue_changes = cue_changes(arr['t'], it[:, 0], it[:, 1], it[:, 2])
    holder = system.sim.sim.holder
    core = system.motion.core
    system.close()
    metrics = summarize(log, dt, final_holder=holder)
    if core is not None:
        metrics['motion'].update(clipped_ticks=core.filter.clipped_ticks,
                                 slowed_ticks=core.tempo.slowed_ticks)
    metrics.update(scenario=scenario.name, behaviour=behaviour, duration_s=scenario.duration,
                   expected_outcome=scenario.outcome)
    if counterfactual and len(log.cue_changes) >= 2:
        change = log.cue_changes[1]
        cf = run_scenario(cut_before(scenario, change.t), behaviour, base,
                          counterfactual=False)
        metrics['reactions'][1]['latency_vs_counterfactual_s'] = divergence_latency(
            log, cf.log, change)
    return LockstepResult(scenario.name, behaviour, log, metrics, list(CUE_NAMES), arr['cues'],
                          arr['grip'], arr['qm'], holder, time.perf_counter() - wall0, dt)
