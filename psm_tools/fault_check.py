"""The invariants of a fault run, checked from its recording.

Each check returns ``(held, detail)``; :func:`check_run` runs those that apply to a run:

- ``limits``: every arm command within the Panda's position, velocity, acceleration and jerk
  limits, differentiated at the control period in the order the commands were published (as
  the arm consumes them), separately for each controller process; no NaN; the gripper command in
  [0, 0.04] m;
- ``object``: the object is never dropped, and released only into a hand (the simulator hands it
  over only to a hand within reach: a release elsewhere drops it);
- ``nodes``: no node exited other than the one the fault killed, and every node still publishes
  its stream in the last simulated second of the run;
- ``streams``: every command stream the arm received (the first, and each after the simulator
  held the arm on its command timeout) started within one period at the velocity limit of the
  joints measured as its first command came (sim_bridge's ``stream_start_step_max``);
- ``restart``: a restarted controller's first command is the measured joint position (no jump:
  within one period at the velocity limit, as sim_bridge measured it when the command came;
  one restarted before sim_bridge's command timeout ran out continues the stream instead, and
  passes if the arm took its commands with no timeout and no rejected discontinuity),
  a restarted psm_node resumed at the state the events imply (holding with the object in the
  gripper, home otherwise);
- ``bag``: a bag whose recorder was stopped by a signal decodes completely with the ``mcap``
  readers and holds every ``/clock`` period up to its end.
"""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Dict, List, Sequence, Tuple

import numpy as np

from handover_node import interfaces as topics
from handover_node.decision.resume import resume_point
from psm_tools.analysis import limit_ratios, min_position_margin
from psm_tools.bagio import read_recorded
from sim_bridge.bridge_core import BridgeConfig

__all__ = ['RunRecord', 'check_run', 'check_limits', 'check_object', 'check_streams',
           'check_bag', 'bridge_values', 'PERIOD']

#: The control period (s) the commands are differentiated at.
PERIOD = 0.004
#: The farthest a stream's first command may be from the measured joints, in periods at the
#: velocity limit (sim_bridge's ``stream_start_step``): beyond it the arm would have to jump.
MAX_START_STEP = 1.0
#: s: sim_bridge's command timeout, after which it holds the arm.
COMMAND_TIMEOUT = BridgeConfig().command_timeout
#: The stream each node publishes on every tick (what "still answering" means for it).
ANSWERS = {'psm_node': topics.NAMED, 'handover_controller': topics.DESIRED_JOINT_STATES,
           'sim_bridge': topics.JOINT_STATES, 'human_sim': topics.TORSO}


@dataclasses.dataclass
class RunRecord:
    """What a fault run leaves besides its bag: exits, restarts and the restarted nodes' logs."""

    bag: pathlib.Path
    exit_codes: Dict[str, int]
    #: (node, sim time of the restart, output of the restarted process)
    restarts: List[Tuple[str, float, str]] = dataclasses.field(default_factory=list)
    #: the recorder was stopped by a signal mid-run
    recorder_signalled: bool = False
    #: invariants the fault's injector checked itself (``{name: (held, detail)}``)
    extra: Dict[str, Tuple[bool, str]] = dataclasses.field(default_factory=dict)


def _stamp(msg) -> float:
    """Return a header stamp in seconds."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def check_limits(segments: Sequence[np.ndarray], gripper: np.ndarray) -> Tuple[bool, str]:
    """Check each controller's command stream (n, 7) and the gripper commands."""
    worst = {'velocity': 0.0, 'acceleration': 0.0, 'jerk': 0.0}
    margin = np.inf
    for q in segments:
        if len(q) == 0:
            continue
        if not np.all(np.isfinite(q)):
            return False, 'a non-finite arm command'
        for k, v in limit_ratios(q, PERIOD).items():
            worst[k] = max(worst[k], v)
        margin = min(margin, min_position_margin(q))
    if len(gripper) and not (np.all(np.isfinite(gripper)) and np.all(gripper >= 0.0)
                             and np.all(gripper <= 0.04 + 1e-12)):
        return False, 'a gripper command outside [0, 0.04] m'
    held = all(v <= 1.0 + 1e-9 for v in worst.values()) and margin >= 0.0
    return held, (f'v {worst["velocity"]:.2f}, a {worst["acceleration"]:.2f}, '
                  f'j {worst["jerk"]:.2f} of the limits')


def check_object(events: Sequence[str]) -> Tuple[bool, str]:
    """Check that nothing was dropped (a release without a hand drops the object)."""
    if topics.EVENT_DROPPED in events:
        return False, 'the object was dropped'
    hands = [e.split(':', 1)[1] for e in events if e.startswith(topics.EVENT_HANDED_OVER)]
    return True, f'handed to {", ".join(hands)}' if hands else 'kept'


def check_bag(bag: pathlib.Path) -> Tuple[bool, str]:
    """Decode every message with the mcap readers; /clock must have no missing period."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    count, clock = 0, []
    for path in sorted(pathlib.Path(bag).glob('*.mcap')):
        with open(path, 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, _, decoded in reader.iter_decoded_messages():
                count += 1
                if channel.topic == topics.CLOCK:
                    clock.append(decoded.clock.sec + 1e-9 * decoded.clock.nanosec)
    if not clock:
        return False, 'no /clock in the bag'
    gaps = np.diff(np.sort(np.unique(np.round(np.array(clock) / PERIOD))))
    missing = int(np.sum(gaps[gaps > 1] - 1))
    return missing == 0, f'{count} messages decoded, {missing} /clock periods missing'


#: A pause this long (s) between two commands, after a controller restart, starts a new stream.
RESTART_GAP = 0.1


def _segments(msgs, restarts: Sequence[Tuple[str, float, str]]):
    """Split the commands (in publication order) into the streams one consumer saw.

    A new stream starts where a restarted controller took over (the restart time is the
    monitor's view of the clock, a little behind the killed process's last tick: the longest
    pause, of at least :data:`RESTART_GAP`, from just before it on) and where the stamps go back
    by more than a period (a restarted simulator's new clock; ``msgs`` in the order received),
    and after a pause longer than the simulator's command timeout (it held the arm).
    Returns the commands, the streams' first indices, the streams and the gripper commands.
    """
    cuts = sorted(t for name, t, _ in restarts if name == 'handover_controller')
    commands = [m for topic, _, m in msgs if topic == topics.DESIRED_JOINT_STATES]
    stamps = [_stamp(m) for m in commands]
    starts = {0}
    for cut in cuts:
        # the restart's pause (a process start: longer than the ticks a loaded machine misses)
        window = [i for i in range(1, len(stamps)) if cut - 0.5 <= stamps[i] <= cut + 10.0
                  and stamps[i] - stamps[i - 1] > RESTART_GAP]
        if window:
            starts.add(max(window, key=lambda i: stamps[i] - stamps[i - 1]))
    starts |= {i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1] - PERIOD}
    # a pause longer than the simulator's command timeout: it held the arm, and the commands
    # after it are a new stream to the arm (checked by ``streams`` against the measured joints)
    starts |= {i for i in range(1, len(stamps)) if stamps[i] - stamps[i - 1] > COMMAND_TIMEOUT}
    bounds = sorted(starts) + [len(commands)]
    segments = [np.array([list(m.position[:7]) for m in commands[a:b]],
                         dtype=float).reshape(-1, 7) for a, b in zip(bounds, bounds[1:])]
    return commands, bounds[:-1], segments, np.array([m.position[7] for m in commands])


def bridge_values(msgs) -> List[Tuple[float, Dict[str, str]]]:
    """Return sim_bridge's ``/diagnostics`` values in the order recorded: ``[(stamp, values)]``."""
    out = []
    for topic, _, m in msgs:
        if topic == topics.DIAGNOSTICS:
            for status in m.status:
                if status.name == 'sim_bridge':
                    out.append((_stamp(m), {kv.key: kv.value for kv in status.values}))
    return out


def _controller_restart(bridge: List[Tuple[float, Dict[str, str]]], t: float) -> Tuple[bool, str]:
    """Check the first command of the stream the arm received after a controller restart at t.

    The arm's side measures it: sim_bridge reports how far each command stream's first command
    was from the joints it measured at that instant (``stream_start_step``, in velocity-limit
    periods). The recording cannot show it: the recorder discovers a new publisher later than
    the simulator may, and misses the restarted controller's first commands.
    """
    before = [v for s, v in bridge if s <= t]
    base = int(before[-1]['stream_starts']) if before else 0
    after = next((v for s, v in bridge if s > t and int(v['stream_starts']) > base), None)
    if after is None:
        if before and _continued(before[-1], [v for s, v in bridge if s > t]):
            return True, ('controller: restarted within the command timeout; its commands '
                          'continued the stream without a hold or a rejected jump')
        return False, 'controller: the arm received no new command stream after the restart'
    step = float(after['stream_start_step'])
    return step <= MAX_START_STEP, (f'controller: first command {step:.2f} of the velocity '
                                    f'limit from the measured joints')


def _continued(last: Dict[str, str], later: List[Dict[str, str]]) -> bool:
    """Tell whether the arm took new commands after ``last`` without a hold or a jump.

    A controller restarted before sim_bridge's command timeout ran out continues the arm's
    stream: no timeout hold, so no new stream to measure. Its commands then count only if
    the arm received more of them, never timed out, and rejected none as a discontinuity.
    """
    keys = ('timeouts', 'arm_commands', 'rejected_arm.discontinuity')
    if not later or any(k not in v for v in [last, *later] for k in keys):
        return False
    end = later[-1]
    return (int(end['arm_commands']) > int(last['arm_commands'])
            and all(int(v['timeouts']) == int(last['timeouts']) for v in later)
            and int(end['rejected_arm.discontinuity']) == int(last['rejected_arm.discontinuity']))


def check_streams(bridge: List[Tuple[float, Dict[str, str]]]) -> Tuple[bool, str]:
    """Check that every command stream the arm received started at the measured joints.

    sim_bridge measures each stream's first command (after a reset or a timeout hold) against
    the joints at that instant; above one period at the velocity limit the arm would have to
    jump to be where it is told (a controller resumed on its old stream after the simulator
    held the arm, say).
    """
    steps = [float(v['stream_start_step_max']) for _, v in bridge if 'stream_start_step_max' in v]
    if not steps:
        return False, 'no sim_bridge /diagnostics with stream starts'
    worst = max(steps)
    return worst <= MAX_START_STEP, (f'every stream within {worst:.2f} of a velocity-limit '
                                     f'period from the measured joints')


def _restart_checks(bridge: List[Tuple[float, Dict[str, str]]], record: RunRecord,
                    events_before) -> Tuple[bool, str]:
    """Check the restarted nodes: no command jump, psm_node resumed where the task was.

    ``bridge`` is sim_bridge's ``/diagnostics`` (:func:`bridge_values`).
    """
    notes, held = [], True
    for name, t, output in record.restarts:
        if name == 'handover_controller':
            ok, note = _controller_restart(bridge, t)
            held &= ok
            notes.append(note)
        elif name == 'psm_node':
            expected = resume_point(events_before(t), 'home', 'holding').state
            resumed = f'resuming at {expected} ' in output or (
                expected == 'home' and 'starting at home ' in output)
            held &= resumed
            notes.append(f'psm_node: resumed at {expected}' if resumed
                         else f'psm_node: did not resume at {expected}')
    return held, '; '.join(notes) or 'no restart'


def check_run(record: RunRecord, end_time: float) -> Dict[str, Tuple[bool, str]]:
    """Run every invariant that applies to a fault run; ``{name: (held, detail)}``."""
    msgs = read_recorded(record.bag)  # as received: a restarted simulator's clock starts again
    # events carry no header: the recorder's (simulated) receive time
    events = [(t * 1e-9, m.data) for top, t, m in msgs if top == topics.EVENTS]
    out = {}
    _, _, segments, gripper = _segments(msgs, record.restarts)
    out['limits'] = check_limits(segments, gripper)
    out['object'] = check_object([e for _, e in events])
    died = {n: c for n, c in record.exit_codes.items() if c != 0 and n != 'recorder'}
    # the last second of the recording (a recorder stopped by a signal ends it early)
    end = min(end_time, max((t * 1e-9 for _, t, _ in msgs), default=0.0))
    last = {top: max((t * 1e-9 for tp, t, _ in msgs if tp == top), default=-1.0)
            for top in ANSWERS.values()}
    silent = [n for n, top in ANSWERS.items() if last[top] < end - 1.0]
    out['nodes'] = (not died and not silent,
                    '; '.join([f'{n} exited with {c}' for n, c in died.items()]
                              + [f'{n} silent at the end' for n in silent]) or 'all answering')
    bridge = bridge_values(msgs)
    out['streams'] = check_streams(bridge)
    if record.restarts:
        out['restart'] = _restart_checks(bridge, record,
                                         lambda t: [e for s, e in events if s < t])
    if record.recorder_signalled:
        out['bag'] = check_bag(record.bag)
    out.update(record.extra)
    return out
