"""Plain-Python bringup of the simulated handover (`launch` is not installable from PyPI).

Starts the same executables with the same parameter files as `launch/handover.launch.py`, each
as its own process on the caller's ROS domain, plus the MCAP recorder:

- `sim_bridge` (MuJoCo, the `/clock` source; its physics starts once the controller and the
  person are connected, as under `ros2 launch`),
- `human_sim` (the scripted person, or `psm-bag-play --clock` of a recorded pose bag, in which
  case the bridge follows that clock),
- `psm_node`, `handover_controller` (on simulated time),
- `scene_publisher` (`/robot_description` and the scene's markers for a viewer, in the bag too),
- `psm-bag-record` (every topic into `<run>/bag`).

The run lasts the scenario's duration in simulated time, with a progress line per simulated
second, then everything is stopped with SIGINT (the recorder last, so the bag is complete).

The processes talk over the DDS transport the launch file gives them by default, UDP
(:data:`DEFAULT_TRANSPORT`, Fast DDS's ``FASTDDS_BUILTIN_TRANSPORTS``): a process killed or
stopped while it pushes into a reader's shared-memory port can leave that path dead for good
(docs/faults.md).
"""

from __future__ import annotations

import os
import pathlib
import signal
import sys
import time
from typing import Callable, Optional, Sequence

from handover_node.config_files import config_dir
from handover_node.interfaces import (ARM_COMMANDS, CLOCK, CUES, GRIPPER_COMMANDS, JOINT_STATES,
                                      NAMED, TORSO)
from psm_tools.procs import NodeProcess, python_module_cmd, stop_all
from sim_bridge.bridge_core import BridgeConfig

__all__ = ['Bringup', 'NODE_NAMES', 'TRANSPORTS', 'DEFAULT_TRANSPORT', 'transport_env',
           'set_sim_paused']

NODE_NAMES = ('sim_bridge', 'human_sim', 'psm_node', 'handover_controller', 'scene_publisher')
#: the DDS transports the nodes can be run on (values of Fast DDS's FASTDDS_BUILTIN_TRANSPORTS)
TRANSPORTS = ('UDPv4', 'SHM', 'DEFAULT')
#: the nodes' transport unless told otherwise, as the launch file's ``dds_transport``
DEFAULT_TRANSPORT = 'UDPv4'


def transport_env(transport: str) -> dict:
    """Return the environment that runs a process's DDS on ``transport`` (one of TRANSPORTS)."""
    if transport not in TRANSPORTS:
        raise ValueError(f'transport: expected one of {", ".join(TRANSPORTS)}, '
                         f'got {transport!r}')
    return {'FASTDDS_BUILTIN_TRANSPORTS': transport}


def _ros_args(params_file: pathlib.Path, **overrides) -> list:
    """Return ``--ros-args --params-file FILE -p k:=v ...`` (booleans as true/false)."""
    args = ['--ros-args', '--params-file', str(params_file)]
    for key, value in overrides.items():
        if isinstance(value, bool):
            value = 'true' if value else 'false'
        args += ['-p', f'{key}:={value}']
    return args


def set_sim_paused(paused: bool, timeout: float = 20.0) -> None:
    """Pause (True) or resume (False) the simulator through its ``~/set_pause`` service."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import SetBool
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('psm_bringup_set_pause', context=context)
    try:
        client = node.create_client(SetBool, '/sim_bridge/set_pause')
        if not client.wait_for_service(timeout_sec=timeout):
            raise RuntimeError('/sim_bridge/set_pause did not appear')
        future = client.call_async(SetBool.Request(data=bool(paused)))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin_until_future_complete(future, timeout_sec=timeout)
        executor.shutdown()
        if not future.done() or not future.result().success:
            raise RuntimeError(f'the simulator did not take set_pause({paused})')
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


class Bringup:
    """Start, run and stop the simulated handover as separate ROS 2 processes.

    Parameters
    ----------
    run_dir : path
        Folder for the bag and the per-process logs.
    scenario : str
        Scenario file (or name in config/scenarios), for `human_sim` and the duration.
    behaviour : str
        'psm' or 'fsm'.
    real_time_factor : float
        Simulation speed (1.0 = real time).
    pose_bag : path, optional
        Play the person's poses from this bag (with `/clock`) instead of running `human_sim`.
    record : bool
        Record every topic into `<run_dir>/bag`.
    echo : bool
        Print the nodes' output as it comes.
    env : dict, optional
        Extra environment variables of the processes.
    transport : str
        The nodes' DDS transport, one of :data:`TRANSPORTS` (``FASTDDS_BUILTIN_TRANSPORTS``).
    lockstep : bool
        Run the clock in lockstep (the bridge's physics, or the bag player's ``/clock``, waits for
        each period's command), so that no node misses a tick on a loaded machine; the
        real-time factor is then an upper bound.
    controller_params : dict, optional
        handover_controller parameters over its parameter file (``motion_config``, ...).

    """

    def __init__(self, run_dir: str | pathlib.Path, scenario: str, behaviour: str = 'psm',
                 real_time_factor: float = 1.0, pose_bag: Optional[str] = None,
                 record: bool = True, echo: bool = False,
                 env: Optional[dict] = None, lockstep: bool = False,
                 controller_params: Optional[dict] = None,
                 transport: str = DEFAULT_TRANSPORT) -> None:
        """Prepare the bringup; nothing is started yet."""
        self.run_dir = pathlib.Path(run_dir)
        self.scenario = scenario
        self.behaviour = behaviour
        self.rtf = float(real_time_factor)
        self.pose_bag = pose_bag
        self.record = record
        self.echo = echo
        self.env = {**transport_env(transport), **(env or {})}
        self.lockstep = bool(lockstep)
        self.controller_params = dict(controller_params or {})
        self.procs: list[NodeProcess] = []
        self.bag_dir = self.run_dir / 'bag'
        # /clock of a replayed bag: the bridge's own control rate
        self.clock_rate = 1.0 / BridgeConfig().control_period

    # --------------------------------------------------------------------------- processes
    def _start(self, name: str, cmd: Sequence[str]) -> NodeProcess:
        proc = NodeProcess(cmd, name=name, env=self.env,
                           log_path=self.run_dir / 'logs' / f'{name}.log', echo=self.echo)
        self.procs.append(proc)
        return proc

    def start(self, timeout: float = 60.0) -> None:
        """Start the recorder and the nodes, wait until all are up, then un-pause the physics."""
        cfg = config_dir()
        self.run_dir.mkdir(parents=True, exist_ok=True)
        follow = self.pose_bag is not None
        if self.record:  # subscribed to every topic before any node publishes
            self._start('recorder', python_module_cmd(
                'psm_tools.bag_record', '--out', str(self.bag_dir), '--all', '--package',
                '--ros-args', '-p', 'use_sim_time:=true'))
            self._wait_nodes(timeout)
        self._start('sim_bridge', python_module_cmd(
            'sim_bridge.bridge_node', *_ros_args(
                cfg / 'sim_bridge.yaml', real_time_factor=self.rtf, lockstep=self.lockstep,
                # with a recorder, the physics also waits until it hears every node
                start_paused=self.record and not follow,
                **({'clock_mode': 'follow'} if follow else {}))))
        self._start('psm_node', python_module_cmd(
            'handover_node.psm_node', *_ros_args(cfg / 'psm_node.yaml', use_sim_time=True,
                                                 behaviour=self.behaviour)))
        self._start('handover_controller', python_module_cmd(
            'handover_node.controller_node', *_ros_args(cfg / 'handover_controller.yaml',
                                                        use_sim_time=True,
                                                        **self.controller_params)))
        self._start('scene_publisher', python_module_cmd(
            'handover_node.scene_node', *_ros_args(cfg / 'scene_publisher.yaml',
                                                   use_sim_time=True)))
        if not follow:
            self._start('human_sim', python_module_cmd(
                'sim_bridge.human_sim_node', *_ros_args(
                    cfg / 'human_sim.yaml', use_sim_time=True, scenario=self.scenario,
                    exit_at_end=False)))
        self._wait_nodes(timeout)
        if self.record and not follow:
            self._wait_recorder_matched(timeout)
            set_sim_paused(False)
        if follow:
            self._start('bag_play', python_module_cmd(
                'psm_tools.bag_play', str(self.pose_bag), '--clock', str(self.clock_rate),
                '--rate', str(self.rtf), '--wait-subscribers', '20', '--quiet',
                *(['--lockstep', ARM_COMMANDS] if self.lockstep else [])))

    def respawn(self, name: str, sig: int = signal.SIGKILL, timeout: float = 10.0) -> NodeProcess:
        """Kill the node ``name`` with ``sig`` and start it again with the same command line.

        What a launch file's ``respawn`` does after a crash; the new process appends to the
        same log. Returns the new process.
        """
        old = next(p for p in self.procs if p.name == name and p.running())
        os.killpg(old.pid, sig)
        old.wait(timeout)
        old.close_log()
        new = NodeProcess(old.cmd, name=name, env=self.env,
                          log_path=self.run_dir / 'logs' / f'{name}.log', echo=self.echo)
        self.procs[self.procs.index(old)] = new
        return new

    def _wait_recorder_matched(self, timeout: float) -> None:
        """Wait until the recorder's subscriptions of the nodes' streams have publishers."""
        from psm_tools.waiting import wait_for
        recorder = next(p for p in self.procs if p.name == 'recorder')
        topics = [CLOCK, JOINT_STATES, ARM_COMMANDS, GRIPPER_COMMANDS, NAMED, CUES, TORSO]

        def matched() -> bool:
            return all(any(line.endswith(f'matched {t}') for line in recorder.lines)
                       for t in topics)
        wait_for(matched, timeout=timeout, period=0.1, raise_on_timeout=True,
                 what='the recorder to hear every node')

    def _wait_nodes(self, timeout: float) -> None:
        """Wait until every started node is visible in the ROS graph."""
        import rclpy
        from psm_tools.waiting import wait_for
        expected = {p.name for p in self.procs} - {'recorder'}
        if self.record:
            expected.add('psm_bag_record')
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node('psm_bringup_probe', context=context)
        try:
            def up() -> bool:
                for p in self.procs:
                    if not p.running():
                        raise RuntimeError(f'{p.name} exited with code {p.returncode}:\n'
                                           + '\n'.join(p.lines[-30:]))
                return expected <= set(node.get_node_names())
            wait_for(up, timeout=timeout, period=0.2)
        finally:
            node.destroy_node()
            rclpy.shutdown(context=context)

    # --------------------------------------------------------------------------- running
    def run(self, duration: float, progress: Optional[Callable[[float, str], None]] = None,
            wall_timeout: Optional[float] = None,
            until: Optional[Callable[[float, str], bool]] = None) -> float:
        """Wait until `duration` s of simulated time have passed; return the last sim time seen.

        `progress(t, state)` is called about once per simulated second with the PSM's
        `/psm/state`; `until(t, state)`, on every message, ends the wait early when it returns
        True. Raises RuntimeError if a node dies or the clock stalls past `wall_timeout`.
        """
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import String
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node('psm_bringup_monitor', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        seen = {'t': 0.0, 'state': ''}
        node.create_subscription(Clock, '/clock', lambda m: seen.__setitem__(
            't', m.clock.sec + 1e-9 * m.clock.nanosec), 10)
        node.create_subscription(String, '/psm/state',
                                 lambda m: seen.__setitem__('state', m.data), 10)
        limit = wall_timeout if wall_timeout is not None else 3.0 * duration / max(
            self.rtf, 0.05) + 60.0
        start = time.monotonic()
        next_report = 1.0
        try:
            while seen['t'] < duration:
                executor.spin_once(timeout_sec=0.05)
                if until is not None and until(seen['t'], seen['state']):
                    break
                for p in self.procs:
                    if not p.running() and p.name not in ('bag_play',):
                        raise RuntimeError(f'{p.name} exited with code {p.returncode}:\n'
                                           + '\n'.join(p.lines[-30:]))
                if time.monotonic() - start > limit:
                    tails = '\n'.join(f'{q.name}: ' + ' | '.join(q.lines[-3:])
                                      for q in self.procs)
                    raise RuntimeError(f'simulated time stalled at {seen["t"]:.2f} s (not '
                                       f'at {duration:g} s after {limit:.0f} s of wall time); '
                                       'the last output:\n' + tails)
                if progress is not None and seen['t'] >= next_report:
                    progress(seen['t'], seen['state'])
                    next_report = float(int(seen['t']) + 1)
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)
        return seen['t']

    def stop(self) -> dict:
        """Stop the nodes, then the recorder (so the bag holds everything); return exit codes."""
        nodes = [p for p in self.procs if p.name != 'recorder']
        codes = stop_all(list(reversed(nodes)), timeout=10.0)
        codes.update(stop_all([p for p in self.procs if p.name == 'recorder'], timeout=20.0))
        return codes

    def __enter__(self) -> 'Bringup':
        """Return self; the processes start with :meth:`start`."""
        return self

    def __exit__(self, *exc) -> None:
        """Stop whatever is still running."""
        if any(p.running() for p in self.procs):
            self.stop()


def _print_progress(duration: float):
    def report(t: float, state: str) -> None:
        bar = '#' * int(30 * min(t / duration, 1.0))
        print(f'\r[{bar:30s}] {t:5.1f}/{duration:.0f} s  {state[:60]:60s}', end='',
              file=sys.stderr, flush=True)
    return report


if __name__ == '__main__':  # a quick manual run: python -m psm_tools.bringup SCENARIO
    scen = sys.argv[1] if len(sys.argv) > 1 else 'left_hand'
    b = Bringup(pathlib.Path('runs') / f'bringup_{os.getpid()}', scen, echo=True)
    with b:
        b.start()
        b.run(20.0, _print_progress(20.0))
