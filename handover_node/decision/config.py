"""The handover configuration (``config/handover.yaml``): graph, PSM, speeds, mapping, bookkeeping.

:func:`load_handover_config` reads and validates the file; every error is a
:class:`~handover_node.errors.ConfigError` that names the file and the field.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any, Mapping, Tuple

from handover_node.config_files import config_file, read_yaml
from handover_node.errors import ConfigError

__all__ = ['HandoverConfig', 'load_handover_config', 'default_handover_file']


def default_handover_file() -> pathlib.Path:
    """Return the package's ``config/handover.yaml``."""
    return config_file('handover.yaml')


@dataclasses.dataclass(frozen=True)
class HandoverConfig:
    """The contents of ``handover.yaml``: graph, PSM parameters, speeds, mapping, bookkeeping."""

    graph: Mapping[str, Any]
    psm: Mapping[str, Any]
    mapping: Mapping[str, Any]
    speed: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    max_handovers: int = 1
    home: str = 'home'
    release_states: Tuple[str, ...] = ('offer_left', 'offer_right')
    start_transitions: Tuple[str, ...] = ('home->at_object',)
    count_phase: float = 0.5
    done_greediness: float = -1.0
    fsm_cue_threshold: float = 0.5
    fsm_commit_timeout: float = 2.0
    release_latch_phase: float = 0.05
    release_greediness: float = 1.0
    release_block_time: float = 0.1
    blocked_greediness: float = -1.0

    def __post_init__(self) -> None:
        """Validate the types of the blocks; the graph and mapping are checked when built."""
        for name in ('graph', 'psm', 'mapping', 'speed'):
            if not isinstance(getattr(self, name), Mapping):
                raise ConfigError(f'{name}: expected a mapping, got '
                                  f'{type(getattr(self, name)).__name__}')
        if (isinstance(self.max_handovers, bool) or not isinstance(self.max_handovers, int)
                or self.max_handovers < 0):
            raise ConfigError('handover.max_handovers: expected an integer >= 0, got '
                              f'{self.max_handovers!r}')
        for name, ok, expected in (
                ('count_phase', lambda v: 0.0 < v < 1.0, 'a number in (0, 1)'),
                ('done_greediness', math.isfinite, 'a finite number'),
                ('fsm_cue_threshold', lambda v: 0.0 <= v < 1.0, 'a number in [0, 1)'),
                ('fsm_commit_timeout', lambda v: 0.0 < v <= 60.0, 'a number in (0, 60] s'),
                ('release_latch_phase', lambda v: 0.0 <= v < 1.0, 'a number in [0, 1)'),
                ('release_greediness', math.isfinite, 'a finite number'),
                ('release_block_time', lambda v: 0.0 <= v <= 10.0, 'a number in [0, 10] s'),
                ('blocked_greediness', lambda v: math.isfinite(v) and v < 0.0,
                 'a negative number')):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not ok(value):
                raise ConfigError(f'handover.{name}: expected {expected}, got {value!r}')
        for name in ('release_states', 'start_transitions'):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f'handover.{name}: expected a list of names, got {value!r}')
            object.__setattr__(self, name, tuple(value))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> 'HandoverConfig':
        """Build from the parsed YAML document; unknown keys are errors naming the key."""
        if not isinstance(data, Mapping):
            raise ConfigError(f'(top level): expected a mapping, got {type(data).__name__}')
        known = {'graph', 'psm', 'mapping', 'speed', 'handover'}
        for key in data:
            if key not in known:
                raise ConfigError(f'{key}: unknown top-level key (known: '
                                  f'{", ".join(sorted(known))})')
        for key in ('graph', 'mapping'):
            if key not in data:
                raise ConfigError(f'{key}: missing')
        book = data.get('handover') or {}
        if not isinstance(book, Mapping):
            raise ConfigError('handover: expected a mapping')
        allowed = {'max_handovers', 'home', 'release_states', 'start_transitions', 'count_phase',
                   'done_greediness', 'fsm_cue_threshold', 'fsm_commit_timeout',
                   'release_latch_phase',
                   'release_greediness', 'release_block_time', 'blocked_greediness'}
        for key in book:
            if key not in allowed:
                raise ConfigError(f'handover.{key}: unknown key (known: '
                                  f'{", ".join(sorted(allowed))})')
        return cls(graph=data['graph'], psm=data.get('psm') or {}, mapping=data['mapping'],
                   speed=data.get('speed') or {}, **dict(book))


def load_handover_config(path: str | pathlib.Path) -> HandoverConfig:
    """Read and validate a handover YAML file; ConfigError names the file and the field."""
    data = read_yaml(path)
    try:
        return HandoverConfig.from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from exc
