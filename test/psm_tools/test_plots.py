"""The run figures are written for a synthetic run (PNG files with content)."""

import numpy as np

from psm_tools import analysis as an
from psm_tools import plots


def _log(n=400):
    t = np.arange(n) * 0.004
    ramp = np.clip(t - 0.4, 0, 1)[:, None]
    q = np.tile([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], (n, 1)) + 0.2 * ramp
    ee = np.stack([0.4 + 0.2 * ramp[:, 0], -0.2 * ramp[:, 0], np.full(n, 0.3)], axis=1)
    hands = {'left': np.tile([0.6, -0.2, 0.4], (n, 1)), 'right': np.tile([0.6, 0.2, 0.4], (n, 1))}
    act = np.sin(np.pi * ramp)
    return an.RunLog(t=t, q_cmd=q, ee=ee, hands=hands, edge_names=['holding->offer_left'],
                     edge_act=act, edge_phase=ramp, state_names=['holding', 'offer_left'],
                     state_act=np.hstack([1 - ramp, ramp]) * (1 - act),
                     events=[(1.2, 'handed_over:left')], cue_changes=[an.CueChange(0.4, 'left')])


def test_every_figure_is_written(tmp_path):
    """Λ/Φ (with cues), joints against limits, and the behaviour comparison."""
    log = _log()
    cues = np.zeros((len(log.t), 2))
    cues[:, 1] = np.clip(log.t - 0.3, 0, 1)
    names = ['readiness', 'extension_left']
    outs = [plots.plot_activations_phases(log, tmp_path / 'lp.png', cue_names=names, cues=cues),
            plots.plot_joints(log, 0.004, tmp_path / 'joints.png'),
            plots.plot_comparison({'psm': log, 'fsm': log}, tmp_path / 'cmp.png'),
            plots.plot_approach({'a': log, 'b': log}, 'left', tmp_path / 'approach.png',
                                bound=lambda d: 0.09 + 2.84 * max(d - 0.1, 0.0))]
    for out in outs:
        assert out.is_file() and out.stat().st_size > 20_000, out
        assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
