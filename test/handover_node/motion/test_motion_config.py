"""The motion YAML: a file may state only what differs from its base file; bad values."""

import dataclasses

import pytest

from conftest import REPO
from handover_node.errors import ConfigError
from handover_node.motion.config import MotionConfig


def test_a_motion_file_states_only_what_differs_from_its_base(tmp_path):
    base = MotionConfig.from_yaml()
    paced = MotionConfig.from_yaml(REPO / 'config' / 'motion_human_paced.yaml')
    assert paced.tempo.enabled and not base.tempo.enabled
    assert paced.demos.profile == 'phase' and base.demos.profile == 'min_jerk'
    assert paced.hand.wait_speed > 0.0 == base.hand.wait_speed
    assert dataclasses.replace(paced, tempo=base.tempo, demos=base.demos,
                               hand=base.hand) == base
    assert dataclasses.replace(paced.hand, wait_speed=0.0, catch_up=0.0) == base.hand
    loop = tmp_path / 'loop.yaml'
    loop.write_text('base: loop.yaml\nmotion: {}\n')
    with pytest.raises(ConfigError, match='includes itself'):
        MotionConfig.from_yaml(loop)
    bad = tmp_path / 'bad.yaml'
    base_file = REPO / 'config' / 'motion.yaml'
    bad.write_text(f'base: {base_file}\nmotion: {{tempo: {{near_speed: -1}}}}\n')
    with pytest.raises(ConfigError, match='tempo.near_speed'):
        MotionConfig.from_yaml(bad)


@pytest.mark.parametrize('field, value', [('wait_speed', -0.1), ('catch_up', "'fast'"),
                                          ('max_speed', 11)])
def test_a_hand_speed_outside_its_range_names_its_field(tmp_path, field, value):
    base_file = REPO / 'config' / 'motion.yaml'
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'base: {base_file}\nmotion: {{hand: {{{field}: {value}}}}}\n')
    with pytest.raises(ConfigError, match=f'hand.{field} must be in'):
        MotionConfig.from_yaml(bad)


@pytest.mark.parametrize('where, value', [('states', -0.01), ('states', 0.05),
                                          ('states', '.nan'), ('transitions', -0.001),
                                          ('transitions', 0.041)])
def test_a_gripper_opening_outside_the_fingers_range_is_refused(tmp_path, where, value):
    """Openings in metres lie in [0, 0.04] (the Panda's fingers); others name their field."""
    base_file = REPO / 'config' / 'motion.yaml'
    if where == 'states':
        body = f'{{states: {{home: {{pose: home, gripper: {value}}}}}}}'
        field = 'states.home'
    else:
        body = (f"{{transitions: {{'home->at_object': {{vias: [], "
                f"gripper: [open, {value}, 0.0, 1.0]}}}}}}")
        field = 'home->at_object'
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'base: {base_file}\nmotion: {body}\n')
    with pytest.raises(ConfigError, match=f'{field}: gripper must be open, closed or metres'):
        MotionConfig.from_yaml(bad)
