"""`psm-handover-eval`: run scenarios headless and report what happened, as JSON and tables.

One scenario::

    psm-handover-eval config/scenarios/left_hand.yaml --json out.json [--behaviour fsm]

The whole suite, both behaviours, with a markdown and CSV table and comparison figures::

    psm-handover-eval --suite config/scenarios --out results/

``--motion-library DIR`` runs the controller with a library ``psm-learn`` wrote instead of the
one learned from the synthetic demonstrations; ``--motion-config FILE`` with another motion
configuration (for example ``config/motion_human_paced.yaml``). A suite also writes
``motion.md``: how the arm moved (moving ticks at the limit filter's caps, the ticks it clipped,
TCP speeds near the person, where the time from the first offer to the transfer goes, the
smoothness of each reach).

Runs use the lock-step runner (:mod:`psm_tools.lockstep`): the same PSM, controller and physics
objects the nodes wrap, stepped deterministically and faster than real time.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import pathlib
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Optional, Sequence

__all__ = ['main', 'evaluate_file', 'suite_table', 'motion_table', 'first_offer_reaction',
           'change_of_mind_reaction', 'BEHAVIOURS']

BEHAVIOURS = ('psm', 'fsm')
COLUMNS = ['scenario', 'behaviour', 'expected', 'outcome', 'ok', 'handover_time_s',
           'handover_duration_s', 'reaction_offer_s', 'reaction_change_s', 'travel_after_away_m',
           'reversals', 'path_length_m', 'jerk_integral', 'velocity', 'acceleration', 'jerk',
           'min_margin_rad']
MOTION_COLUMNS = ['scenario', 'behaviour', 'handover_duration_s', 'moving_ticks',
                  'at_acceleration_cap', 'at_velocity_cap', 'clipped_ticks', 'slowed_ticks',
                  'peak_speed_near_person_mps', 'arrival_speed_mps', 'arrival_relative_speed_mps',
                  'offer_to_arrival_s', 'arrival_to_contact_s', 'contact_to_transfer_s',
                  'reach_s', 'reach_ldlj', 'min_jerk_ldlj']


def _progress(name: str):
    def report(t: float, duration: float) -> None:
        print(f'  {name}: {t:5.1f} / {duration:.1f} s simulated', file=sys.stderr, flush=True)
    return report


def evaluate_file(path: str, behaviour: str = 'psm', quiet: bool = False,
                  keep_log: bool = False, motion_library: str = '', motion_config: str = ''):
    """Run one scenario file; return its metrics dict (and the LockstepResult if `keep_log`).

    ``motion_library`` and ``motion_config`` are handover_controller's parameters: a learned
    library's directory ('' for the synthetic demonstrations) and a motion YAML ('' for
    ``config/motion.yaml``).
    """
    from psm_tools.lockstep import run_scenario
    from sim_bridge.scenario import load_scenario
    from sim_bridge.system import SystemConfig
    scenario = load_scenario(path)
    config = SystemConfig(handover_controller={'motion_library': motion_library,
                                               'motion_config': motion_config})
    result = run_scenario(scenario, behaviour=behaviour, config=config,
                          progress=None if quiet else _progress(f'{scenario.name}/{behaviour}'))
    metrics = dict(result.metrics)
    metrics['real_time_factor'] = round(result.real_time_factor, 2)
    metrics['scenario_file'] = str(path)
    metrics['motion_library'] = motion_library
    metrics['motion_config'] = motion_config
    return (metrics, result) if keep_log else metrics


def first_offer_reaction(m: dict) -> Optional[float]:
    """Return the reaction to the first cue (the person's first offer), None without cues."""
    lat = [r['latency_s'] for r in m['reactions']]
    if not lat:
        return None
    return math.inf if lat[0] is None else lat[0]


def change_of_mind_reaction(m: dict) -> Optional[float]:
    """Return the reaction to the first change of mind (the second cue: another hand, or away).

    The first cue starts the negotiation; the second is where the behaviours differ: a reach is
    under way and has to be corrected. Later cues (a new offer after coming back) are new
    negotiations; all of them are in the JSON. The latency against the counterfactual run
    (``latency_vs_counterfactual_s``: the motion turned the new way relative to the run without
    the change) is used when present, else the plain velocity test (``latency_s``). None when
    nobody changes their mind.
    """
    if len(m['reactions']) < 2:
        return None
    r = m['reactions'][1]
    v = r['latency_vs_counterfactual_s'] if 'latency_vs_counterfactual_s' in r else r['latency_s']
    return math.inf if v is None else v


def _row(m: dict) -> dict:
    away = [r.get('travel_towards_person_m') for r in m['reactions'] if r['cue'] == 'away']
    lr = m['limit_ratio']
    expected = m.get('expected_outcome')
    return {'scenario': m['scenario'], 'behaviour': m['behaviour'], 'expected': expected or '',
            'outcome': m['outcome'],
            'ok': '' if expected is None else ('yes' if m['outcome'] == expected else 'NO'),
            'handover_time_s': m['handover_time_s'],
            'handover_duration_s': m.get('handover_duration_s'),
            'reaction_offer_s': first_offer_reaction(m),
            'reaction_change_s': change_of_mind_reaction(m),
            'travel_after_away_m': max(away) if away else None, 'reversals': m['reversals'],
            'path_length_m': m['path_length_m'], 'jerk_integral': m['jerk_integral'],
            'velocity': lr['velocity'], 'acceleration': lr['acceleration'], 'jerk': lr['jerk'],
            'min_margin_rad': m['min_position_margin_rad']}


def format_cell(v) -> str:
    """Format a table cell: – for None, never for inf, 3 significant digits from 100."""
    if v is None:
        return '–'
    if isinstance(v, float):
        if math.isinf(v):
            return 'never'
        return f'{v:.3g}' if abs(v) >= 100 else f'{v:.2f}'
    return str(v)


def _markdown(rows: Sequence[dict], columns: Sequence[str]) -> str:
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    for r in rows:
        lines.append('| ' + ' | '.join(format_cell(r[c]) for c in columns) + ' |')
    return '\n'.join(lines)


def suite_table(metrics: Sequence[dict]) -> str:
    """Return the markdown table of a suite run (one row per scenario and behaviour)."""
    return _markdown([_row(m) for m in metrics], COLUMNS)


def _motion_row(m: dict) -> dict:
    from psm_tools.analysis import APPROACH_KEYS
    mo = m['motion']
    reaches = mo['reaches']
    worst = min(reaches, key=lambda r: r['ldlj']) if reaches else None
    return {'scenario': m['scenario'], 'behaviour': m['behaviour'],
            'handover_duration_s': m.get('handover_duration_s'),
            'moving_ticks': mo['cap_share']['moving_ticks'],
            'at_acceleration_cap': mo['cap_share']['acceleration'],
            'at_velocity_cap': mo['cap_share']['velocity'],
            'clipped_ticks': mo.get('clipped_ticks'), 'slowed_ticks': mo.get('slowed_ticks'),
            'peak_speed_near_person_mps': mo['peak_speed_near_person_mps'],
            'arrival_speed_mps': mo['arrival_speed_mps'],
            'arrival_relative_speed_mps': mo.get('arrival_relative_speed_mps'),
            **mo.get('approach', dict.fromkeys(APPROACH_KEYS)),
            'reach_s': None if worst is None else worst['t1'] - worst['t0'],
            'reach_ldlj': None if worst is None else worst['ldlj'],
            'min_jerk_ldlj': None if worst is None else worst['ldlj_min_jerk']}


def motion_table(metrics: Sequence[dict]) -> str:
    """Return the markdown table of how the arm moved (the least smooth reach of each run)."""
    return _markdown([_motion_row(m) for m in metrics], MOTION_COLUMNS)


def _suite_job(args):
    path, behaviour, motion_library, motion_config = args
    metrics, result = evaluate_file(path, behaviour, quiet=True, keep_log=True,
                                    motion_library=motion_library, motion_config=motion_config)
    return metrics, result


def run_suite(directory: str, out: pathlib.Path, jobs: int, behaviours=BEHAVIOURS,
              figure_scenarios: Sequence[str] = ('switch_left_to_right', 'turn_away',
                                                 'glance_away'),
              motion_library: str = '', motion_config: str = '') -> list:
    """Run every scenario of `directory` with every behaviour; write tables and figures."""
    from psm_tools.plots import plot_activations_phases, plot_comparison
    files = sorted(str(p) for p in pathlib.Path(directory).glob('*.yaml'))
    if not files:
        raise SystemExit(f'error: no scenario files (*.yaml) in {directory}')
    out.mkdir(parents=True, exist_ok=True)
    work = [(f, b, motion_library, motion_config) for f in files for b in behaviours]
    results = {}
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for k, (metrics, result) in enumerate(pool.map(_suite_job, work), 1):
            results[(metrics['scenario'], metrics['behaviour'])] = (metrics, result)
            print(f'[{k}/{len(work)}] {metrics["scenario"]:24s} {metrics["behaviour"]}: '
                  f'{metrics["outcome"]:7s} handover at '
                  f'{format_cell(metrics["handover_time_s"])} s '
                  f'(rtf {metrics["real_time_factor"]})', file=sys.stderr, flush=True)
    metrics = [results[(m, b)][0] for m, b in sorted(results)]
    for m in metrics:
        m.pop('events', None)
    (out / 'suite.json').write_text(json.dumps(metrics, indent=1))
    table = suite_table(metrics)
    (out / 'suite.md').write_text(table + '\n')
    (out / 'motion.md').write_text(motion_table(metrics) + '\n')
    with open(out / 'suite.csv', 'w', newline='') as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for m in metrics:
            writer.writerow(_row(m))
    names = sorted({m['scenario'] for m in metrics})
    for name in names:
        logs = {b: results[(name, b)][1].log for b in behaviours if (name, b) in results}
        if name in figure_scenarios or len(names) <= 3:
            plot_comparison(logs, out / f'compare_{name}.png',
                            title=f'{name}: phase-state machine vs discrete baseline')
            for b, res in ((b, results[(name, b)][1]) for b in logs):
                plot_activations_phases(res.log, out / f'lambda_phi_{name}_{b}.png',
                                        title=f'{name} ({b})', cue_names=res.cue_names,
                                        cues=res.cues)
    print(table)
    return metrics


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line tool; return the exit code."""
    parser = argparse.ArgumentParser(prog='psm-handover-eval', description=__doc__.split('\n')[0])
    parser.add_argument('scenario', nargs='?', help='scenario YAML file')
    parser.add_argument('--json', help='write the metrics of the scenario to this file')
    parser.add_argument('--behaviour', choices=BEHAVIOURS, default='psm',
                        help='psm: phase-state machine; fsm: discrete baseline (hybrid automaton)')
    parser.add_argument('--suite', metavar='DIR',
                        help='run every scenario in DIR with both behaviours')
    parser.add_argument('--out', default='results', help='output folder of --suite')
    parser.add_argument('--jobs', type=int, default=max(1, min(2, os.cpu_count() or 1)),
                        help='parallel runs in --suite mode')
    parser.add_argument('--quiet', action='store_true', help='no progress output')
    parser.add_argument('--motion-library', default='', metavar='DIR',
                        help="the controller's primitives from this library (psm-learn) instead "
                             'of the synthetic demonstrations')
    parser.add_argument('--motion-config', default='', metavar='FILE',
                        help='the motion YAML of the controller (default config/motion.yaml)')
    args = parser.parse_args(argv)
    if args.suite:
        run_suite(args.suite, pathlib.Path(args.out), args.jobs,
                  motion_library=args.motion_library, motion_config=args.motion_config)
        return 0
    if not args.scenario:
        parser.error('give a scenario file, or --suite DIR')
    try:
        metrics = evaluate_file(args.scenario, args.behaviour, quiet=args.quiet,
                                motion_library=args.motion_library,
                                motion_config=args.motion_config)
    except (OSError, ValueError) as exc:
        print(f'error: {args.scenario}: {exc}', file=sys.stderr)
        return 2
    text = json.dumps(metrics, indent=1)
    if args.json:
        pathlib.Path(args.json).write_text(text + '\n')
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
