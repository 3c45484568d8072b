"""The fault suite's fast subset: faults injected into the running system, invariants held.

Two runs of ``psm-fault-suite``'s runner over DDS (the full matrix is the command's): the
handover controller killed mid-reach and respawned, and a seeded fuzz of every subscribed topic
mid-reach. Whatever the machine's load does to the handover itself, every invariant of
:mod:`psm_tools.fault_check` must hold.
"""

from __future__ import annotations

import pytest

from psm_tools.fault_suite import run_fault

pytestmark = [pytest.mark.ros, pytest.mark.integration, pytest.mark.sim, pytest.mark.slow]


@pytest.mark.parametrize('fault', ['kill:handover_controller', 'fuzz'])
def test_the_invariants_hold_under_a_fault_mid_reach(tmp_path, fault):
    """Limits, the object, every node answering, and a jump-free restart."""
    run = run_fault(fault, 'mid_reach', tmp_path)
    assert run.t_fault is not None, run.note
    assert run.held, run.invariants
    assert set(run.invariants) >= {'limits', 'object', 'nodes'}
    if fault.startswith('kill:'):
        assert run.invariants['restart'][0], run.invariants['restart']


def test_a_pass_saves_every_run_records_one_that_cannot_run_and_resumes(tmp_path, monkeypatch):
    """faults.json after every run; a run that fails to start is kept; --resume reruns the rest.

    The runner is replaced by a stand-in here: this checks the suite's bookkeeping, not a run.
    """
    import json
    from psm_tools import fault_suite
    calls, saved, broken = [], [], ['kill:sim_bridge']

    def fake(fault, moment, out, rtf=0.5, transport='UDPv4'):
        calls.append(fault)
        if fault in broken:
            raise RuntimeError('sim_bridge did not start\ntraceback...')
        data = (out / 'faults.json')
        saved.append(json.loads(data.read_text())['complete'] if data.exists() else None)
        return fault_suite.FaultRun(fault, moment, 1.0 if fault != 'none' else 0.0,
                                    {'limits': [True, '']}, 'left', 9.5, ['offer_left'])
    monkeypatch.setattr(fault_suite, 'run_fault', fake)
    args = ['--out', str(tmp_path), '--faults', 'kill:psm_node', 'kill:sim_bridge', 'fuzz',
            '--moments', 'mid_reach']
    assert fault_suite.main(args) == 1                     # one run did not run
    data = json.loads((tmp_path / 'faults.json').read_text())
    assert data['complete'] and [r['fault'] for r in data['runs']] == \
        ['kill:psm_node', 'kill:sim_bridge', 'fuzz']
    assert data['runs'][1]['note'] == 'run failed: sim_bridge did not start'
    assert saved[1:] == [False, False]                     # saved, incomplete, along the way
    calls.clear()
    broken.clear()
    assert fault_suite.main(args + ['--resume']) == 0      # only the failed run again
    assert calls == ['kill:sim_bridge']
    data = json.loads((tmp_path / 'faults.json').read_text())
    assert [r['fault'] for r in data['runs']] == ['kill:psm_node', 'kill:sim_bridge', 'fuzz']
    assert all(not r['note'] for r in data['runs'])
