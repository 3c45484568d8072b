"""psm-handover-eval: one scenario headless to JSON, table rows, and clear errors."""

import json
import math

import pytest

from handover_node.motion.config import MotionConfig
from handover_node.motion.library import MotionLibrary
from psm_tools import evaluate
from conftest import REPO  # noqa: E402


@pytest.fixture(scope='module')
def left_hand(tmp_path_factory):
    out = tmp_path_factory.mktemp('eval') / 'left.json'
    code = evaluate.main([str(REPO / 'config' / 'scenarios' / 'left_hand.yaml'), '--json',
                          str(out), '--quiet'])
    assert code == 0
    return json.loads(out.read_text())


def test_one_scenario_json_has_the_issue_fields(left_hand):
    m = left_hand
    assert m['outcome'] == 'left' and m['expected_outcome'] == 'left'
    assert 8.0 < m['handover_time_s'] < 10.0
    assert 0.5 < m['handover_duration_s'] < 2.5
    assert m['reversals'] == 0
    assert set(m['limit_ratio']) == {'velocity', 'acceleration', 'jerk'}
    assert all(0.0 < v <= 1.0 for v in m['limit_ratio'].values())
    assert m['min_position_margin_rad'] > 0.0
    assert [r['cue'] for r in m['reactions']] == ['left']
    assert 0.0 < m['reactions'][0]['latency_s'] < 1.0


def test_table_row_summarises_the_reactions(left_hand):
    row = evaluate._row(left_hand)
    assert row['ok'] == 'yes'
    assert row['reaction_offer_s'] == left_hand['reactions'][0]['latency_s']
    assert row['reaction_change_s'] is None  # nobody changed their mind
    m = dict(left_hand, reactions=[{'latency_s': 0.3},
                                   {'latency_s': 0.2, 'latency_vs_counterfactual_s': None},
                                   {'latency_s': 0.1}])
    assert evaluate.change_of_mind_reaction(m) == math.inf   # never reacted to the change
    m['reactions'][1] = {'latency_s': 0.2}                   # no counterfactual: velocity test
    assert evaluate.change_of_mind_reaction(m) == 0.2
    table = evaluate.suite_table([left_hand])
    assert table.splitlines()[0].startswith('| scenario | behaviour |')
    assert '| left_hand | psm | left | left | yes |' in table


def test_bad_scenario_exits_2_naming_the_field(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\nduration: -1\nperson: {start: {x: 1.1, y: 0, yaw: 3.1}}\n'
                   'timeline: [{t: 0.0, left: 0.0}]\n')
    assert evaluate.main([str(bad), '--quiet']) == 2
    err = capsys.readouterr().err
    assert 'duration' in err and 'bad.yaml' in err
    assert evaluate.main([str(tmp_path / 'missing.yaml'), '--quiet']) == 2


def test_change_of_mind_is_measured_against_its_counterfactual():
    """A switch: the run cut before the switch is the counterfactual; the PSM turns right."""
    from psm_tools.lockstep import cut_before, run_scenario
    from psm_tools.sweep import switch_scenario
    from sim_bridge.scenario import scenario_from_dict
    sc = scenario_from_dict(switch_scenario(0.3))
    cut = cut_before(sc, 7.45)
    assert [f.t for f in cut.timeline] == [f.t for f in sc.timeline if f.t < 7.45]
    assert cut.duration == sc.duration and cut.seed == sc.seed
    m = run_scenario(sc, 'psm').metrics
    assert m['outcome'] == 'right'
    change = m['reactions'][1]
    assert change['cue'] == 'right'
    assert 0.0 < change['latency_vs_counterfactual_s'] < 1.0
    assert evaluate.change_of_mind_reaction(m) == change['latency_vs_counterfactual_s']


@pytest.mark.slow
def test_a_saved_library_given_as_motion_library_runs_the_same(left_hand, tmp_path):
    """The synthetic library saved and loaded by --motion-library gives the very same run."""
    MotionLibrary.learn(MotionConfig.from_yaml()).save(tmp_path / 'lib')
    out = tmp_path / 'left.json'
    code = evaluate.main([str(REPO / 'config' / 'scenarios' / 'left_hand.yaml'), '--json',
                          str(out), '--quiet', '--motion-library', str(tmp_path / 'lib')])
    assert code == 0
    m = json.loads(out.read_text())
    assert m.pop('motion_library') == str(tmp_path / 'lib') and left_hand['motion_library'] == ''
    skip = {'motion_library', 'real_time_factor'}
    assert {k: v for k, v in m.items() if k not in skip} == \
        {k: v for k, v in left_hand.items() if k not in skip}


def test_human_paced_motion_slows_the_phase_instead_of_the_filter_clipping(left_hand, tmp_path):
    """config/motion_human_paced.yaml: fewer ticks at the caps, a slow arrival at the hand."""
    out = tmp_path / 'paced.json'
    paced_file = str(REPO / 'config' / 'motion_human_paced.yaml')
    code = evaluate.main([str(REPO / 'config' / 'scenarios' / 'left_hand.yaml'), '--json',
                          str(out), '--quiet', '--motion-config', paced_file])
    assert code == 0
    paced = json.loads(out.read_text())
    assert paced['motion_config'] == paced_file and left_hand['motion_config'] == ''
    assert paced['outcome'] == 'left'
    before, after = left_hand['motion'], paced['motion']
    assert before['slowed_ticks'] == 0 < after['slowed_ticks']
    assert after['clipped_ticks'] < 0.5 * before['clipped_ticks']
    assert after['cap_share']['acceleration'] < 0.5 * before['cap_share']['acceleration']
    assert after['arrival_speed_mps'] <= 0.10 < before['arrival_speed_mps']
    rows = evaluate.motion_table([left_hand, paced]).splitlines()
    assert rows[0].startswith('| scenario | behaviour | handover_duration_s |')
    assert len(rows) == 4 and all(r.startswith('| left_hand | psm |') for r in rows[2:])
