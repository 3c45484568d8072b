"""The main job (`make demo`): the simulated handover as ROS 2 nodes, recorded, plotted, rendered.

Starts every node (see :mod:`psm_tools.bringup`), runs one scenario in MuJoCo on simulated time,
records every topic into an MCAP bag, and writes into one run folder:

- `bag/`: the rosbag2 (MCAP) recording of every topic,
- `lambda_phi.png`: cues, activations Λ and phases Φ over time, with events,
- `joints.png`: joint commands against the Panda's position limits, and limit ratios,
- `handover.mp4`: a rendered video of the run (needs EGL or OSMesa),
- `summary.md` / `summary.json`: outcome, hand, handover time, reaction times, limits, how the
  arm moved (the filter's and the tempo governor's tick counts, TCP speeds, where the time goes),
- `logs/`: every process's output.

Usage: `psm-handover-demo [--scenario FILE|NAME] [--behaviour psm|fsm] [--rtf 1.0]
[--no-lockstep] [--transport UDPv4|SHM|DEFAULT] [--out runs]`.
"""

from __future__ import annotations

import argparse
import datetime
import json
import pathlib
import subprocess
import sys
from typing import Optional, Sequence

__all__ = ['main', 'build_parser', 'controller_counts', 'summary_markdown']


def summary_markdown(metrics: dict, run_dir: pathlib.Path) -> str:
    """Return the run's summary table in markdown."""
    from psm_tools.analysis import APPROACH_KEYS
    lr = metrics['limit_ratio']
    ht = metrics['handover_time_s']
    rows = [('scenario', metrics['scenario']), ('behaviour', metrics['behaviour']),
            ('outcome (physics)', metrics['outcome']),
            ('expected', metrics.get('expected_outcome') or '–'),
            ('handover time (sim s)', '–' if ht is None else f'{ht:.2f}'),
            ('first offer → transfer (s)', _speed(metrics.get('handover_duration_s'))),
            ('reversed reaches', str(metrics['reversals']))]
    for r in metrics['reactions']:
        lat = r['latency_s']
        text = 'no reaction within 5 s' if lat is None else f'{lat * 1000:.0f} ms'
        if 'travel_towards_person_m' in r:
            text += f', went on {100 * r["travel_towards_person_m"]:.1f} cm towards the person'
        rows.append((f'reaction to "{r["cue"]}" at {r["t"]:.2f} s', text))
    mo = metrics['motion']
    caps = mo['cap_share']
    rows += [('moving ticks at the acceleration cap', f'{100 * caps["acceleration"]:.1f} %'),
             ('moving ticks at the velocity cap', f'{100 * caps["velocity"]:.1f} %'),
             ('ticks the limit filter clipped', _count(mo.get('clipped_ticks'))),
             ('ticks the tempo governor slowed', _count(mo.get('slowed_ticks'))),
             ('TCP speed on reaching 10 cm of the receiving hand (m/s)',
              _speed(mo['arrival_speed_mps'])),
             ('the same, relative to the hand (m/s)',
              _speed(mo.get('arrival_relative_speed_mps'))),
             ('first offer → TCP at 10 cm → at 6 cm → transfer (s)',
              ' → '.join(_speed(mo.get('approach', {}).get(k)) for k in APPROACH_KEYS)),
             ('peak TCP speed within 30 cm of a hand (m/s)',
              _speed(mo['peak_speed_near_person_mps']))]
    for reach in mo['reaches']:
        rows.append((f'reach {reach["edge"]} at {reach["t0"]:.2f} s: log dimensionless jerk',
                     f'{reach["ldlj"]:.2f} (minimum jerk {reach["ldlj_min_jerk"]:.2f}), '
                     f'{reach["t1"] - reach["t0"]:.2f} s'))
    rows += [('max velocity / limit', f'{lr["velocity"]:.2f}'),
             ('max acceleration / limit', f'{lr["acceleration"]:.2f}'),
             ('max jerk / limit', f'{lr["jerk"]:.2f}'),
             ('min position margin (rad)', f'{metrics["min_position_margin_rad"]:.3f}'),
             ('end-effector path (m)', f'{metrics["path_length_m"]:.2f}'),
             ('run folder', str(run_dir))]
    lines = ['| quantity | value |', '|---|---|'] + [f'| {a} | {b} |' for a, b in rows]
    return '\n'.join(lines)


def controller_counts(values: dict) -> dict:
    """Return the limit filter's and the tempo governor's tick counts of a recorded run.

    ``values`` are handover_controller's last ``/diagnostics`` values; the keys are those of a
    lock-step run's metrics (``clipped_ticks``, ``slowed_ticks``), None where the bag has none.
    """
    out = {}
    for key, name in (('clipped_ticks', 'limits.clipped_ticks'),
                      ('slowed_ticks', 'tempo.slowed_ticks')):
        try:
            out[key] = int(values[name])
        except (KeyError, ValueError):
            out[key] = None
    return out


def _count(v: Optional[int]) -> str:
    return '–' if v is None else str(v)


def _speed(v: Optional[float]) -> str:
    return '–' if v is None else f'{v:.2f}'


def _render(bag: pathlib.Path, out: pathlib.Path) -> Optional[str]:
    """Render the bag into a video in a subprocess; return a message if it could not be made."""
    proc = subprocess.run([sys.executable, '-m', 'sim_bridge.render', str(bag), '--out', str(out)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return (proc.stderr.strip().splitlines() or ['rendering failed'])[-1]
    return None


def build_parser() -> argparse.ArgumentParser:
    """Return the demo's argument parser."""
    from psm_tools.bringup import DEFAULT_TRANSPORT, TRANSPORTS
    parser = argparse.ArgumentParser(prog='psm-handover-demo', description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='switch_left_to_right',
                        help='scenario file or name in config/scenarios')
    parser.add_argument('--behaviour', choices=('psm', 'fsm'), default='psm')
    parser.add_argument('--rtf', type=float, default=1.0,
                        help='real-time factor of the sim: simulated seconds per wall second at '
                             'most (0: as fast as the nodes allow)')
    parser.add_argument('--lockstep', action=argparse.BooleanOptionalAction, default=True,
                        help='the physics waits for each period\'s command, so no node misses a '
                             'tick and a slow machine runs slower than --rtf (--no-lockstep: '
                             'the clock runs at --rtf whatever the nodes do, as on a robot)')
    parser.add_argument('--motion-config', default='', metavar='FILE',
                        help="the controller's motion YAML (default config/motion.yaml; "
                             'config/motion_human_paced.yaml: the phase slows instead of the '
                             'limit filter clipping)')
    parser.add_argument('--out', default='runs', help='parent folder of the run folder')
    parser.add_argument('--no-video', action='store_true', help='skip rendering the video')
    parser.add_argument('--echo', action='store_true', help="print the nodes' output")
    parser.add_argument('--transport', default=DEFAULT_TRANSPORT, choices=TRANSPORTS,
                        help="the nodes' DDS transport (Fast DDS's FASTDDS_BUILTIN_TRANSPORTS; "
                             'default %(default)s, as the launch file)')
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the demo; return the exit code."""
    args = build_parser().parse_args(argv)
    from handover_node.motion.config import MotionConfig
    from psm_tools.analysis import summarize
    from psm_tools.bag_analysis import load_run
    from psm_tools.bringup import Bringup, _print_progress
    from psm_tools.plots import plot_activations_phases, plot_joints
    from handover_node.config_files import resolve_scenario
    from sim_bridge.scenario import load_scenario

    try:
        path = resolve_scenario(args.scenario)
        scenario = load_scenario(path)
    except ValueError as exc:
        print(f'psm-handover-demo: {exc}', file=sys.stderr)
        return 2
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    run_dir = pathlib.Path(args.out) / f'{stamp}_{scenario.name}_{args.behaviour}'
    print(f'psm_handover demo: scenario {scenario.name} ({scenario.duration:.0f} s simulated), '
          f'behaviour {args.behaviour}, run folder {run_dir}', flush=True)
    with Bringup(run_dir, str(path), behaviour=args.behaviour, real_time_factor=args.rtf,
                 echo=args.echo, lockstep=args.lockstep, transport=args.transport,
                 controller_params={'motion_config': args.motion_config}
                 if args.motion_config else None) as bringup:
        print('starting nodes: sim_bridge, human_sim, psm_node, handover_controller, recorder',
              flush=True)
        bringup.start()
        bringup.run(scenario.duration, _print_progress(scenario.duration))
        print(file=sys.stderr)
        codes = bringup.stop()
    bad = {k: v for k, v in codes.items() if v not in (0, -2, 130)}
    if bad:
        print(f'warning: processes exited with {bad}; see {run_dir / "logs"}', file=sys.stderr)
    print('analysing the bag ...', flush=True)
    run = load_run(bringup.bag_dir)
    dt = 1.0 / MotionConfig.from_yaml().command_rate  # the stream as the robot consumes it
    metrics = summarize(run.log, dt)
    metrics.update(scenario=scenario.name, behaviour=args.behaviour,
                   expected_outcome=scenario.outcome, topics=run.topics)
    metrics['motion'].update(controller_counts(run.controller))
    plot_activations_phases(run.log, run_dir / 'lambda_phi.png',
                            title=f'{scenario.name} ({args.behaviour}): cues, Λ and Φ',
                            cue_names=run.cue_names, cues=run.cues)
    plot_joints(run.log, dt, run_dir / 'joints.png',
                title=f'{scenario.name} ({args.behaviour}): joint commands and Panda limits')
    table = summary_markdown(metrics, run_dir)
    (run_dir / 'summary.md').write_text(table + '\n')
    (run_dir / 'summary.json').write_text(json.dumps(metrics, indent=1) + '\n')
    video = run_dir / 'handover.mp4'
    if not args.no_video:
        print('rendering the video ...', flush=True)
        problem = _render(bringup.bag_dir, video)
        if problem:
            print(f'video skipped: {problem}', file=sys.stderr)
    print(table)
    print(f'\nresults in {run_dir}/: bag/, lambda_phi.png, joints.png, summary.md'
          + (', handover.mp4' if video.exists() else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
