"""Rosbag-driven tests of the whole handover: recorded person poses in, physics outcome out.

Each committed bag in `test/bags/<scenario>/` holds the `/human/*` pose streams that `human_sim`
published for that scenario (recorded with `scripts/make_test_bags.py`). The bag is played with
`/clock` (`psm-bag-play --clock`) into `sim_bridge` (following that clock), `psm_node` and
`handover_controller`; `psm-bag-record` records every topic. The assertions read the recording:
the object ends where the scenario expects (judged by the physics' events), an abort keeps the
object and returns to `holding`, every arm command stays within the Panda's limits, nothing is
NaN, and the recorded bag is complete and readable.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from psm_tools.analysis import count_reversals, limit_ratios, min_position_margin  # noqa: E402
from psm_tools.bag_analysis import load_run  # noqa: E402
from psm_tools.bagio import bag_info  # noqa: E402
from psm_tools.bringup import Bringup  # noqa: E402
from psm_tools.demo import controller_counts  # noqa: E402
from sim_bridge.scenario import load_scenario  # noqa: E402

from conftest import REPO  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.sim, pytest.mark.integration, pytest.mark.slow]

#: The committed scenario bags (docs/bags.md); a missing one fails its tests, never skips them.
BAGS = ('left_hand', 'switch_left_to_right', 'turn_away')
COMMAND_PERIOD = 1.0 / 250.0
#: The replay's clock steps in lockstep with the controller (psm-bag-play --lockstep): a loaded
#: machine makes the replay slower, never different (no tick is missed).
REPLAY_RATE = 1.0
TOPICS = ['/joint_states', '/arm_controller/commands', '/gripper_controller/commands',
          '/psm/activations', '/psm/phases', '/psm/named', '/psm/state', '/psm/cues',
          '/psm/graph', '/handover/events', '/human/left_hand', '/robot/tcp_pose']


@pytest.fixture(scope='module', params=BAGS)
def replay(request, tmp_path_factory):
    """Play one committed bag into the running system; return (scenario, BagRun, bag info)."""
    name = request.param
    if not list((REPO / 'test' / 'bags' / name).glob('*.mcap')):
        pytest.fail(f'test/bags/{name} holds no bag: record it with scripts/make_test_bags.py')
    scenario = load_scenario(REPO / 'config' / 'scenarios' / f'{name}.yaml')
    run_dir = tmp_path_factory.mktemp(f'replay_{name}')
    with Bringup(run_dir, str(REPO / 'config' / 'scenarios' / f'{name}.yaml'),
                 pose_bag=str(REPO / 'test' / 'bags' / name),
                 real_time_factor=REPLAY_RATE, lockstep=True) as system:
        system.start(timeout=90.0)
        system.run(scenario.duration - 0.1)
        system.stop()
    return scenario, load_run(system.bag_dir), bag_info(system.bag_dir)


def test_outcome_matches_the_scenario(replay):
    """The physics hands the object to the expected hand (or keeps it)."""
    scenario, run, _ = replay
    outcome = 'none'
    for _, name in run.log.events:
        if name.startswith('handed_over:'):
            outcome = name.split(':', 1)[1]
        elif name == 'dropped':
            outcome = 'dropped'
    assert 'grasped' in [n for _, n in run.log.events], run.log.events
    assert outcome == scenario.outcome, (scenario.name, run.log.events)


def test_the_recording_holds_the_controllers_tick_counts(replay):
    """The demo summary's filter and governor counts come from the recorded diagnostics."""
    _, run, _ = replay
    counts = controller_counts(run.controller)
    # config/motion.yaml: the governor is off and the limit filter shapes hundreds of ticks
    assert counts['slowed_ticks'] == 0, run.controller
    assert counts['clipped_ticks'] > 100, run.controller


def test_commands_within_panda_limits_and_finite(replay):
    """Every arm command is finite and within position, velocity, acceleration, jerk limits."""
    _, run, _ = replay
    q = run.log.q_cmd
    assert q.shape[1] == 7 and np.all(np.isfinite(q))
    ratios = limit_ratios(q, COMMAND_PERIOD)
    assert all(v <= 1.0 for v in ratios.values()), ratios
    assert min_position_margin(q) > 0.0
    assert np.all(np.isfinite(run.log.edge_act)) and np.all(np.isfinite(run.log.edge_phase))
    assert np.all((run.log.edge_act >= 0) & (run.log.edge_act <= 1))
    assert np.all(np.isfinite(run.q_meas[np.isfinite(run.q_meas[:, 0])]))


def test_abort_keeps_object_and_returns_to_holding(replay):
    """Where the person turns away mid-reach, the reach is reversed with the object kept."""
    scenario, run, _ = replay
    if scenario.name != 'turn_away':
        pytest.skip('only the turn_away scenario aborts')
    log = run.log
    away = [c.t for c in log.cue_changes if c.kind == 'away']
    assert away, 'the person never turned away in the cues'
    t_away = away[0]
    events_before_return = [n for t, n in log.events if t < t_away + 3.0]
    assert not any(n.startswith('handed_over') or n == 'dropped' for n in events_before_return)
    holding = log.state_names.index('holding')
    after = log.t > t_away
    assert np.max(log.state_act[after, holding]) > 0.8, 'never back in holding after the abort'
    reach = [i for i, n in enumerate(log.edge_names) if n.startswith('holding->offer_')]
    back = [i for i, n in enumerate(log.edge_names) if n.endswith('->holding')
            and n.startswith('offer_')]
    reversed_reaches = count_reversals(log.edge_act, log.edge_phase, reach)
    returns = int(sum(np.max(log.edge_act[after, i]) > 0.3 for i in back))
    assert reversed_reaches + returns >= 1


def test_recorded_bag_complete_and_readable(replay):
    """The recorder's bag has every stream of the system, at plausible rates."""
    scenario, run, info = replay
    counts = {t: v['count'] for t, v in info['topics'].items()}
    for topic in TOPICS:
        assert counts.get(topic, 0) > 0, f'{topic} missing from the recording: {counts}'
    seconds = scenario.duration
    assert counts['/arm_controller/commands'] > 0.8 * 250 * seconds * 0.8
    assert counts['/psm/activations'] > 0.8 * 250 * seconds * 0.8
    assert run.graph is not None and 'holding' in run.graph['states']
    assert math.isclose(info['duration_s'], seconds, rel_tol=0.2)
