"""Figures of a handover run (cues, Λ and Φ, joints against the limits, paths) and of learning.

The run figures take a :class:`~psm_tools.analysis.RunLog` (plus optional cues);
:func:`plot_demonstrations` draws a learned primitive against its demonstrations. Each writes a
PNG.
"""

from __future__ import annotations

import pathlib
from typing import Optional, Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
import numpy as np  # noqa: E402

from handover_node.robot import Q_MAX, Q_MIN  # noqa: E402
from handover_node.robot import A_MAX, J_MAX, V_MAX  # noqa: E402
from psm_tools import analysis as an  # noqa: E402
from psm_tools.analysis import derivatives, RunLog  # noqa: E402

__all__ = ['plot_activations_phases', 'plot_joints', 'plot_comparison', 'plot_approach',
           'plot_demonstrations']

_LEGEND = dict(loc='upper left', bbox_to_anchor=(1.005, 1.0), fontsize=7, borderaxespad=0.0)
_EVENT_STYLE = {'grasped': ('tab:gray', 'grasped'), 'dropped': ('tab:red', 'dropped'),
                'handed_over:left': ('tab:green', 'handed over (left)'),
                'handed_over:right': ('tab:green', 'handed over (right)')}


def _mark_events(ax, log: RunLog, label: bool = False) -> None:
    for t, name in log.events:
        color, text = _EVENT_STYLE.get(name, ('k', name))
        ax.axvline(t, color=color, lw=1.0, ls='--', alpha=0.8)
        if label:
            ax.text(t, 1.02, text, rotation=0, fontsize=7, color=color,
                    transform=ax.get_xaxis_transform(), ha='center', va='bottom')
    for c in log.cue_changes:
        ax.axvline(c.t, color='tab:purple', lw=0.8, ls=':', alpha=0.9)


def _save(fig, path: str | pathlib.Path, title: str, dpi: int = 110,
          tight: bool = True) -> pathlib.Path:
    """Title, lay out (unless laid out already), write and close a figure; return its path."""
    fig.suptitle(title)
    if tight:
        fig.tight_layout()
    out = pathlib.Path(path)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def plot_activations_phases(log: RunLog, path: str | pathlib.Path, title: str = '',
                            cue_names: Sequence[str] = (), cues: Optional[np.ndarray] = None,
                            min_activation: float = 0.01) -> pathlib.Path:
    """Plot cues, transition and state activations Λ, and transition phases Φ over time.

    Phases are drawn only where their transition's activation exceeds `min_activation` (as in
    the seed's figure): elsewhere a phase is not meaningful.
    """
    rows = 4 if cues is not None and len(cue_names) else 3
    fig, axes = plt.subplots(rows, 1, figsize=(13, 2.3 * rows + 0.6), sharex=True)
    axes = list(axes)
    if rows == 4:
        ax = axes.pop(0)
        for i, name in enumerate(cue_names):
            if name in ('proximity', 'facing'):
                continue
            ax.plot(log.t, cues[:, i], lw=1.2, label=name)
        ax.set_ylabel('cue')
        ax.set_ylim(-0.05, 1.1)
        ax.legend(**_LEGEND)
        _mark_events(ax, log, label=True)
    ax_s, ax_t, ax_p = axes
    for i, name in enumerate(log.state_names):
        ax_s.plot(log.t, log.state_act[:, i], lw=1.4, label=name)
    ax_s.set_ylabel('Λ state')
    ax_s.legend(**_LEGEND)
    for i, name in enumerate(log.edge_names):
        line, = ax_t.plot(log.t, log.edge_act[:, i], lw=1.4, label=name)
        phase = np.where(log.edge_act[:, i] > min_activation, log.edge_phase[:, i], np.nan)
        ax_p.plot(log.t, phase, lw=1.4, color=line.get_color(), label=name)
    ax_t.set_ylabel('Λ transition')
    ax_t.legend(**_LEGEND)
    ax_p.set_ylabel('Φ transition')
    ax_p.legend(**_LEGEND)
    ax_p.set_xlabel('simulated time (s)')
    for ax in (ax_s, ax_t, ax_p):
        ax.set_ylim(-0.05, 1.1)
        ax.grid(alpha=0.3)
        _mark_events(ax, log)
    return _save(fig, path, title or 'Phase-state machine: activations Λ and phases Φ')


def plot_joints(log: RunLog, dt: float, path: str | pathlib.Path, title: str = '') -> pathlib.Path:
    """Plot each joint command against its position limits, and the limit ratios over time."""
    q = log.q_cmd
    dq, ddq, dddq = derivatives(q, dt)
    fig, axes = plt.subplots(4, 2, figsize=(12, 9), sharex=True)
    for j in range(7):
        ax = axes.flat[j]
        ax.plot(log.t, q[:, j], lw=1.2, color='tab:blue')
        ax.axhline(Q_MIN[j], color='tab:red', ls='--', lw=0.8)
        ax.axhline(Q_MAX[j], color='tab:red', ls='--', lw=0.8)
        span = Q_MAX[j] - Q_MIN[j]
        ax.set_ylim(Q_MIN[j] - 0.05 * span, Q_MAX[j] + 0.05 * span)
        ax.set_ylabel(f'q{j + 1} (rad)')
        ax.grid(alpha=0.3)
        _mark_events(ax, log)
    ax = axes.flat[7]
    for values, limit, name, off in ((dq, V_MAX, 'velocity', 1),
                                     (ddq, A_MAX, 'acceleration', 2),
                                     (dddq, J_MAX, 'jerk', 3)):
        ratio = np.max(np.abs(values) / limit, axis=1)
        ax.plot(log.t[off:], ratio, lw=1.0, label=f'{name} (max {ratio.max():.2f})')
    ax.axhline(1.0, color='tab:red', ls='--', lw=0.8)
    ax.set_ylim(0, 1.1)
    ax.set_ylabel('|value| / limit')
    ax.legend(fontsize=7, loc='upper left')
    ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel('simulated time (s)')
    return _save(fig, path,
                 title or 'Joint commands against the Panda limits (red: position limits)')


def plot_comparison(logs: dict, path: str | pathlib.Path, title: str = '') -> pathlib.Path:
    """Compare behaviours on one scenario: end-effector paths (top and side) and Λ of the reaches.

    `logs` maps a label (e.g. 'psm', 'fsm') to its RunLog.
    """
    labels = list(logs)
    fig = plt.figure(figsize=(12, 3.2 + 2.2 * len(labels)))
    grid = fig.add_gridspec(1 + len(labels), 2, height_ratios=[1.6] + [1.0] * len(labels))
    ax_top = fig.add_subplot(grid[0, 0])
    ax_side = fig.add_subplot(grid[0, 1])
    colors = ['tab:blue', 'tab:orange', 'tab:green', 'tab:red']
    for k, label in enumerate(labels):
        log = logs[label]
        ax_top.plot(log.ee[:, 1], log.ee[:, 0], color=colors[k % 4], lw=1.5, label=label)
        ax_side.plot(log.t, log.ee[:, 1], color=colors[k % 4], lw=1.5, label=f'{label}: y')
        ax_side.plot(log.t, log.ee[:, 0], color=colors[k % 4], lw=1.0, ls='--',
                     label=f'{label}: x')
    first = logs[labels[0]]
    for side, marker in (('left', '<'), ('right', '>')):
        h = first.hands[side]
        ax_top.plot(h[:, 1], h[:, 0], color='k', lw=0.6, alpha=0.5)
        ax_top.plot(h[-1, 1], h[-1, 0], marker=marker, color='k', ls='', label=f'{side} hand')
    ax_top.set_xlabel('y (m)  (person\'s left hand at negative y)')
    ax_top.set_ylabel('x (m), towards the person')
    ax_top.set_title('end-effector path, top view')
    ax_top.invert_xaxis()
    ax_top.legend(fontsize=7)
    ax_top.grid(alpha=0.3)
    ax_side.set_xlabel('simulated time (s)')
    ax_side.set_ylabel('TCP position (m)')
    ax_side.set_title('end effector over time')
    ax_side.legend(fontsize=7, ncol=2)
    ax_side.grid(alpha=0.3)
    _mark_events(ax_side, first)
    for k, label in enumerate(labels):
        log = logs[label]
        ax = fig.add_subplot(grid[1 + k, :])
        for i, name in enumerate(log.edge_names):
            if log.edge_act[:, i].max() > 0.05:
                ax.plot(log.t, log.edge_act[:, i], lw=1.3, label=name)
        ax.set_ylabel(f'Λ ({label})')
        ax.set_ylim(-0.05, 1.1)
        ax.legend(**_LEGEND)
        ax.grid(alpha=0.3)
        _mark_events(ax, log)
    return _save(fig, path, title or 'Same scenario, both behaviours')


def plot_approach(logs: dict, receiving: str, path: str | pathlib.Path, title: str = '',
                  bound=None) -> pathlib.Path:
    """Plot how the TCP comes to the receiving hand: speed against distance, and over time.

    `logs` maps a label (e.g. a motion profile) to its RunLog; each is drawn from the person's
    first offer to the transfer. `bound`, a callable of the distance (m) returning a speed
    (m/s), draws a TCP speed bound (the tempo governor's). The time panel marks the three parts
    of :func:`~psm_tools.analysis.approach_phases`: 10 cm, the contact distance, the transfer.
    """
    fig, (ax_d, ax_t) = plt.subplots(1, 2, figsize=(12, 4.2))
    colors = ['tab:blue', 'tab:orange', 'tab:green', 'tab:red']
    reach = 0.0
    for k, (label, log) in enumerate(logs.items()):
        color = colors[k % 4]
        first = an.first_offer_time(log.cue_changes)
        first = log.t[0] if first is None else first
        done = an.handover_time(log.events)
        end = log.t[-1] if done is None else done
        keep = (log.t >= first) & (log.t <= end)
        d = np.linalg.norm(log.ee - log.hands[receiving], axis=1)[keep]
        v = an.tcp_speed(log.t, log.ee)[keep]
        t = log.t[keep] - first
        reach = max(reach, float(d.max()) if d.size else 0.0)
        ax_d.plot(d, v, color=color, lw=1.5, label=label)
        ax_t.plot(t, v, color=color, lw=1.5, label=label)
        parts = an.approach_phases(log, receiving)
        at = 0.0
        for key, style in zip(an.APPROACH_KEYS, (':', '-.', '--')):
            if parts[key] is None:
                break
            at += parts[key]
            ax_t.axvline(at, color=color, ls=style, lw=1.0, alpha=0.8)
    if bound is not None:
        grid = np.linspace(0.0, max(reach, an.ARRIVAL_DISTANCE), 200)
        ax_d.plot(grid, [bound(x) for x in grid], color='k', lw=1.0, ls='--',
                  label='TCP speed bound')
    ax_d.axvline(an.ARRIVAL_DISTANCE, color='tab:gray', lw=0.8, ls=':')
    ax_d.axvline(an.CONTACT_DISTANCE, color='tab:gray', lw=0.8, ls='-.')
    ax_d.axhline(0.10, color='tab:red', lw=0.8, ls=':', label='0.10 m/s')
    ax_d.set_xlabel('TCP distance to the receiving hand (m)')
    ax_d.set_ylabel('TCP speed (m/s)')
    ax_d.set_title('against the distance (10 cm ···, contact −·−)', fontsize=10)
    ax_d.invert_xaxis()
    ax_d.legend(fontsize=7)
    ax_d.grid(alpha=0.3)
    ax_t.set_xlabel('time since the first offer (s)')
    ax_t.set_ylabel('TCP speed (m/s)')
    ax_t.set_title('over time (10 cm ···, contact −·−, transfer −−)', fontsize=10)
    ax_t.legend(fontsize=7)
    ax_t.grid(alpha=0.3)
    return _save(fig, path, title or 'How the TCP comes to the receiving hand')


def plot_demonstrations(phases: np.ndarray, demos: Sequence[np.ndarray], mean: np.ndarray,
                        std: np.ndarray, path: str | pathlib.Path, title: str = '',
                        outliers: Sequence[bool] = ()) -> pathlib.Path:
    """Plot aligned demonstrations (each (T, 7)) against a primitive's mean and ±2σ per joint.

    ``mean`` and ``std`` (T, 7) are the primitive's marginals at ``phases`` (T,); demonstrations
    flagged in ``outliers`` are drawn in red.
    """
    fig, axes = plt.subplots(2, 4, figsize=(13, 5.2), sharex=True)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.09, top=0.88, wspace=0.25, hspace=0.25)
    flags = list(outliers) or [False] * len(demos)
    for j in range(7):
        ax = axes.flat[j]
        for bad, color, lw in ((False, '0.55', 0.6), (True, 'tab:red', 1.2)):
            lines = [np.column_stack([phases, d[:, j]]) for d, f in zip(demos, flags) if f == bad]
            ax.add_collection(LineCollection(lines, colors=color, linewidths=lw, alpha=0.7))
        ax.fill_between(phases, mean[:, j] - 2 * std[:, j], mean[:, j] + 2 * std[:, j],
                        color='tab:blue', alpha=0.25, lw=0)
        ax.plot(phases, mean[:, j], color='tab:blue', lw=1.6)
        ax.set_title(f'panda_joint{j + 1}', fontsize=9)
        ax.grid(alpha=0.3)
        if j % 4 == 0:
            ax.set_ylabel('rad')
    legend = axes.flat[7]
    legend.axis('off')
    legend.plot([], [], color='0.55', lw=0.8, label=f'demonstrations ({len(demos)})')
    if any(flags):
        legend.plot([], [], color='tab:red', lw=1.2, label='outliers')
    legend.plot([], [], color='tab:blue', lw=1.6, label='ProMP mean')
    legend.fill_between([], [], [], color='tab:blue', alpha=0.25, label='±2σ')
    legend.legend(loc='center', fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel('phase')
    return _save(fig, path, title or 'Demonstrations and the learned primitive', dpi=72,
                 tight=False)
