#!/usr/bin/env python3
"""Benchmark of ``PhaseStateMachine.step()`` against a naive dense numpy formulation.

Prints a markdown table: steps/s of the public single-step call on ring graphs (n = 3 ... 3000)
and a branching graph (1 hub -> 16 successors -> back), the steps/s of the naive dense baseline
(every matrix of Eq. 1 built densely per step, :mod:`phase_state_machine.reference`) in the same
run, their ratio, and the start-up time (import + build + first step, in a fresh interpreter).

Usage: ``python benchmarks/bench_psm.py [--quick]``
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from phase_state_machine import Graph, PhaseStateMachine, PSMParams  # noqa: E402
from phase_state_machine.reference import dense_rhs  # noqa: E402

STARTUP = ('import time; t0 = time.perf_counter(); '
           'from phase_state_machine import Graph, PhaseStateMachine; '
           "g = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'c'), ('c', 'a')]); "
           "p = PhaseStateMachine(g); p.set_bias({'a->b': 1e-3}); p.step(); "
           'print(time.perf_counter() - t0)')


def ring(n: int) -> Graph:
    """Return the ring graph s0 -> s1 -> ... -> s0."""
    names = [f's{k}' for k in range(n)]
    return Graph(names, [(names[k], names[(k + 1) % n]) for k in range(n)])


def hub(k: int = 16) -> Graph:
    """Return the branching graph hub -> leaf_i -> hub."""
    names = ['hub'] + [f'leaf{i}' for i in range(k)]
    edges = [('hub', f'leaf{i}') for i in range(k)] + [(f'leaf{i}', 'hub') for i in range(k)]
    return Graph(names, edges)


def hub_bias(g: Graph) -> np.ndarray:
    """Bias per edge of the hub graph: graded hub -> leaf biases, a return bias per leaf."""
    b = np.zeros(g.n_edges)
    for e, (a, _) in enumerate(g.transitions):
        b[e] = 1e-3 * (1.0 + 0.1 * e) if a == 'hub' else 1e-3
    return b


def bench_psm(g: Graph, bias: np.ndarray, seconds: float) -> float:
    """Steps/s of the public ``step()`` (the machine running, biased, from its first state)."""
    psm = PhaseStateMachine(g, PSMParams(alpha=10.0), initial=g.states[0])
    bm = np.zeros((g.n, g.n))
    bm[g.dst, g.src] = bias
    psm.set_bias(bm)
    psm.set_greediness(np.full(g.n, 2.0))
    for _ in range(200):
        psm.step()
    count = 0
    t0 = time.perf_counter()
    while True:
        for _ in range(200):
            psm.step()
        count += 200
        el = time.perf_counter() - t0
        if el >= seconds:
            return count / el


def bench_dense(g: Graph, bias: np.ndarray, seconds: float) -> float:
    """Steps/s of the naive dense formulation (Euler step of :func:`dense_rhs`)."""
    n = g.n
    a, b, nu = np.full(n, 10.0), np.ones(n), np.ones(n)
    gr = np.full(n, 2.0)
    bm = np.zeros((n, n))
    bm[g.dst, g.src] = bias
    x = np.zeros(n)
    x[0] = 1.0
    count = 0
    t0 = time.perf_counter()
    while True:
        x = x + 0.001 * dense_rhs(x, g, a, b, nu, 2.0, gr, bm)
        count += 1
        el = time.perf_counter() - t0
        if el >= seconds:
            return count / el


def startup_time() -> float:
    """Seconds for import + building a 3-state machine + its first step, fresh interpreter."""
    out = subprocess.run([sys.executable, '-c', STARTUP], cwd=REPO, capture_output=True,
                         text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='short runs (about 15 s in total)')
    args = ap.parse_args(argv)
    sec = 0.3 if args.quick else 1.5
    dsec = 0.2 if args.quick else 0.8
    sizes = [3, 10, 30, 100, 300, 1000, 3000]
    targets = {3: 40000, 10: 40000, 30: 40000, 300: 10000, 3000: 1000}
    rows = []
    for n in sizes:
        g = ring(n)
        rows.append((f'ring n={n}', g, np.full(g.n_edges, 5e-5), targets.get(n)))
    g = hub(16)
    rows.append(('hub 1->16->1 (n=17)', g, hub_bias(g), 40000))
    print('| graph | edges | psm.step() steps/s | naive dense steps/s | ratio | target |')
    print('|---|---|---|---|---|---|')
    for label, g, bias, target in rows:
        fast = bench_psm(g, bias, sec)
        slow = bench_dense(g, bias, dsec)
        tgt = f'≥ {target:,}' if target else ''
        print(f'| {label} | {g.n_edges} | {fast:,.0f} | {slow:,.1f} | {fast / slow:,.0f}× '
              f'| {tgt} |', flush=True)
    print()
    print(f'start-up (import + build + first step, fresh interpreter): {startup_time():.3f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
