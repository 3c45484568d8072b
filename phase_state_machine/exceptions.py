"""Exceptions of the phase-state machine; each subclasses a builtin (callers catch broadly)."""

__all__ = ['GraphError', 'ParameterError', 'InputError', 'NumericalError']


class GraphError(ValueError):
    """An invalid state graph: unknown state, self loop, duplicate edge, bad shape, ..."""


class ParameterError(ValueError):
    """An invalid parameter value in :class:`~phase_state_machine.params.PSMParams`."""


class InputError(ValueError):
    """An invalid runtime input (bias, greediness, speed, phase target, state vector)."""


class NumericalError(FloatingPointError):
    """A step would have made the state non-finite; the state was left unchanged."""
