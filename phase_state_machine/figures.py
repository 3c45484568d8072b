"""``psm-figures``: reproduce the seed paper's figures as PNGs (``--out DIR``).

Figures: the 3-state attractor (3-D trajectory), activations and phases over time, symmetric
greediness (a-d), non-positive greediness, asymmetric reconsideration and transition speeds
over three orders of magnitude.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

import numpy as np

from phase_state_machine.graph import Graph
from phase_state_machine.machine import PhaseStateMachine
from phase_state_machine.params import PSMParams

__all__ = ['main', 'FIGURES']

RING = Graph(['1', '2', '3'], [('1', '2'), ('2', '3'), ('3', '1')])
FORK = Graph(['0', '1', '2'], [('0', '1'), ('0', '2')])
RING_BIAS = {'1->2': 5e-5, '2->3': 5e-5, '3->1': 5e-5}
RATIOS = (0.3, 0.6, 0.85, 0.95, 1.05, 1.18, 1.65, 3.3)


def _plt():
    """Import pyplot with the headless backend."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, out: str, name: str, dpi: int, tight: bool = True) -> str:
    """Lay out (unless 3-D), write ``out/name`` and close the figure; return the path."""
    if tight:
        fig.tight_layout()
    path = os.path.join(out, name)
    fig.savefig(path, dpi=dpi)
    _plt().close(fig)
    return path


def _ring_run(duration: float = 12.0) -> dict:
    """Run the canonical ring (α0 = 10, bias 5e-5) and record its outputs."""
    psm = PhaseStateMachine(RING, PSMParams(alpha=10.0))
    psm.set_bias(RING_BIAS)
    rec: dict = {'t': [], 'x': [], 'lam': [], 'phi': [], 'st': []}
    while psm.t < duration:
        psm.advance(0.005)
        rec['t'].append(psm.t)
        rec['x'].append(psm.x)
        rec['lam'].append(psm.edge_activations)
        rec['phi'].append(psm.edge_phases)
        rec['st'].append(psm.state_activations)
    return {k: np.array(v) for k, v in rec.items()}


def fig_attractor(out: str) -> str:
    """3-D trajectory of the 3-state ring on the unit sphere, saddles marked."""
    plt = _plt()
    rec = _ring_run(12.0)
    fig = plt.figure(figsize=(6.5, 6))
    ax = fig.add_subplot(projection='3d')
    u, v = np.mgrid[0:np.pi / 2:20j, 0:np.pi / 2:20j]
    ax.plot_wireframe(np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v), color='0.85',
                      linewidth=0.5)
    x = rec['x']
    ax.plot(x[:, 0], x[:, 1], x[:, 2], color='C0', linewidth=2, label='trajectory x(t)')
    for k, name in enumerate(RING.states):
        p = np.eye(3)[k]
        ax.scatter(*p, color='C3', s=60)
        ax.text(*(p * 1.08), f'state {name}', fontsize=10)
    ax.set_xlabel('x1')
    ax.set_ylabel('x2')
    ax.set_zlabel('x3')
    ax.set_title('3-state SHC ring 1→2→3→1 (α0 = 10, bias 5e-5, γ = 2)')
    ax.view_init(elev=25, azim=35)
    ax.legend(loc='upper left')
    return _save(fig, out, 'attractor_3state.png', dpi=110, tight=False)


def fig_activations(out: str) -> str:
    """Activations and phases of the 3-state ring over time (Φ drawn where Λ > 0.01)."""
    plt = _plt()
    rec = _ring_run(10.0)
    t = rec['t']
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for k, s in enumerate(RING.states):
        a1.plot(t, rec['st'][:, k], color=f'C{k}', label=f'state {s}')
    for e, name in enumerate(RING.edge_names):
        a1.plot(t, rec['lam'][:, e], '--', color=f'C{e + 3}', label=f'transition {name}')
        a2.plot(t, np.where(rec['lam'][:, e] > 0.01, rec['phi'][:, e], np.nan),
                color=f'C{e + 3}', label=f'phase {name}')
    a1.set_ylabel('activation Λ')
    a1.set_title('Activations and phases, 3-state ring (α0 = 10, δ̇ = 5e-5)')
    a1.legend(ncol=2, fontsize=8, loc='center right')
    a2.set_ylabel('phase Φ (where Λ > 0.01)')
    a2.set_xlabel('t (s)')
    a2.legend(fontsize=8, loc='center right')
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.set_ylim(-0.05, 1.05)
    return _save(fig, out, 'activations_phases.png', dpi=110)


def _fork_traj(g0, ratio: float, g1=None, switch_phase: float = 0.25,
               duration: float = 3.0, drop_bias: bool = False) -> tuple[np.ndarray, int]:
    """Trajectory (x1, x2) of the fork 0 -> {1, 2}; g switches to g1 at a phase; switch index."""
    psm = PhaseStateMachine(FORK, PSMParams(alpha=10.0))
    psm.set_greediness(list(g0))
    psm.set_bias({'0->1': 1e-3, '0->2': 1e-3 * ratio})
    pts = []
    k_sw = -1
    while psm.t < duration:
        psm.advance(0.002)
        pts.append(psm.x[1:])
        if g1 is not None and k_sw < 0 and psm.edge_phases.max() >= switch_phase:
            psm.set_greediness(list(g1))
            if drop_bias:
                psm.set_bias({'0->1': 0.0, '0->2': 0.0})
            k_sw = len(pts) - 1
    return np.array(pts), k_sw


def _fork_axes(ax, title: str) -> None:
    """Format a fork-plane panel (state 0 at the origin, 1 and 2 on the axes)."""
    ax.set_xlim(-0.05, 1.1)
    ax.set_ylim(-0.05, 1.1)
    ax.set_aspect('equal')
    ax.set_xlabel('x1 (towards state 1)')
    ax.set_ylabel('x2 (towards state 2)')
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    for p, name in (((0, 0), '0'), ((1, 0), '1'), ((0, 1), '2')):
        ax.plot(*p, 'o', color='C3')
        ax.annotate(f'state {name}', p, textcoords='offset points', xytext=(5, 5), fontsize=8)


def _panel(ax, g0, g1, title: str, drop_bias: bool = False, switch_phase: float = 0.25) -> None:
    """Draw the trajectories of all bias ratios; black before the switch, red after."""
    for r in RATIOS:
        pts, k = _fork_traj(g0, r, g1, switch_phase=switch_phase, drop_bias=drop_bias)
        if k < 0:
            ax.plot(pts[:, 0], pts[:, 1], color='C0', linewidth=1.2)
        else:
            ax.plot(pts[:k + 1, 0], pts[:k + 1, 1], color='k', linewidth=1.0)
            ax.plot(pts[k:, 0], pts[k:, 1], color='C3', linewidth=1.4, linestyle='--')
            ax.plot(pts[k, 0], pts[k, 1], 'o', color='C3', markersize=4)
    _fork_axes(ax, title)


def fig_greediness(out: str) -> str:
    """Symmetric greediness on two competing transitions 0->1, 0->2 (draft figure a-d)."""
    plt = _plt()
    fig, axs = plt.subplots(1, 4, figsize=(16, 4.4))
    _panel(axs[0], (1, 1, 1), None, '(a) g = [1, 1, 1]: reluctant (plain SHC)')
    _panel(axs[1], (8, 8, 8), None, '(b) g = [8, 8, 8]: decisive')
    _panel(axs[2], (1, 1, 1), (0, 0, 0), '(c) → g = [0, 0, 0]: halted')
    _panel(axs[3], (1, 1, 1), (-2, -2, -2), '(d) → g = [-2, -2, -2]: back to 0',
           drop_bias=True)
    fig.suptitle('Greediness, fork 0→1 / 0→2, bias ratios 0.3…3.3 (black: before the '
                 'change, red dot: the change, red dashed: after)')
    return _save(fig, out, 'greediness_symmetric.png', dpi=100)


def fig_nonpositive(out: str) -> str:
    """Non-positive greediness mid-transition: halt, reverse, reverse and balance."""
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(13, 4.6))
    _panel(axs[0], (1, 1, 1), (1, 0, 0), '(a) → g = [1, 0, 0]: halts', switch_phase=0.4)
    _panel(axs[1], (1, 1, 1), (1, -1, -1), '(b) → g = [1, -1, -1]: reverses', drop_bias=True,
           switch_phase=0.4)
    _panel(axs[2], (1, 1, 1), (1, -2, -2), '(c) → g = [1, -2, -2]: reverses, balances',
           drop_bias=True, switch_phase=0.4)
    fig.suptitle('Non-positive greediness set mid-transition (black: g = [1, 1, 1], red: after)')
    return _save(fig, out, 'greediness_nonpositive.png', dpi=100)


def fig_reconsider(out: str) -> str:
    """Asymmetric greediness makes the system reconsider (draft figure, three panels)."""
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(13, 4.6))
    for ax, g1, title in ((axs[0], (0, 0, 1), '→ g = [0, 0, 1]: reluctantly'),
                          (axs[1], (0, 0.5, 2), '→ g = [0, 0.5, 2]: gradually'),
                          (axs[2], (0, -1, 20), '→ g = [0, -1, 20]: aggressively')):
        _panel(ax, (1, 1, 1), g1, title, switch_phase=0.15)
    fig.suptitle('Reconsidering: g changed asymmetrically at Φ = 0.15 (black: g = [1, 1, 1], '
                 'red: after)')
    return _save(fig, out, 'reconsideration.png', dpi=100)


def fig_speeds(out: str) -> str:
    """Transition phases for speed exponents A = -5, 0, +5 on a log time axis."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    g = Graph(['i', 'j'], [('i', 'j')])
    for k, a in enumerate((-5.0, 0.0, 5.0)):
        psm = PhaseStateMachine(g, PSMParams(alpha=10.0))
        psm.set_bias({'i->j': 1e-3})
        psm.set_speed({'i->j': a})
        t, ph, lam = [], [], []
        horizon = 40.0 if a < 0 else 3.0
        while psm.t < horizon:
            psm.advance(0.001 if a > 0 else 0.004)
            t.append(psm.t)
            ph.append(psm.edge_phases[0])
            lam.append(psm.edge_activations[0])
        t, ph, lam = np.array(t), np.array(ph), np.array(lam)
        start = t[np.argmax(ph > 0.01)]
        on = (lam > 0.5).sum() * np.mean(np.diff(t))
        a1.plot(t - start, ph, color=f'C{k}', label=f'A = {a:+.0f}: Λ > 0.5 for {on:.3g} s')
        a2.plot(t, lam, color=f'C{k}', label=f'A = {a:+.0f}')
    a1.set_xscale('log')
    a1.set_xlim(1e-3, 40)
    a1.set_xlabel('time since Φ > 0.01 (s, log)')
    a1.set_ylabel('phase Φ')
    a1.set_title('Phase of one transition, η = 2^(Σ Λ̂∘A)')
    a1.legend(fontsize=9)
    a2.set_xscale('log')
    a2.set_xlabel('t (s, log)')
    a2.set_ylabel('transition activation Λ')
    a2.set_title('Same saddles; time with Λ > 0.5 spans 0.03 s … 10 s (×340)')
    a2.legend(fontsize=9)
    for a in (a1, a2):
        a.grid(alpha=0.3, which='both')
    return _save(fig, out, 'speeds.png', dpi=100)


FIGURES = {'attractor': fig_attractor, 'activations': fig_activations,
           'greediness': fig_greediness, 'nonpositive': fig_nonpositive,
           'reconsider': fig_reconsider, 'speeds': fig_speeds}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``psm-figures --out DIR [--only NAME ...]``."""
    ap = argparse.ArgumentParser(prog='psm-figures', description=__doc__.splitlines()[0])
    ap.add_argument('--out', default='docs/figures', help='output directory')
    ap.add_argument('--only', nargs='*', choices=sorted(FIGURES), help='subset of figures')
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    for name in args.only or FIGURES:
        print(f'psm-figures: {FIGURES[name](args.out)}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
