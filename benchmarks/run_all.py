#!/usr/bin/env python3
"""Run every benchmark one after the other (`make bench`) and keep their output in one file.

Each benchmark prints its own markdown table with a baseline measured in the same run. They run
sequentially, each on a ROS domain of its own, so that they do not load each other; figures on
a machine busy with other work are not comparable.

    .venv/bin/python benchmarks/run_all.py [--out bench_results.md] [--only psm,sim]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
BENCHMARKS = [  # (name, script, arguments, ROS domain)
    ('psm', 'bench_psm.py', [], None),
    ('sim', 'bench_sim.py', [], 42),
    ('controller', 'bench_controller.py', [], None),
    ('psm_node', 'bench_psm_node.py', ['--duration', '15'], 43),
    ('controller_node', 'bench_controller_node.py', [], 44),
    ('e2e', 'bench_e2e.py', ['--trials', '6'], 45),
]


def main(argv=None) -> int:
    """Run the selected benchmarks; return non-zero if any failed."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', default='bench_results.md', help='file for all the output')
    parser.add_argument('--only', default='', help='comma-separated names: '
                        + ', '.join(b[0] for b in BENCHMARKS))
    args = parser.parse_args(argv)
    only = {s for s in args.only.split(',') if s}
    failed = []
    with open(args.out, 'w') as out:
        for name, script, extra, domain in BENCHMARKS:
            if only and name not in only:
                continue
            env = dict(os.environ)
            if domain is not None:
                env['ROS_DOMAIN_ID'] = str(domain)
            print(f'=== {name} ({script}) ...', flush=True)
            t0 = time.monotonic()
            proc = subprocess.run([sys.executable, str(HERE / script), *extra], env=env,
                                  capture_output=True, text=True)
            took = time.monotonic() - t0
            out.write(f'## {name} ({script}, {took:.0f} s)\n\n{proc.stdout}\n')
            print(proc.stdout, flush=True)
            if proc.returncode != 0:
                failed.append(name)
                print(proc.stderr[-3000:], file=sys.stderr, flush=True)
    print(f'all output in {args.out}' + (f'; FAILED: {", ".join(failed)}' if failed else ''))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
