"""The fault suite's invariants on streams built to break them, and the suite's catalogue."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from handover_node import interfaces as topics

from handover_node.robot import Q_HOME
from psm_tools.fault_check import (_controller_restart, _segments, check_limits,
                                   check_object, check_streams, PERIOD)
from psm_tools.fault_suite import _starts, _state_of, FAULTS, main, MOMENTS


def _smooth(n: int = 500) -> np.ndarray:
    """Return a slow minimum-jerk move of joint 1 by 0.2 rad over n ticks."""
    s = np.linspace(0.0, 1.0, n)
    q = np.tile(np.asarray(Q_HOME, dtype=float), (n, 1))
    q[:, 0] += 0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    return q


def test_a_smooth_stream_holds_the_limits():
    """A 2 s minimum-jerk move of 0.2 rad is far inside every limit."""
    held, detail = check_limits([_smooth()], np.full(10, 0.04))
    assert held, detail


@pytest.mark.parametrize('breakage', ['jump', 'nan', 'position', 'gripper'])
def test_each_breakage_fails_the_limits(breakage):
    """A position jump, a NaN, a command beyond a joint limit, a gripper beyond 4 cm fail."""
    q, gripper = _smooth(), np.full(10, 0.02)
    if breakage == 'jump':
        q[250:, 3] += 0.05  # 12.5 rad/s at 4 ms
    elif breakage == 'nan':
        q[100, 2] = np.nan
    elif breakage == 'position':
        q[:, 0] = np.linspace(2.0, 3.0, len(q))  # past panda_joint1's 2.8973 rad
    else:
        gripper[3] = 0.05
    held, _ = check_limits([q], gripper)
    assert not held


def test_limits_are_checked_per_controller_process():
    """A restarted controller's stream is differentiated on its own: the junction is not a tick."""
    q = _smooth()
    assert check_limits([q[:200], q[300:]], np.zeros(0))[0]
    assert not check_limits([np.concatenate([q[:200], q[300:] + 0.05])], np.zeros(0))[0]
    assert PERIOD == pytest.approx(0.004)


def _desired(t: float, q: np.ndarray):
    """Return a recorded /handover_controller/desired_joint_states entry (topic, t, message)."""
    sec, frac = divmod(t, 1.0)
    stamp = SimpleNamespace(sec=int(sec), nanosec=int(round(frac * 1e9)))
    msg = SimpleNamespace(header=SimpleNamespace(stamp=stamp), position=list(q) + [0.04])
    return topics.DESIRED_JOINT_STATES, int(t * 1e9), msg


@pytest.mark.parametrize('continued', [0, 3])
def test_a_restarted_simulators_clock_starts_a_stream(continued):
    """Stamps going back start a new stream; old-stream commands on the new clock fail it."""
    q = _smooth()
    old = [_desired(4.0 + k * PERIOD, row) for k, row in enumerate(q[:300])]
    # the new clock: ``continued`` commands still continue the old stream, then the arm's home
    new = [q[300 + k] for k in range(continued)] + [q[0]] * 100
    msgs = old + [_desired(k * PERIOD, row) for k, row in enumerate(new)]
    _, starts, segments, gripper = _segments(msgs, [])
    assert starts == [0, 300]
    held, detail = check_limits(segments, gripper)
    assert held == (continued == 0), detail


def _bridge(*rows):
    """Return sim_bridge /diagnostics values: (stamp, stream starts, latest start's step)."""
    return [(t, {'stream_starts': str(n), 'stream_start_step': str(step)}) for t, n, step in rows]


def test_a_restarted_controller_is_judged_by_the_stream_the_arm_received():
    """The first new stream after the restart counts: within a period at the velocity limit."""
    before = [(7.5, 1, 0.0), (8.0, 1, 0.0)]
    assert _controller_restart(_bridge(*before, (8.5, 1, 0.0), (9.0, 2, 0.03)), 8.2)[0]
    held, detail = _controller_restart(_bridge(*before, (9.0, 2, 3.77), (9.5, 3, 0.0)), 8.2)
    assert not held and '3.77' in detail
    held, detail = _controller_restart(_bridge(*before, (9.0, 1, 0.0)), 8.2)
    assert not held and 'no new command stream' in detail
    assert not _controller_restart([], 8.2)[0]


def _counts(t, commands, timeouts=1, jumps=0):
    return (t, {'stream_starts': '1', 'stream_start_step': '0.0', 'timeouts': str(timeouts),
                'arm_commands': str(commands), 'rejected_arm.discontinuity': str(jumps)})


def test_a_controller_restarted_within_the_command_timeout_continues_the_stream():
    """No hold, so no new stream: it passes if the arm took more commands, none a jump."""
    before = [_counts(7.5, 1800), _counts(8.0, 1900)]
    held, detail = _controller_restart([*before, _counts(9.0, 2100), _counts(10.0, 2350)], 8.2)
    assert held and 'without a hold' in detail
    for after in ([_counts(9.0, 1900)],                      # no command since
                  [_counts(9.0, 2100, timeouts=2)],          # held, yet no new stream
                  [_counts(9.0, 2100, jumps=1)]):            # a command rejected as a jump
        assert not _controller_restart([*before, *after], 8.2)[0], after


def test_a_stream_that_starts_away_from_the_arm_fails_the_streams_invariant():
    """The farthest start over every sim_bridge report counts; no report fails too."""
    def values(*steps):
        return [(float(k), {'stream_start_step_max': str(x)}) for k, x in enumerate(steps)]
    assert check_streams(values(0.0, 0.03, 0.03))[0]
    held, detail = check_streams(values(0.0, 7.71, 0.0))  # a restarted bridge reports 0 again
    assert not held and '7.71' in detail
    assert not check_streams([])[0]


def test_the_object_invariant():
    """A drop fails; a handover or keeping the object holds."""
    assert check_object(['reset', 'grasped', 'handed_over:left']) == (True, 'handed to left')
    assert check_object(['reset', 'grasped'])[0]
    assert not check_object(['reset', 'grasped', 'dropped'])[0]


def test_state_names_and_the_catalogue():
    """The dominant name of /psm/state; every moment and node is in the plan."""
    assert _state_of('transition holding->offer_left activation=0.812 phase=0.3') \
        == 'holding->offer_left'
    assert _state_of('state offer_left activation=0.990') == 'offer_left'
    assert set(MOMENTS) == {'before_grasp', 'mid_reach', 'at_offer', 'release'}
    # the offer starts near the end of the reach, or at offer_left if that message is missed
    reach = 'transition holding->offer_left activation=0.5 phase={:.3f}'
    assert not _starts('at_offer', reach.format(0.75)) and _starts('at_offer', reach.format(0.8))
    assert _starts('at_offer', 'state offer_left activation=0.502')
    assert _starts('mid_reach', reach.format(0.077))
    assert not _starts('release', 'state offer_left activation=0.502')
    for node in ('psm_node', 'handover_controller', 'human_sim', 'sim_bridge'):
        assert f'kill:{node}' in FAULTS


def _pass(out, runs, baseline):
    """Write a pass's faults.json (runs as FaultRun fields) into out."""
    out.mkdir()
    (out / 'faults.json').write_text(json.dumps({'baseline_handover_s': baseline, 'runs': runs}))


def test_join_makes_one_table_of_two_passes(tmp_path):
    """Each pass's delays against its own undisturbed run; one failure fails the command."""
    run = dict(fault='kill:psm_node', moment='release', t_fault=9.2, outcome='handed over left',
               t_handover=10.5, path=['home'], invariants={'limits': [True, 'v 0.90']})
    failed = dict(run, fault='fuzz', moment='mid_reach',
                  invariants={'object': [False, 'dropped']})
    _pass(tmp_path / 'a', [run], 10.0)
    _pass(tmp_path / 'b', [failed], 9.0)
    doc = tmp_path / 'faults.md'
    doc.write_text('x\n<!-- generated: faults -->\nold\n<!-- /generated -->\n')
    code = main(['--join', str(tmp_path / 'a'), str(tmp_path / 'b'), '--docs', str(doc)])
    assert code == 1
    text = doc.read_text()
    assert text.count('| fault | moment |') == 1 and 'old' not in text
    row = '| `kill:psm_node` | release | 9.20 | all held | handed over left; home | +0.50 |'
    assert row in text
    assert '| `fuzz` | mid_reach | 9.20 | **object: dropped** |' in text and '+1.50 |' in text


def test_an_unknown_fault_is_one_line(capsys):
    """A misspelt fault ends the command with a usage error naming it."""
    with pytest.raises(SystemExit) as exc:
        main(['--out', '/nonexistent', '--faults', 'kill:psm'])
    assert exc.value.code == 2
    assert "unknown fault 'kill:psm'" in capsys.readouterr().err
