"""The demo's summary: what a run folder's summary.md says, from lock-step metrics."""

from psm_tools.demo import build_parser, controller_counts, summary_markdown
from psm_tools.lockstep import run_scenario
from sim_bridge.scenario import load_scenario

from conftest import REPO


def test_controller_counts_read_the_diagnostics_values():
    values = {'limits.clipped_ticks': '442', 'tempo.slowed_ticks': '0', 'tempo': '1.000'}
    assert controller_counts(values) == {'clipped_ticks': 442, 'slowed_ticks': 0}
    assert controller_counts({}) == {'clipped_ticks': None, 'slowed_ticks': None}
    assert controller_counts({'limits.clipped_ticks': 'n/a'})['clipped_ticks'] is None


def test_the_summary_has_the_motion_measures_of_the_run(tmp_path):
    scenario = load_scenario(REPO / 'config' / 'scenarios' / 'left_hand.yaml')
    metrics = run_scenario(scenario, counterfactual=False, stop_after=0.2).metrics
    metrics.update(scenario=scenario.name, behaviour='psm', expected_outcome=scenario.outcome)
    table = summary_markdown(metrics, tmp_path)
    rows = dict(line.strip('|').split(' | ', 1) for line in table.splitlines()[2:])
    rows = {k.strip(): v.strip() for k, v in rows.items()}
    assert rows['outcome (physics)'] == 'left'
    assert rows['first offer → transfer (s)'] == f'{metrics["handover_duration_s"]:.2f}'
    assert rows['ticks the limit filter clipped'] == str(metrics['motion']['clipped_ticks'])
    assert int(rows['ticks the limit filter clipped']) > 100
    assert rows['ticks the tempo governor slowed'] == '0'
    assert rows['moving ticks at the acceleration cap'].endswith('%')
    assert rows['run folder'] == str(tmp_path)


def test_the_parser_takes_the_human_paced_motion_config():
    args = build_parser().parse_args(['--motion-config', 'config/motion_human_paced.yaml',
                                      '--no-video'])
    assert args.motion_config == 'config/motion_human_paced.yaml' and args.no_video
