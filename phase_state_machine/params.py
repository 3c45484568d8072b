"""Parameters of the phase-state machine: one frozen, validated dataclass."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from phase_state_machine.exceptions import ParameterError

__all__ = ['PSMParams', 'PerState']

PerState = Union[float, Mapping[str, float], Sequence[float], np.ndarray]

_DEFAULTS = {'alpha': 10.0, 'beta': 1.0, 'nu': 1.0}


def _check_per_state(name: str, value: Any) -> Any:
    """Validate a scalar / {state: value} / array parameter; return an immutable copy."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ParameterError(f'{name}: keys must be state names, got {k!r}')
            out[k] = _positive(f'{name}[{k!r}]', v)
        return MappingProxyType(out)
    if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, str):
        arr = np.array(value, dtype=float).ravel()
        for k, v in enumerate(arr):
            _positive(f'{name}[{k}]', v)
        arr.flags.writeable = False
        return arr
    return _positive(name, value)


def _positive(name: str, value: Any) -> float:
    """Return value as a finite float > 0 or raise ParameterError naming the field."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f'{name} must be a number > 0, got {value!r}') from None
    if not math.isfinite(v) or v <= 0.0:
        raise ParameterError(f'{name} must be finite and > 0, got {value!r}')
    return v


@dataclass(frozen=True)
class PSMParams:
    """Parameters of the phase-state machine (seed Eq. 1 plus the implementation extras).

    Parameters
    ----------
    alpha, beta, nu : float, {state: float} or array (n,)
        Growth rates (1/s), saddle positions and channel shapes; a mapping names some states and
        leaves the others at the default (alpha 10, beta 1, nu 1).
    gamma : float
        Exponent of ``|x|^gamma`` (2: the attractor lies near the unit sphere).
    epsilon : float
        Noise amplitude (Euler-Maruyama, ``x += epsilon * sqrt(h) * N(0, 1)``), >= 0.
    seed : int or None
        Seed of the noise generator (reproducible runs).
    dt : float
        Default step (s) of :meth:`PhaseStateMachine.step`.
    filter_time_constant : float
        Time constant (s) of the first-order low-pass on bias and greediness inputs; 0 = off.
    speed_limit : float
        Upper bound on the norm of the deterministic drift ``|dx/dt|`` (1/s); inf = off.
    max_substep : float
        Largest stiffness x step product per Euler sub-step (``alpha * eta * h <= max_substep``).
    hybrid_threshold : float
        Hybrid mode: a transition fires when its (filtered) bias exceeds this.
    hybrid_duration : float or None
        Hybrid mode: nominal transition duration (s) at speed 0; None = derived per edge from the
        continuous system (see ``docs/psm_core.md``).

    """

    alpha: PerState = 10.0
    beta: PerState = 1.0
    nu: PerState = 1.0
    gamma: float = 2.0
    epsilon: float = 0.0
    seed: Optional[int] = 0
    dt: float = 0.001
    filter_time_constant: float = 0.0
    speed_limit: float = math.inf
    max_substep: float = 0.05
    hybrid_threshold: float = 1e-6
    hybrid_duration: Optional[float] = None

    def __post_init__(self) -> None:
        """Validate every field; errors name the field, the expectation and the value."""
        for name in ('alpha', 'beta', 'nu'):
            object.__setattr__(self, name, _check_per_state(name, getattr(self, name)))
        object.__setattr__(self, 'gamma', _positive('gamma', self.gamma))
        object.__setattr__(self, 'dt', _positive('dt', self.dt))
        object.__setattr__(self, 'max_substep', _positive('max_substep', self.max_substep))
        for name in ('epsilon', 'filter_time_constant', 'hybrid_threshold'):
            v = getattr(self, name)
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f'{name} must be a number >= 0, got {v!r}') from None
            if not math.isfinite(f) or f < 0.0:
                raise ParameterError(f'{name} must be finite and >= 0, got {v!r}')
            object.__setattr__(self, name, f)
        try:
            sl = float(self.speed_limit)
        except (TypeError, ValueError):
            raise ParameterError(f'speed_limit must be a number > 0 (inf = off), '
                                 f'got {self.speed_limit!r}') from None
        if math.isnan(sl) or sl <= 0.0:
            raise ParameterError(f'speed_limit must be > 0 (inf = off), got {self.speed_limit!r}')
        object.__setattr__(self, 'speed_limit', sl)
        if self.seed is not None and (isinstance(self.seed, bool) or
                                      not isinstance(self.seed, (int, np.integer))):
            raise ParameterError(f'seed must be an int or None, got {self.seed!r}')
        if self.hybrid_duration is not None:
            object.__setattr__(self, 'hybrid_duration',
                               _positive('hybrid_duration', self.hybrid_duration))

    @classmethod
    def from_dict(cls, data: Optional[Mapping[str, Any]]) -> 'PSMParams':
        """Build from a mapping (the YAML ``params:`` block); unknown keys raise ParameterError."""
        if data is None:
            return cls()
        if not isinstance(data, Mapping):
            raise ParameterError(f'params must be a mapping, got {type(data).__name__}')
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ParameterError(f'params: unknown field(s) {sorted(unknown)}; '
                                 f'known: {sorted(known)}')
        return cls(**dict(data))

    def per_state(self, name: str, states: Sequence[str]) -> np.ndarray:
        """Resolve ``alpha``/``beta``/``nu`` to an array of shape (n,) for the given states."""
        value = getattr(self, name)
        n = len(states)
        if isinstance(value, Mapping):
            unknown = set(value) - set(states)
            if unknown:
                raise ParameterError(f'{name}: unknown state(s) {sorted(unknown)}; '
                                     f'known states: {list(states)}')
            return np.array([value.get(s, _DEFAULTS[name]) for s in states], dtype=float)
        if isinstance(value, np.ndarray):
            if value.shape != (n,):
                raise ParameterError(f'{name}: expected {n} values (one per state), '
                                     f'got {value.size}')
            return value.astype(float)
        return np.full(n, float(value))
