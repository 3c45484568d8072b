"""The motion YAML: a file may state only what differs from its base file."""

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
    assert dataclasses.replace(paced, tempo=base.tempo, demos=base.demos) == base
    loop = tmp_path / 'loop.yaml'
    loop.write_text('base: loop.yaml\nmotion: {}\n')
    with pytest.raises(ConfigError, match='includes itself'):
        MotionConfig.from_yaml(loop)
    bad = tmp_path / 'bad.yaml'
    base_file = REPO / 'config' / 'motion.yaml'
    bad.write_text(f'base: {base_file}\nmotion: {{tempo: {{near_speed: -1}}}}\n')
    with pytest.raises(ConfigError, match='tempo.near_speed'):
        MotionConfig.from_yaml(bad)
