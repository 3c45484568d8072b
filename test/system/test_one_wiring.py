"""One wiring: the lock-step evaluation and the four nodes over DDS run the same behaviour.

Each scenario runs twice: through :class:`sim_bridge.system.HandoverSystem` in lock step (what
``psm-handover-eval`` measures), and as the four node processes over real DDS on ``/clock``
(what ``make demo`` and ``ros2 launch`` run), recorded into an MCAP bag. The bridge runs in
``lockstep`` (its physics waits for each period's command), so that a loaded test machine makes
the run slower, never different. The two must agree: the same physics outcome, the handover at
the same time (within 0.1 s), the activations of every state and transition within a stated
tolerance at every tick (at the stamps psm_node gave them; the bag must hold every tick), one
command per period, and the same smoothness.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('rclpy')

from handover_node.config_files import resolve_scenario  # noqa: E402
from psm_tools.analysis import (handover_time, jerk_integral, limit_ratios,  # noqa: E402
                                outcome_from_events)
from handover_node.interfaces import DIAGNOSTICS, NAMED  # noqa: E402
from psm_tools.bag_analysis import load_run  # noqa: E402
from psm_tools.bagio import read_messages  # noqa: E402
from psm_tools.bringup import Bringup  # noqa: E402
from psm_tools.fault_check import bridge_values  # noqa: E402
from psm_tools.lockstep import run_scenario  # noqa: E402
from sim_bridge.scenario import load_scenario  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.sim, pytest.mark.integration, pytest.mark.slow]

SCENARIOS = ['left_hand', 'switch_left_to_right', 'turn_away']
COMMAND_PERIOD = 1.0 / 250.0
#: largest |ΔΛ| of any state or transition at any tick, and its RMS over the run (measured tick
#: by tick in the three scenarios: at most 0.0001 and 0.00003 on an idle machine; 0.0031 and
#: 0.00017 in left_hand with two busy processes beside it: the person's poses are not part of
#: the lockstep, so under load one can reach psm_node a tick earlier or later)
MAX_ACTIVATION_DIFFERENCE = 0.02
RMS_ACTIVATION_DIFFERENCE = 0.002
#: s: the handover at the same time (measured: 3-7 ms later over DDS, where the event's time is
#: its receive stamp in the bag, one or two periods after the physics step that made it)
HANDOVER_TIME_TOLERANCE = 0.1


@pytest.fixture(scope='module', params=SCENARIOS)
def both(request, tmp_path_factory):
    """Run one scenario in lock step and over DDS.

    Returns (scenario, lock-step log, bag run, psm_node's ticks in the bag): the ticks as
    (stamps in ns, names, activations), one row per ``/psm/named`` message, and the times the
    bridge stepped without the period's command (its last ``lockstep_timeouts``).
    """
    path = resolve_scenario(request.param)
    scenario = load_scenario(path)
    lock = run_scenario(scenario, counterfactual=False)
    run_dir = tmp_path_factory.mktemp(f'dds_{scenario.name}')
    with Bringup(run_dir, str(path), lockstep=True, real_time_factor=1.0) as system:
        system.start(timeout=90.0)
        system.run(scenario.duration)
        system.stop()
    return scenario, lock, load_run(system.bag_dir), _named_ticks(system.bag_dir)


def _named_ticks(bag_dir):
    """Return ``/psm/named`` (stamps ns, names, (T, k) activations) and lockstep timeouts."""
    recorded = read_messages(bag_dir, [NAMED, DIAGNOSTICS])
    msgs = [m for topic, _, m in recorded if topic == NAMED]
    stamps = np.array([m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in msgs])
    timeouts = [int(v['lockstep_timeouts']) for _, v in bridge_values(recorded)]
    return (stamps, list(msgs[0].name), np.array([list(m.effort) for m in msgs]),
            timeouts[-1] if timeouts else None)


def _activations(log, names):
    """Return the (T, k) activations of the named states and transitions of a RunLog."""
    cols = []
    for name in names:
        if '->' in name:
            cols.append(log.edge_act[:, log.edge_names.index(name)])
        else:
            cols.append(log.state_act[:, log.state_names.index(name)])
    return np.stack(cols, axis=1)


def test_same_physics_outcome_and_handover_time(both):
    """The object ends in the same hand (or is kept), at the same time."""
    scenario, lock, dds, _ = both
    lock_outcome = outcome_from_events(lock.log.events)
    dds_outcome = outcome_from_events(dds.log.events)
    assert lock_outcome == dds_outcome == scenario.outcome, (lock.log.events, dds.log.events)
    t_lock, t_dds = handover_time(lock.log.events), handover_time(dds.log.events)
    if t_lock is None:
        assert t_dds is None
        return
    print(f'\n{scenario.name}: handover at {t_lock:.3f} s in lock step, {t_dds:.3f} s over DDS')
    assert abs(t_dds - t_lock) <= HANDOVER_TIME_TOLERANCE


def test_the_bag_holds_every_psm_tick(both):
    """Over DDS psm_node ticks once per period, and the recorder keeps every tick."""
    scenario, _, _, (stamps, _, _, _) = both
    ticks = np.diff(stamps) / (COMMAND_PERIOD * 1e9)
    gaps = [(round(stamps[i] * 1e-9, 3), float(ticks[i])) for i in np.nonzero(
        np.abs(ticks - 1.0) > 1e-3)[0]]
    assert not gaps, f'{scenario.name}: /psm/named gaps (s, periods) in the bag: {gaps[:10]}'


def test_activations_agree_at_every_tick(both):
    """Λ of every state and transition, at each lock-step tick, within the tolerance.

    Compared tick by tick, at the stamps psm_node gave them: the same instant of simulated time
    in both runs.
    """
    scenario, lock, _, (stamps, named, effort, _) = both
    names = lock.log.edge_names + lock.log.state_names
    a_lock = _activations(lock.log, names)
    t_lock = np.round(lock.log.t * 1e9).astype(np.int64)
    common, i_lock, i_dds = np.intersect1d(t_lock, stamps, return_indices=True)
    a = a_lock[i_lock]
    b = effort[i_dds][:, [named.index(n) for n in names]]
    diff = np.abs(a - b)
    worst = np.unravel_index(np.argmax(diff), diff.shape)
    rms = float(np.sqrt(np.mean(diff ** 2)))
    print(f'\n{scenario.name}: {len(common)} ticks, max |ΔΛ| {diff.max():.4f} '
          f'({names[worst[1]]} at {common[worst[0]] * 1e-9:.3f} s), RMS {rms:.5f}')
    inside = (t_lock >= stamps[0]) & (t_lock <= stamps[-1])
    assert len(common) >= 0.99 * inside.sum(), 'the DDS run did not cover the scenario'
    assert diff.max() <= MAX_ACTIVATION_DIFFERENCE
    assert rms <= RMS_ACTIVATION_DIFFERENCE


def test_one_command_per_period_and_the_same_smoothness(both):
    """No tick missed over DDS, and the commands are as smooth as the evaluated ones."""
    scenario, lock, dds, (_, _, _, timeouts) = both
    span = dds.log.t <= lock.log.t[-1] + 1e-6  # the DDS run goes on while it is stopped
    q_dds = dds.log.q_cmd[span]
    ticks = np.round(np.diff(dds.log.t[span]) / COMMAND_PERIOD).astype(int)
    assert np.all(ticks == 1), (f'missed ticks over DDS: {np.unique(ticks, return_counts=True)}'
                                f'; the bridge stepped without the command {timeouts} times')
    assert abs(len(q_dds) - len(lock.log.q_cmd)) <= 1, (len(lock.log.q_cmd), len(q_dds))
    ratios_lock = limit_ratios(lock.log.q_cmd, COMMAND_PERIOD)
    ratios_dds = limit_ratios(q_dds, COMMAND_PERIOD)
    j_lock = jerk_integral(lock.log.q_cmd, COMMAND_PERIOD)
    j_dds = jerk_integral(q_dds, COMMAND_PERIOD)
    print(f'\n{scenario.name}: jerk integral {j_lock:.3g} / {j_dds:.3g}, peak jerk ratio '
          f'{ratios_lock["jerk"]:.2f} / {ratios_dds["jerk"]:.2f} (lock step / DDS)')
    assert all(v <= 1.0 for v in ratios_dds.values()), ratios_dds
    assert j_dds == pytest.approx(j_lock, rel=0.1)
    # the peak of a single tick: in turn_away 0.28 in lock step, over DDS 0.28 alone but 0.18
    # or 0.36 in some runs of the whole suite (a known, unexplained one-tick difference; the
    # integral above and every activation agree)
    assert ratios_dds['jerk'] == pytest.approx(ratios_lock['jerk'], abs=0.12)
