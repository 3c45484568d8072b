"""Scenario files: who stands where, which hand comes out when, how it is perceived (numpy only).

A scenario (schema in ``docs/interfaces.md``) describes a person standing in front of the robot:
the torso position and heading and the extension of each hand over time, as keyframes
interpolated linearly, plus how a skeleton tracker would perceive it (rate, Gaussian position
noise, silent dropout intervals). The person it describes is :mod:`sim_bridge.person`.

``person.model`` picks who moves the hands: ``scripted`` (the timeline's extensions) or
``reactive`` (:mod:`sim_bridge.reactive_person`, a person who watches the robot and decides,
with the ``person.profile`` of :mod:`sim_bridge.profile`; the timeline then moves only the
torso).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pathlib
import types
from typing import Any, Mapping, Optional, Sequence

import numpy as np
import yaml

from sim_bridge.errors import ScenarioError
from sim_bridge.profile import PersonProfile, profile_from_dict

__all__ = ['OUTCOMES', 'PERSON_MODELS', 'PersonStart', 'Keyframe', 'Perception', 'Scenario',
           'load_scenario', 'scenario_from_dict']

OUTCOMES = ('left', 'right', 'none', 'dropped')
_KEYFRAME_KEYS = ('t', 'left', 'right', 'x', 'y', 'yaw')
_VALUE_KEYS = ('left', 'right', 'x', 'y', 'yaw')
#: Who moves the hands: the timeline (``scripted``) or the person itself (``reactive``).
PERSON_MODELS = ('scripted', 'reactive')


def _number(field: str, value: Any) -> float:
    """Return value as a finite float or raise ValueError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f'{field}: expected a number, got {value!r}')
    out = float(value)
    if not math.isfinite(out):
        raise ScenarioError(f'{field}: expected a finite number, got {value!r}')
    return out


def _mapping(field: str, value: Any) -> Mapping[str, Any]:
    """Return value if it is a mapping, else raise ValueError naming the field."""
    if not isinstance(value, Mapping):
        raise ScenarioError(f'{field}: expected a mapping, got {value!r}')
    return value


def _no_unknown(field: str, data: Mapping[str, Any], allowed: Sequence[str]) -> None:
    """Raise ValueError if data has keys outside allowed."""
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise ScenarioError(f'{field}: unknown key(s) {unknown}, expected some of {list(allowed)}')


@dataclasses.dataclass(frozen=True)
class PersonStart:
    """Torso pose at t = 0 in the robot base frame.

    Attributes
    ----------
    x, y : float
        Torso position (m).
    yaw : float
        Heading (rad); pi faces the robot.

    """

    x: float = 1.1
    y: float = 0.0
    yaw: float = math.pi

    def __post_init__(self) -> None:
        """Validate the fields."""
        for name in ('x', 'y', 'yaw'):
            object.__setattr__(self, name, _number(f'person.start.{name}', getattr(self, name)))


@dataclasses.dataclass(frozen=True)
class Keyframe:
    """One timeline keyframe; a value left as None holds the previous keyframe's value.

    Attributes
    ----------
    t : float
        Time (s, simulated, from the scenario start).
    left, right : float or None
        Hand extension in [0, 1] (0 at the side, 1 fully extended towards the robot).
    x, y, yaw : float or None
        Torso position (m) and heading (rad).

    """

    t: float
    left: Optional[float] = None
    right: Optional[float] = None
    x: Optional[float] = None
    y: Optional[float] = None
    yaw: Optional[float] = None
    index: int = dataclasses.field(default=0, compare=False)

    def __post_init__(self) -> None:
        """Validate the fields."""
        prefix = f'timeline[{self.index}]'
        object.__setattr__(self, 't', _number(f'{prefix}.t', self.t))
        if self.t < 0.0:
            raise ScenarioError(f'{prefix}.t: must be >= 0, got {self.t}')
        for name in _VALUE_KEYS:
            value = getattr(self, name)
            if value is None:
                continue
            value = _number(f'{prefix}.{name}', value)
            if name in ('left', 'right') and not 0.0 <= value <= 1.0:
                raise ScenarioError(f'{prefix}.{name}: extension must be in [0, 1], got {value}')
            object.__setattr__(self, name, value)


@dataclasses.dataclass(frozen=True)
class Perception:
    """How the person is perceived.

    Attributes
    ----------
    rate : float
        Publication rate of the pose streams (Hz), > 0.
    noise : float
        Standard deviation of the Gaussian noise added to every position coordinate (m), >= 0.
    dropouts : tuple of (float, float)
        Silent intervals [start, end) (s) during which nothing is perceived.

    """

    rate: float = 30.0
    noise: float = 0.0
    dropouts: tuple = ()

    def __post_init__(self) -> None:
        """Validate the fields."""
        rate = _number('perception.rate', self.rate)
        if rate <= 0.0:
            raise ScenarioError(f'perception.rate: must be > 0, got {rate}')
        noise = _number('perception.noise', self.noise)
        if noise < 0.0:
            raise ScenarioError(f'perception.noise: must be >= 0, got {noise}')
        if isinstance(self.dropouts, (str, bytes)) or not isinstance(self.dropouts, Sequence):
            raise ScenarioError(f'perception.dropouts: expected a list of [start, end], '
                                f'got {self.dropouts!r}')
        intervals = []
        for k, item in enumerate(self.dropouts):
            field = f'perception.dropouts[{k}]'
            if isinstance(item, (str, bytes)) or not isinstance(item, Sequence) or len(item) != 2:
                raise ScenarioError(f'{field}: expected [start, end], got {item!r}')
            start, end = _number(field, item[0]), _number(field, item[1])
            if not 0.0 <= start < end:
                raise ScenarioError(f'{field}: expected 0 <= start < end, got [{start}, {end}]')
            intervals.append((start, end))
        object.__setattr__(self, 'rate', rate)
        object.__setattr__(self, 'noise', noise)
        object.__setattr__(self, 'dropouts', tuple(intervals))


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A scripted person: who stands where, which hand comes out when, how it is perceived.

    Attributes
    ----------
    name : str
        Scenario name.
    duration : float
        Length (s, simulated), > 0.
    seed : int
        Seed of the perception noise.
    start : PersonStart
        Torso pose at t = 0 (hands at the side).
    timeline : tuple of Keyframe
        Keyframes with strictly increasing times within [0, duration].
    perception : Perception
        Rate, noise, dropouts.
    expect : Mapping
        Expected results for tests (``outcome``: one of ``OUTCOMES``; further keys free).
    model : str
        One of :data:`PERSON_MODELS`; a ``reactive`` timeline sets no hand extensions.
    profile : PersonProfile
        The reactive person's profile (unused by the scripted person).

    """

    name: str
    duration: float
    seed: int = 0
    start: PersonStart = dataclasses.field(default_factory=PersonStart)
    timeline: tuple = ()
    perception: Perception = dataclasses.field(default_factory=Perception)
    expect: Mapping[str, Any] = dataclasses.field(
        default_factory=lambda: types.MappingProxyType({}))
    model: str = 'scripted'
    profile: PersonProfile = dataclasses.field(default_factory=PersonProfile)

    def __post_init__(self) -> None:
        """Validate the fields and precompute the resolved keyframe table."""
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError(f'name: expected a non-empty string, got {self.name!r}')
        duration = _number('duration', self.duration)
        if duration <= 0.0:
            raise ScenarioError(f'duration: must be > 0, got {duration}')
        object.__setattr__(self, 'duration', duration)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ScenarioError(f'seed: expected a non-negative integer, got {self.seed!r}')
        if not isinstance(self.start, PersonStart):
            raise ScenarioError(f'person.start: expected a PersonStart, got {self.start!r}')
        if not isinstance(self.perception, Perception):
            raise ScenarioError(f'perception: expected a Perception, got {self.perception!r}')
        frames = tuple(self.timeline)
        for k, frame in enumerate(frames):
            if not isinstance(frame, Keyframe):
                raise ScenarioError(f'timeline[{k}]: expected a Keyframe, got {frame!r}')
            if k > 0 and frame.t <= frames[k - 1].t:
                raise ScenarioError(f'timeline[{k}].t: times must increase, '
                                    f'got {frame.t} after {frames[k - 1].t}')
            if frame.t > duration:
                raise ScenarioError(f'timeline[{k}].t: must be <= duration {duration}, '
                                    f'got {frame.t}')
        if self.model not in PERSON_MODELS:
            raise ScenarioError(f'person.model: expected one of {list(PERSON_MODELS)}, '
                                f'got {self.model!r}')
        if not isinstance(self.profile, PersonProfile):
            raise ScenarioError(f'person.profile: expected a PersonProfile, got {self.profile!r}')
        if self.model == 'reactive':
            for k, frame in enumerate(frames):
                for hand in ('left', 'right'):
                    if getattr(frame, hand) is not None:
                        raise ScenarioError(f'timeline[{k}].{hand}: the reactive person moves '
                                            f'its own hands (person.model: reactive)')
        object.__setattr__(self, 'timeline', frames)
        expect = dict(_mapping('expect', self.expect))
        if 'outcome' in expect and expect['outcome'] not in OUTCOMES:
            raise ScenarioError(f'expect.outcome: expected one of {list(OUTCOMES)}, '
                                f'got {expect["outcome"]!r}')
        object.__setattr__(self, 'expect', types.MappingProxyType(expect))
        times, values = _resolve(self.start, frames)
        times.flags.writeable = False
        values.flags.writeable = False
        object.__setattr__(self, '_times', times)
        object.__setattr__(self, '_values', values)

    def __reduce__(self):
        """Pickle by the fields (``expect`` a plain dict), for parallel jobs; validates again."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields['expect'] = dict(self.expect)
        return functools.partial(Scenario, **fields), ()

    @property
    def outcome(self) -> Optional[str]:
        """Return ``expect.outcome``, the expected outcome, or None."""
        return self.expect.get('outcome')


def _resolve(start: PersonStart, frames: Sequence[Keyframe]) -> tuple[np.ndarray, np.ndarray]:
    """Resolve omitted keyframe values (hold the previous value) into a dense table.

    Returns
    -------
    times : ndarray, shape (k,)
    values : ndarray, shape (k, 5)
        Columns ``left, right, x, y, yaw``.

    """
    current = {'left': 0.0, 'right': 0.0, 'x': start.x, 'y': start.y, 'yaw': start.yaw}
    times = []
    rows = []
    if not frames or frames[0].t > 0.0:
        times.append(0.0)
        rows.append([current[k] for k in _VALUE_KEYS])
    for frame in frames:
        for key in _VALUE_KEYS:
            value = getattr(frame, key)
            if value is not None:
                current[key] = value
        times.append(frame.t)
        rows.append([current[k] for k in _VALUE_KEYS])
    return np.asarray(times, dtype=float), np.asarray(rows, dtype=float)


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Build a Scenario from the parsed YAML mapping (schema: docs/interfaces.md).

    Raises
    ------
    ValueError
        Naming the offending field and value.

    """
    data = _mapping('scenario', data)
    _no_unknown('scenario', data, ('name', 'duration', 'seed', 'person', 'timeline',
                                   'perception', 'expect'))
    for required in ('name', 'duration'):
        if required not in data:
            raise ScenarioError(f'{required}: missing required key')
    person = _mapping('person', data.get('person', {}) or {})
    _no_unknown('person', person, ('start', 'model', 'profile'))
    start_d = _mapping('person.start', person.get('start', {}) or {})
    _no_unknown('person.start', start_d, ('x', 'y', 'yaw'))
    timeline_d = data.get('timeline', []) or []
    if not isinstance(timeline_d, list):
        raise ScenarioError(f'timeline: expected a list of keyframes, got {timeline_d!r}')
    frames = []
    for k, item in enumerate(timeline_d):
        item = _mapping(f'timeline[{k}]', item)
        _no_unknown(f'timeline[{k}]', item, _KEYFRAME_KEYS)
        if 't' not in item:
            raise ScenarioError(f'timeline[{k}].t: missing required key')
        frames.append(Keyframe(index=k, **item))
    perception_d = _mapping('perception', data.get('perception', {}) or {})
    _no_unknown('perception', perception_d, ('rate', 'noise', 'dropouts'))
    if 'dropouts' in perception_d and perception_d['dropouts'] is None:
        perception_d = {**perception_d, 'dropouts': ()}
    expect_d = _mapping('expect', data.get('expect', {}) or {})
    return Scenario(
        name=data['name'], duration=data['duration'], seed=data.get('seed', 0),
        start=PersonStart(**start_d), timeline=tuple(frames),
        perception=Perception(**perception_d), expect=expect_d,
        model=person.get('model', 'scripted'),
        profile=profile_from_dict(person.get('profile', {}) or {}))


def load_scenario(path: str | pathlib.Path) -> Scenario:
    """Load and validate a scenario YAML file.

    Raises
    ------
    ValueError
        If the file cannot be read or parsed, or a field is invalid (the message names the file
        and the field).

    """
    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f'scenario file {str(path)!r}: {exc}') from exc
    try:
        return scenario_from_dict(data)
    except ValueError as exc:
        raise ScenarioError(f'scenario file {str(path)!r}: {exc}') from exc
