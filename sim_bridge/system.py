"""The simulated handover as one ROS-free system: the single wiring of its four stages.

========================  ===========================================  =====================
stage                     class                                        node that runs it
========================  ===========================================  =====================
person and perception     :class:`~sim_bridge.person.PersonPlayer`     human_sim
cues, mapping, PSM        :class:`~handover_node.decision.handover_psm.HandoverPSM`  psm_node
mixing, limits, commands  :class:`~handover_node.motion.stage.ControllerStage`  handover_controller
physics                   :class:`~sim_bridge.bridge_core.BridgeCore`  sim_bridge
========================  ===========================================  =====================

:meth:`HandoverSystem.step` advances one control period of simulated time the way the four
nodes do over DDS on ``/clock``, and makes the same calls on the same stage objects:

1. the simulator steps its physics with the commands it holds and, at the new time ``t``,
   publishes its clock and joint states (the controller receives them before its tick);
2. every stage whose period is due at ``t`` ticks, each on a
   :class:`~handover_node.schedule.TickGrid` of its period, as the nodes' tickers do on
   ``/clock``: the person samples what a tracker sees, the PSM ticks on the inputs that arrived
   before ``t``, the controller ticks on the PSM's output of the same ``t`` (it waits for it,
   ``wait_for_psm``) and the joint states of ``t``;
3. what the stages published at ``t`` reaches its subscribers after their ticks at ``t``: the
   poses reach the PSM, the controller and the simulated person; the TCP pose, the release
   interlock's state and the tempo reach the PSM; the TCP pose and the PSM's dominant state (on
   a change, as ``/psm/state``) reach a person who watches the robot
   (:class:`~sim_bridge.reactive_person.ReactivePerson`); the commands reach the simulator
   before it steps again.

The messages the nodes exchange carry nothing the calls here do not: every decision (ages,
staleness, phase velocities, the interlock's edge, the TCP rate, the start of the physics) is
made inside the stages. A run is deterministic for a scenario and its seed.
"""

from __future__ import annotations

import dataclasses
from typing import Any, List, Mapping, Optional, Tuple

import numpy as np

from handover_node.decision.cues import CUE_NAMES
from handover_node.decision.handover_psm import PSMOutputs
from handover_node.decision.parameters import build_decision, SPECS as PSM_SPECS
from handover_node.motion.parameters import build_motion
from handover_node.motion.stage import ControllerStage, ControllerStep
from handover_node.parameters import defaults
from handover_node.quaternions import rot_to_quat_xyzw
from handover_node.robot import BASE_FRAME
from handover_node.schedule import TickGrid
from sim_bridge.bridge_core import BridgeCore
from sim_bridge.parameters import bridge_config
from sim_bridge.reactive_person import person_stage
from sim_bridge.scenario import Scenario

__all__ = ['SystemConfig', 'StepRecord', 'HandoverSystem']

_PARTS = ('torso', 'left_hand', 'right_hand')


@dataclasses.dataclass(frozen=True)
class SystemConfig:
    """The parameters of the four nodes, as ``ros2 run ... --ros-args -p name:=value`` sets them.

    Each mapping overrides the defaults of that node's parameter specs (the values of
    ``config/<node>.yaml``); empty mappings run the system as ``make demo`` does.

    Attributes
    ----------
    psm_node : mapping
        psm_node's parameters (``behaviour``, ``cues.*``, ``gains.*``, ``handover_file``, ...).
    handover_controller : mapping
        handover_controller's parameters (``rate``, timeouts, ``motion_config``, ...).
    sim_bridge : mapping
        sim_bridge's parameters (rates, ``command_timeout``, ``velocity_feedforward``, ...);
        ``seed`` is the scenario's.

    """

    psm_node: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    handover_controller: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    sim_bridge: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    @classmethod
    def for_behaviour(cls, behaviour: str, **psm_node: Any) -> 'SystemConfig':
        """Return the default system with psm_node's ``behaviour`` (and other parameters)."""
        return cls(psm_node={'behaviour': behaviour, **psm_node})


@dataclasses.dataclass(frozen=True)
class StepRecord:
    """What one step produced, for logs and metrics.

    Attributes
    ----------
    t : float
        Simulated time (s) at which the stages ticked.
    psm : PSMOutputs or None
        The PSM's outputs if it ticked.
    command : ControllerStep or None
        The controller's output if it ticked (None before its first joint state).
    q_measured : ndarray, shape (7,)
        The measured arm joints at ``t``.
    perceived : tuple or None
        ``(torso, quat_xyzw, left, right)`` the tracker published at ``t``, if any.
    events : list of (float, str)
        Simulator events of the physics step that ended at ``t``.

    """

    t: float
    psm: Optional[PSMOutputs]
    command: Optional[ControllerStep]
    q_measured: np.ndarray
    perceived: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    events: List[Tuple[float, str]]


class HandoverSystem:
    """Person → perception → cues → PSM → controller → simulator, one control period a step.

    Parameters
    ----------
    scenario : Scenario
        The person's timeline, perception and seed (the simulator's reset seed too).
    config : SystemConfig
    controller_stage : ControllerStage, optional
        A stage to reuse (its motion library is learned once); built from ``config`` if None.
    person : PoseSource, optional
        What the tracker publishes: an object with ``period`` (s) and ``sample(now_ns)`` that
        returns ``(t, (torso, quat_xyzw, left, right) or None)`` as
        :meth:`~sim_bridge.person.PersonPlayer.sample` does (a body tracker's stream of the same
        person, say); the scenario's person stage if None
        (:func:`~sim_bridge.reactive_person.person_stage`).

    """

    def __init__(self, scenario: Scenario, config: SystemConfig,
                 controller_stage: Optional[ControllerStage] = None,
                 person: Optional[Any] = None) -> None:
        """Build the four stages, connect them and start the physics (as the bridge does)."""
        self.scenario = scenario
        self.config = config
        self.sim = BridgeCore(bridge_config({**config.sim_bridge, 'seed': scenario.seed,
                                             'start_when_connected': True}))
        # timeline = simulated time
        self.person = person if person is not None else person_stage(scenario, start_ns=0)
        #: a person who watches the robot is handed the TCP pose and the PSM's state
        self._watcher = self.person if getattr(self.person, 'watches_robot', False) else None
        self._dominant: Optional[str] = None
        self.decision = build_decision(config.psm_node)
        self.motion = controller_stage or build_motion(config.handover_controller)
        self.motion.set_graph(self.decision.states, self.decision.transitions, 0.0)
        psm_rate = config.psm_node.get('rate', defaults(PSM_SPECS)['rate'])
        self._grids = {
            'person': TickGrid(_ns(self.person.period)),
            'psm': TickGrid(_ns(1.0 / psm_rate)),
            'controller': TickGrid(_ns(1.0 / self.motion.config.rate)),
        }
        self._pending_commands: Optional[ControllerStep] = None
        self.sim.inputs_connected(True)  # every stage is here from the start

    @property
    def time(self) -> float:
        """Return the simulated clock (s)."""
        return self.sim.sim.time

    def step(self) -> StepRecord:
        """Advance one control period (see the module docstring) and return what happened."""
        sim = self.sim
        events = sim.tick() if not sim.paused else []
        t = sim.sim.time
        t_ns = _ns(t)
        q_all = sim.sim.joint_positions()
        dq_all = sim.sim.joint_velocities()
        if sim.publish_joint_states_now():
            self.motion.on_joint_state(q_all[:7].copy(), dq_all[:7].copy(), float(q_all[7]), t)
        perceived = None
        if self._grids['person'].due(t_ns):
            _, perceived = self.person.sample(t_ns)
        out = None
        if self._grids['psm'].due(t_ns):
            out = self.decision.tick(t)
            self.motion.on_psm(out.state_activations, out.edge_activations, out.edge_phases,
                               out.edge_phase_velocities, t)
            self.motion.on_cues(dict(zip(CUE_NAMES, out.cues.tolist())), t)
            if self._watcher is not None and out.dominant[1] != self._dominant:
                self._dominant = out.dominant[1]  # psm_node publishes /psm/state on a change
                self._watcher.see_state(self._dominant, t_ns)
        command = None
        if self._grids['controller'].due(t_ns):
            command = self.motion.tick(t)
        self._deliver(t, perceived, command)
        return StepRecord(t, out, command, q_all[:7].copy(), perceived, events)

    def _deliver(self, t: float, perceived, command: Optional[ControllerStep]) -> None:
        """Hand what the stages published at ``t`` to their subscribers."""
        if perceived is not None:
            torso, quat, left, right = perceived
            for part, pos in zip(_PARTS, (torso, left, right)):
                self.decision.receive_pose(part, pos, quat, t, BASE_FRAME, t)
                self.sim.receive_human(part, pos, quat if part == 'torso' else None, t,
                                       BASE_FRAME)
            self.motion.receive_hand('left', left, t)
            self.motion.receive_hand('right', right, t)
        if command is None:
            return
        if command.tcp is not None:
            pos, rot = command.tcp
            self.decision.receive_tcp(pos, t, BASE_FRAME, rot_to_quat_xyzw(rot), t)
            if self._watcher is not None:
                self._watcher.see_tcp(pos, _ns(t))
        if command.release_refused is not None:
            self.decision.receive_release_refused(command.release_refused, t)
        if command.tempo is not None:
            self.decision.receive_tempo(command.tempo, t)
        if command.output is not None:
            self.sim.on_arm_command(command.output.q_cmd)
        if command.gripper is not None:
            self.sim.on_gripper_command([command.gripper])

    def close(self) -> None:
        """Release the simulator."""
        self.sim.sim.close()


def _ns(seconds: float) -> int:
    """Return integer nanoseconds of a time or period in seconds."""
    return int(round(seconds * 1e9))
