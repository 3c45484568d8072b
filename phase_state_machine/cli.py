"""``psm-simulate``: run a phase-state machine scenario offline and write a CSV (and a plot)."""

from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence

import numpy as np

__all__ = ['main', 'plot_run']


def plot_run(header: list[str], data: np.ndarray, path: str, title: str = '') -> None:
    """Plot activations and phases of a run (columns as in the CSV) into a PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t = data[:, 0]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for k, name in enumerate(header):
        if name.startswith('act:'):
            style = '--' if '->' in name else '-'
            ax1.plot(t, data[:, k], style, label=name[4:])
        elif name.startswith('phase:'):
            lam = data[:, header.index('act:' + name[6:])]
            ax2.plot(t, np.where(lam > 0.01, data[:, k], np.nan), label=name[6:])
    ax1.set_ylabel('activation Λ')
    ax1.set_title(title or 'activations (solid: states, dashed: transitions)')
    ax1.legend(loc='upper right', fontsize=7, ncol=2)
    ax2.set_ylabel('phase Φ (shown where Λ > 0.01)')
    ax2.set_xlabel('t (s)')
    ax2.legend(loc='upper right', fontsize=7, ncol=2)
    for ax in (ax1, ax2):
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``psm-simulate SCENARIO.yaml --out run.csv [--plot run.png]``."""
    from phase_state_machine.scenario import load_scenario, run_scenario
    ap = argparse.ArgumentParser(prog='psm-simulate', description=__doc__.splitlines()[0])
    ap.add_argument('scenario', help='scenario YAML file (schema: docs/psm_core.md)')
    ap.add_argument('--out', required=True, help='output CSV path')
    ap.add_argument('--plot', help='optional PNG of activations and phases')
    ap.add_argument('--sample-dt', type=float, default=0.01, help='sample period (s)')
    args = ap.parse_args(argv)
    try:
        scn = load_scenario(args.scenario)
        header, data = run_scenario(scn, args.sample_dt)
    except (ValueError, OSError) as exc:
        print(f'psm-simulate: error: {exc}', file=sys.stderr)
        return 2
    np.savetxt(args.out, data, delimiter=',', header=','.join(header), comments='',
               fmt='%.9g')
    if args.plot:
        plot_run(header, data, args.plot, title=f'psm-simulate {args.scenario}')
    print(f'psm-simulate: {data.shape[0]} samples x {data.shape[1]} columns -> {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
