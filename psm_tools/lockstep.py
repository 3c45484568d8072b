"""Run one scenario in lock step, without DDS: person → PSM → controller → MuJoCo, tick by tick.

The same core objects the nodes wrap (:class:`~handover_node.psm_runner.HandoverPSM`,
:class:`~handover_node.controller.HandoverController`, :class:`~sim_bridge.physics.HandoverSim`,
the scenario player of :mod:`sim_bridge.human`) are stepped in a fixed order each control tick,
so a run is deterministic, faster than real time, and measures the behaviour itself rather than
scheduling noise. The ROS graph (`make demo`, the integration tests) runs the same objects over
DDS; the evaluation tool uses this runner.

Order of one tick (period `1 / command_rate`, 4 ms by default): perceive the person (at the
scenario's perception rate, with its noise and dropouts) → update cues and the hand targets →
PSM tick → controller tick → command the simulator → physics steps.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional

import numpy as np

from handover_node.controller import HandoverController
from handover_node.cues import CUE_NAMES
from handover_node.motion_config import MotionConfig
from handover_node.psm_runner import HandoverPSM, load_handover_config, default_handover_file
from psm_tools.analysis import RunLog, cue_changes, divergence_latency, summarize
from sim_bridge.bridge_core import BridgeConfig, VelocityFeedForward
from sim_bridge.human import Scenario, perceive, person_poses, person_state
from sim_bridge.physics import HandoverSim, SimConfig, steps_per_period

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
                 handover_file: Optional[str] = None,
                 motion_config: Optional[MotionConfig] = None,
                 hand_timeout: float = 0.5,
                 progress: Optional[Callable[[float, float], None]] = None,
                 counterfactual: bool = True) -> LockstepResult:
    """Run `scenario` with the `behaviour` 'psm' or 'fsm' and return the log and metrics.

    Parameters
    ----------
    scenario : Scenario
        The person's timeline.
    behaviour : str
        'psm' (phase-state machine) or 'fsm' (the discrete hybrid-automaton baseline).
    handover_file : str, optional
        Graph and cue mapping (default: config/handover.yaml).
    motion_config : MotionConfig, optional
        Motion primitives and limits (default: config/motion.yaml).
    hand_timeout : float
        A hand not perceived for this long (s) is dropped as a target (default offer pose).
    progress : callable(t, duration), optional
        Called about once per simulated second.
    counterfactual : bool
        Also run the scenario cut just before the first change of mind (the second cue change)
        and add, to that reaction, ``latency_vs_counterfactual_s``: when the end effector's
        motion turned the new way relative to the run without the change
        (:func:`~psm_tools.analysis.divergence_latency`).

    """
    wall0 = time.perf_counter()
    runner = HandoverPSM(load_handover_config(handover_file or default_handover_file()),
                         behaviour=behaviour)
    mcfg = motion_config or MotionConfig.from_yaml()
    ctl = HandoverController(mcfg, runner.states, runner.transitions)
    sim = HandoverSim(SimConfig(seed=scenario.seed))
    sim.reset()
    dt = 1.0 / mcfg.command_rate
    substeps = steps_per_period(dt, sim.timestep)
    ctl.reset(sim.joint_positions()[:7], sim.joint_velocities()[:7],
              gripper=sim.joint_positions()[7])
    # drive the arm as sim_bridge does: positions plus the feed-forward derived from them
    bcfg = BridgeConfig()
    feedforward = VelocityFeedForward(dt, bcfg.feedforward_time_constant)
    rng = np.random.default_rng(scenario.seed)
    period = 1.0 / scenario.perception.rate
    next_perception = 0.0
    last_seen = -math.inf
    n_ticks = int(round(scenario.duration / dt))
    rec = {k: [] for k in ('t', 'q', 'qm', 'ee', 'left', 'right', 'eact', 'ephase', 'sact',
                           'cues', 'grip', 'intent')}
    events = []
    next_report = 1.0
    for _ in range(n_ticks):
        t = sim.time
        torso, quat, left, right = person_poses(scenario, t)
        sim.set_human(torso, quat, left, right)
        if t + 1e-9 >= next_perception:
            next_perception += period
            seen = perceive(scenario, t, rng)
            if seen is not None:
                p_torso, p_quat, p_left, p_right = seen
                runner.update_pose('torso', p_torso, p_quat, t, 'panda_link0')
                runner.update_pose('left_hand', p_left, p_quat, t, 'panda_link0')
                runner.update_pose('right_hand', p_right, p_quat, t, 'panda_link0')
                ctl.set_hand_positions(p_left, p_right)
                last_seen = t
        if t - last_seen > hand_timeout:
            ctl.set_hand_positions(None, None)
        q_meas = sim.joint_positions()[:7]
        tcp, _ = ctl.kin.fk(q_meas)
        runner.update_tcp(tcp, t, 'panda_link0')
        out = runner.tick(t, dt)
        ctl.set_cues(dict(zip(CUE_NAMES, out.cues.tolist())))
        ctl.set_measured_gripper(float(sim.joint_positions()[7]))
        cmd = ctl.tick(out.activations, out.phases, out.phase_velocities)
        runner.set_release_refused(ctl.release_refused, t)
        sim.set_arm_command(cmd.q_cmd, feedforward.update(cmd.q_cmd, t))
        sim.set_gripper_command(cmd.gripper)
        sim.step(substeps)
        events.extend(sim.pop_events())
        rec['t'].append(t)
        rec['q'].append(cmd.q_cmd)
        rec['qm'].append(q_meas)
        rec['ee'].append(tcp)
        rec['left'].append(left)
        rec['right'].append(right)
        rec['eact'].append(out.edge_activations)
        rec['ephase'].append(out.edge_phases)
        rec['sact'].append(out.state_activations)
        rec['cues'].append(out.cues)
        rec['grip'].append(cmd.gripper)
        rec['intent'].append(intent(scenario, t))
        if progress is not None and t >= next_report:
            progress(t, scenario.duration)
            next_report += 1.0
    arr = {k: np.array(v) for k, v in rec.items()}
    log = RunLog(t=arr['t'], q_cmd=arr['q'], ee=arr['ee'],
                 hands={'left': arr['left'], 'right': arr['right']},
                 edge_names=list(runner.edge_names), edge_act=arr['eact'],
                 edge_phase=arr['ephase'], state_names=list(runner.states),
                 state_act=arr['sact'], events=events)
    it = arr['intent']
    log.cue_changes = cue_changes(arr['t'], it[:, 0], it[:, 1], it[:, 2])
    holder = sim.holder
    sim.close()
    metrics = summarize(log, dt, final_holder=holder)
    metrics.update(scenario=scenario.name, behaviour=behaviour, duration_s=scenario.duration,
                   expected_outcome=scenario.outcome)
    if counterfactual and len(log.cue_changes) >= 2:
        change = log.cue_changes[1]
        cf = run_scenario(cut_before(scenario, change.t), behaviour, handover_file, mcfg,
                          hand_timeout, counterfactual=False)
        metrics['reactions'][1]['latency_vs_counterfactual_s'] = divergence_latency(
            log, cf.log, change)
    return LockstepResult(scenario.name, behaviour, log, metrics, list(CUE_NAMES), arr['cues'],
                          arr['grip'], arr['qm'], holder, time.perf_counter() - wall0, dt)
