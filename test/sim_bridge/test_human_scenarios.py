"""Scenario files: the schema errors name field and value; the committed suite is valid."""

import math
import pickle

import pytest
import yaml

from sim_bridge.scenario import load_scenario, scenario_from_dict
from sim_bridge.person import person_state
from conftest import REPO  # noqa: E402

SUITE = REPO / 'config' / 'scenarios'
REQUIRED = {'left_hand': 'left', 'right_hand': 'right', 'both_hands': 'left',
            'late_hand': 'right', 'switch_left_to_right': 'right', 'turn_away': 'left',
            'walk_away_after_reach': 'none', 'moving_hand': 'right', 'noisy': 'left',
            'dropout': 'right', 'both_hands_same_instant': 'right'}
SCHEMA_EXAMPLE = """
name: switch_left_to_right
duration: 30.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 9.0, left: 1.0}
  - {t: 11.0, left: 0.0, right: 1.0}
  - {t: 20.0, x: 2.5, yaw: 0.0}
perception: {rate: 30.0, noise: 0.0, dropouts: [[15.0, 16.5]]}
expect: {outcome: right}
"""


def _base():
    """Return a valid scenario mapping."""
    return yaml.safe_load(SCHEMA_EXAMPLE)


def test_schema_example_loads(tmp_path):
    """The schema example loads with every field."""
    path = tmp_path / 's.yaml'
    path.write_text(SCHEMA_EXAMPLE)
    s = load_scenario(path)
    assert s.name == 'switch_left_to_right' and s.duration == 30.0 and s.seed == 0
    assert (s.start.x, s.start.y, s.start.yaw) == (1.1, 0.0, 3.14159)
    assert len(s.timeline) == 4 and s.timeline[1].right is None
    assert s.perception.rate == 30.0 and s.perception.dropouts == ((15.0, 16.5),)
    assert s.outcome == 'right'


def test_optional_blocks_default():
    """perception, expect, seed and person are optional."""
    s = scenario_from_dict({'name': 'n', 'duration': 5.0, 'timeline': [{'t': 0.0}]})
    assert s.perception.rate == 30.0 and s.perception.noise == 0.0
    assert s.perception.dropouts == () and s.outcome is None and s.seed == 0
    assert s.start.yaw == pytest.approx(math.pi)


def _set(data, dotted, value):
    """Set data[a][b]... (list indices as ints) to value, or delete it if value is ...."""
    keys = [int(k) if k.isdigit() else k for k in dotted.split('.')]
    node = data
    for k in keys[:-1]:
        node = node[k]
    if value is ...:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value


@pytest.mark.parametrize('dotted, value, match', [
    ('timeline.2.t', 3.0, r'timeline\[2\]\.t: times must increase, got 3\.0 after 9\.0'),
    ('timeline.1.left', 1.5, r'timeline\[1\]\.left: extension must be in \[0, 1\], got 1\.5'),
    ('timeline.0.right', 'up', r"timeline\[0\]\.right: expected a number, got 'up'"),
    ('timeline.3.t', 31.0, r'timeline\[3\]\.t: must be <= duration 30\.0, got 31\.0'),
    ('timeline.0.t', -1.0, r'timeline\[0\]\.t: must be >= 0, got -1\.0'),
    ('timeline.1.z', 1.0, r"timeline\[1\]: unknown key\(s\) \['z'\]"),
    ('timeline.1.t', ..., r'timeline\[1\]\.t: missing required key'),
    ('duration', 0.0, r'duration: must be > 0, got 0\.0'),
    ('duration', ..., r'duration: missing required key'),
    ('name', '', r"name: expected a non-empty string, got ''"),
    ('seed', -3, r'seed: expected a non-negative integer, got -3'),
    ('person.start.yaw', float('nan'), r'person\.start\.yaw: expected a finite number'),
    ('person.start.z', 0.0, r"person\.start: unknown key\(s\) \['z'\]"),
    ('perception.rate', 0.0, r'perception\.rate: must be > 0, got 0\.0'),
    ('perception.noise', -0.1, r'perception\.noise: must be >= 0, got -0\.1'),
    ('perception.dropouts', [[2.0, 1.0]],
     r'perception\.dropouts\[0\]: expected 0 <= start < end, got \[2\.0, 1\.0\]'),
    ('perception.dropouts', [[1.0]], r'perception\.dropouts\[0\]: expected \[start, end\]'),
    ('expect.outcome', 'middle', r"expect\.outcome: expected one of .*, got 'middle'"),
    ('colour', 'red', r"scenario: unknown key\(s\) \['colour'\]"),
])
def test_schema_errors_name_field_and_value(dotted, value, match):
    """Each invalid field raises ValueError naming the field and the value."""
    data = _base()
    _set(data, dotted, value)
    with pytest.raises(ValueError, match=match):
        scenario_from_dict(data)


def test_load_errors_name_the_file(tmp_path):
    """Unreadable, unparsable or invalid files raise ValueError naming the file."""
    with pytest.raises(ValueError, match='nope.yaml'):
        load_scenario(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: [unclosed')
    with pytest.raises(ValueError, match='bad.yaml'):
        load_scenario(bad)
    bad.write_text('- 1\n- 2\n')
    with pytest.raises(ValueError, match=r'bad\.yaml.*scenario: expected a mapping'):
        load_scenario(bad)


def test_suite_is_complete_and_valid():
    """The scenario suite exists, loads, and respects the timing and placement conventions."""
    found = {p.stem: load_scenario(p) for p in sorted(SUITE.glob('*.yaml'))}
    assert set(REQUIRED) <= set(found)
    for name, expected in REQUIRED.items():
        s = found[name]
        assert s.name == name
        assert s.outcome == expected, name
        assert 20.0 <= s.duration <= 35.0, name
        # walk_away_after_reach stands out of the robot's reach on purpose (no contact)
        far = 1.6 if s.name == 'walk_away_after_reach' else 1.2
        assert 1.0 <= s.start.x <= far and s.start.yaw == pytest.approx(math.pi, abs=1e-4)
        # no hand out while the robot picks the object up (first ~6 s)
        for t in (0.0, 3.0, 6.0):
            st = person_state(s, t)
            assert st.left == 0.0 and st.right == 0.0, (name, t)
        # the expected hand is out at some point, the last cue comes before the end
        if expected in ('left', 'right'):
            ext = [getattr(person_state(s, t), expected) for t in range(int(s.duration))]
            assert max(ext) == 1.0, name
            assert getattr(person_state(s, s.duration), expected) == 1.0, name
        assert s.timeline[-1].t <= s.duration - 5.0, name


def test_every_shipped_scenario_pickles_for_parallel_jobs():
    """Scenarios cross process boundaries (``--jobs``): a pickle round trip gives an equal one."""
    paths = sorted(SUITE.glob('*.yaml')) + sorted((SUITE / 'reactive').glob('*.yaml'))
    assert len(paths) > len(REQUIRED)
    for path in paths:
        s = load_scenario(path)
        back = pickle.loads(pickle.dumps(s))
        assert back == s and dict(back.expect) == dict(s.expect), path.name
        with pytest.raises(TypeError):
            back.expect['outcome'] = 'left'     # still read-only


def test_suite_semantics():
    """Scenario-specific features: noise, dropout, switch, turn-away, walk-away, moving torso."""
    s = {p.stem: load_scenario(p) for p in SUITE.glob('*.yaml')}
    assert 0.01 <= s['noisy'].perception.noise <= 0.02
    (a, b), = s['dropout'].perception.dropouts
    assert person_state(s['dropout'], a).right == 1.0 and b - a >= 0.5
    sw = s['switch_left_to_right']
    assert any(person_state(sw, t / 10).left == 1.0 for t in range(300))
    assert person_state(sw, sw.duration).left == 0.0
    assert person_state(sw, sw.duration).right == 1.0
    ta = s['turn_away']
    yaws = [person_state(ta, t / 10).yaw for t in range(int(10 * ta.duration))]
    assert min(yaws) == pytest.approx(0.0) and yaws[-1] == pytest.approx(math.pi, abs=1e-4)
    wa = s['walk_away_after_reach']
    assert any(person_state(wa, t / 10).left == 1.0 for t in range(int(10 * wa.duration)))
    end = wa.duration
    assert person_state(wa, end).x > 2.0 and person_state(wa, end).left == 0.0
    ys = [person_state(s['moving_hand'], t / 10).y for t in range(280)]
    assert max(ys) - min(ys) >= 0.1
    both = s['both_hands']
    assert person_state(both, 24.0).left == person_state(both, 24.0).right == 1.0
    assert set(both.expect['accept']) == {'left', 'right'}
    late = s['late_hand']
    assert person_state(late, 15.0).right == 0.0 and person_state(late, 31.0).right == 1.0
