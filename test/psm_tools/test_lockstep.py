"""Lock-step runs of the whole system (physics included) for behaviours a scenario alone shows."""

from __future__ import annotations

import dataclasses

import pytest

from handover_node.config_files import resolve_scenario
from psm_tools.lockstep import run_scenario
from sim_bridge.scenario import load_scenario
from sim_bridge.system import SystemConfig
from conftest import REPO

pytestmark = [pytest.mark.sim, pytest.mark.slow]

REACTIVE = REPO / 'config' / 'scenarios' / 'reactive'


def _handed_over(name: str, psm_node: dict = None) -> tuple:
    """Run a scenario to just after its handover; return (hand, time of the transfer in s)."""
    scenario = dataclasses.replace(load_scenario(resolve_scenario(name)), duration=11.0)
    config = SystemConfig(psm_node=psm_node) if psm_node else None
    result = run_scenario(scenario, 'psm', config=config, counterfactual=False)
    hands = [(e.split(':')[1], t) for t, e in result.log.events if e.startswith('handed_over:')]
    assert len(hands) == 1, result.log.events
    return hands[0]


@pytest.mark.parametrize('preference, side', [(1.0, 'right'), (-1.0, 'left')])
def test_symmetric_hands_go_to_the_preferred_hand_as_fast_as_one(preference, side):
    """Both hands out in the same instant: handed to the preferred hand within 0.3 s of one."""
    hand, t_both = _handed_over('both_hands_same_instant', {'gains.preference': preference})
    single, t_single = _handed_over(f'{side}_hand')
    assert hand == side and single == side
    assert t_both - t_single <= 0.3, (t_both, t_single)


def test_a_reactive_leader_gets_the_object_in_its_hand():
    """A reactive leader shows its left hand once it sees the object held; the PSM takes it."""
    scenario = dataclasses.replace(load_scenario(REACTIVE / 'leader.yaml'), duration=8.0)
    result = run_scenario(scenario, 'psm', counterfactual=False)
    (decision,) = result.person.decisions
    assert (decision.hand, decision.reason) == ('left', 'lead')
    holding = result.log.state_act[:, result.log.state_names.index('holding')]
    seen_holding = result.log.t[holding > holding.max() / 2][0]  # the robot has the object
    assert seen_holding < decision.t < seen_holding + 1.0
    assert result.metrics['outcome'] == 'left', result.log.events


@pytest.mark.parametrize('preference, side', [(1.0, 'right'), (-1.0, 'left')])
def test_a_reactive_follower_offers_the_hand_a_decisive_robot_heads_to(preference, side):
    """A follower reads the decisive robot's reach and offers that hand; the PSM hands over."""
    scenario = dataclasses.replace(load_scenario(REACTIVE / 'follower.yaml'), duration=8.0)
    config = SystemConfig(psm_node={'gains.decisiveness': 1.0, 'gains.preference': preference})
    result = run_scenario(scenario, 'psm', config=config, counterfactual=False, stop_after=0.5)
    (decision,) = result.person.decisions
    assert (decision.hand, decision.reason) == (side, 'follow')
    assert decision.t < result.person.ready_at + 1.5  # read from the reach, not from patience
    assert result.metrics['outcome'] == side, result.log.events
    assert result.log.t[-1] < 8.0  # stopped soon after the transfer
