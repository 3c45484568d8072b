"""psm_node's parameters: the robot's lead (preference, decisiveness) has its own ranges."""

import pytest

from handover_node.decision.parameters import build_decision, GAIN_RANGE, gain_specs
from handover_node.errors import ConfigError


def test_lead_gains_have_their_own_ranges_and_the_rest_the_common_one():
    """gains.preference in [-1, 1], gains.decisiveness in [0, 1], every other gain +-20."""
    core = build_decision({})
    specs = {s.name: s for s in gain_specs(core)}
    assert specs['gains.preference'].range == (-1.0, 1.0)
    assert specs['gains.decisiveness'].range == (0.0, 1.0)
    assert specs['gains.decisiveness'].default == 0.0 and not specs['gains.decisiveness'].read_only
    assert 'propensity to lead' in specs['gains.decisiveness'].description
    assert specs['gains.b_reach'].range == GAIN_RANGE


def test_build_decision_rejects_a_lead_gain_out_of_its_range_naming_it():
    """Out of its range, a lead gain fails with one line naming the parameter."""
    assert build_decision({'gains.decisiveness': 1.0}).mapping.gains['decisiveness'] == 1.0
    for name, value in (('gains.decisiveness', 1.5), ('gains.preference', -2.0),
                        ('gains.b_reach', 25.0)):
        with pytest.raises(ConfigError, match=rf'parameter {name}: must be in'):
            build_decision({name: value})
    with pytest.raises(ConfigError, match='behaviour'):
        build_decision({'behaviour': 'fsm_later'})
    assert build_decision({'behaviour': 'fsm_timeout'}).behaviour == 'fsm_timeout'
