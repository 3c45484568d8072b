"""Each node's parameter file states exactly the defaults of the node's parameter specs.

The specs (ROS-free, owned by each stage's package) are what the node declares and what the
lock-step evaluation builds its stages from; ``config/<node>.yaml`` is what ``ros2 launch`` and
``make demo`` pass. They must not drift: every spec is in the file with its default value, and
the file has nothing the node does not declare.
"""

from __future__ import annotations

import pytest

from conftest import REPO
from handover_node.decision.parameters import SPECS as PSM_SPECS
from handover_node.motion.parameters import SPECS as CONTROLLER_SPECS
from handover_node.parameters import read_parameter_file
from handover_node.perception.parameters import SPECS as ADAPTER_SPECS
from handover_node.scene.parameters import SPECS as SCENE_SPECS
from sim_bridge.parameters import BRIDGE_SPECS, HUMAN_SPECS

NODES = {'psm_node': PSM_SPECS, 'handover_controller': CONTROLLER_SPECS,
         'sim_bridge': BRIDGE_SPECS, 'human_sim': HUMAN_SPECS, 'scene_publisher': SCENE_SPECS,
         'body_tracking_adapter': ADAPTER_SPECS}


@pytest.mark.parametrize('node', sorted(NODES))
def test_parameter_file_states_the_spec_defaults(node: str) -> None:
    """config/<node>.yaml == the defaults of the node's specs (same keys, same values)."""
    values = read_parameter_file(REPO / 'config' / f'{node}.yaml', node)
    specs = {s.name: s for s in NODES[node]}
    assert set(values) == set(specs), (sorted(set(values) - set(specs)),
                                       sorted(set(specs) - set(values)))
    for name, spec in specs.items():
        value = values[name]
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        assert value == default, f'{node}.{name}: file {value!r}, spec {default!r}'
        assert type(value) is type(default) or isinstance(default, float), (name, value)
        assert not spec.check(value), spec.check(value)


def test_spec_checks_name_the_parameter() -> None:
    """A spec rejects a wrong type, a value out of range and an unknown choice, by name."""
    spec = {s.name: s for s in PSM_SPECS}
    assert 'parameter rate: expected a value in [1, 2000]' in spec['rate'].check(-5.0)
    assert 'parameter rate: expected float' in spec['rate'].check('fast')
    assert spec['rate'].check(250) == ''  # an integer for a float (launch writes 250)
    assert 'expected one of psm, fsm' in spec['behaviour'].check('random')
    assert 'expected bool' in {s.name: s for s in BRIDGE_SPECS}['lockstep'].check(1)


def test_the_release_interlock_radius_lies_inside_the_simulated_transfer_radius() -> None:
    """A release the interlock allows hands over: its radius is inside the simulator's transfer.

    With a larger radius a hand 7-8 cm away lets the gripper open, and the simulator, which
    hands the object over only within its ``handover_radius``, drops it.
    """
    from handover_node.motion.config import MotionConfig
    from sim_bridge.physics import SimConfig
    gripper = MotionConfig.from_yaml().gripper
    assert 0.0 < gripper.release_radius < SimConfig().handover_radius
