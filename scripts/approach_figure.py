#!/usr/bin/env python3
"""Draw how the TCP comes to the receiving hand with each motion profile, in lock step.

Runs one scenario with `config/motion.yaml` and with `config/motion_human_paced.yaml` and
writes TCP speed against the distance to the receiving hand, and over time from the first
offer, with the human-paced profile's TCP speed bound (docs/motion.md, "Human-paced motion").
Run from the repository root:

    .venv/bin/python scripts/approach_figure.py [--scenario left_hand] [--out docs/figures]
"""

from __future__ import annotations

import argparse
import pathlib
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from handover_node.motion.config import MotionConfig  # noqa: E402
from handover_node.motion.tempo import tcp_speed_bound  # noqa: E402
from psm_tools.lockstep import run_scenario  # noqa: E402
from psm_tools.plots import plot_approach  # noqa: E402
from sim_bridge.scenario import load_scenario  # noqa: E402
from sim_bridge.system import SystemConfig  # noqa: E402

PROFILES = {'motion.yaml': REPO / 'config' / 'motion.yaml',
            'motion_human_paced.yaml': REPO / 'config' / 'motion_human_paced.yaml'}


def main(argv=None) -> int:
    """Run the scenario with both profiles and write the figure; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='left_hand')
    parser.add_argument('--out', default=str(REPO / 'docs' / 'figures'))
    args = parser.parse_args(argv)
    scenario = load_scenario(REPO / 'config' / 'scenarios' / f'{args.scenario}.yaml')
    logs = {}
    for label, path in PROFILES.items():
        cfg = SystemConfig(handover_controller={'motion_config': str(path)})
        run = run_scenario(scenario, config=cfg, counterfactual=False, stop_after=0.1)
        logs[label] = run.log
        parts = run.metrics['motion']['approach']
        print(f'{label}: ' + ', '.join(f'{k} {v:.2f}' for k, v in parts.items()
                                       if v is not None), flush=True)
    tempo = MotionConfig.from_yaml(PROFILES['motion_human_paced.yaml']).tempo
    out = pathlib.Path(args.out) / f'approach_{args.scenario}.png'
    plot_approach(logs, scenario.outcome, out,
                  title=f'{args.scenario}: the TCP coming to the receiving hand',
                  bound=lambda d: tcp_speed_bound(d, tempo))
    print(out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
