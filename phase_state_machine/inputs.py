"""Boundary checks: turn user inputs (names, vectors, matrices) into validated arrays."""

from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np

from phase_state_machine.exceptions import GraphError, InputError
from phase_state_machine.graph import ARROW, Graph

__all__ = ['check_magnitude', 'check_finite', 'check_state_vector', 'edge_values',
           'state_values', 'speed_values']


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a finite float or raise InputError naming the input."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f'{name} must be a finite number, got {value!r}') from None
    if not np.isfinite(v):
        raise InputError(f'{name} must be finite, got {value!r}')
    return v


def _array(name: str, value: Any) -> np.ndarray:
    """Convert to a float array; reject non-numeric and non-finite values."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f'{name} must be numeric, got {value!r}') from None
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise InputError(f'{name} must be finite; non-finite value at index {bad}')
    return arr


def check_state_vector(x: Any, n: int, name: str = 'x') -> np.ndarray:
    """Return a finite float copy of ``x`` with shape (n,) or raise InputError."""
    arr = _array(name, x)
    if arr.shape != (n,):
        raise InputError(f'{name} must have shape ({n},), got {arr.shape}')
    return arr.copy()


def _edge_key(graph: Graph, name: str, what: str) -> int:
    """Resolve a transition name or raise InputError naming the input."""
    try:
        return graph.edge_index(name)
    except GraphError as exc:
        raise InputError(f'{what}: {exc}') from None


def check_magnitude(what: str, values: np.ndarray, limit: Optional[float]) -> np.ndarray:
    """Raise InputError if any ``|value| > limit`` (keeps the dynamics integrable)."""
    if limit is not None and values.size and float(np.max(np.abs(values))) > limit:
        raise InputError(f'{what}: |value| must be <= {limit:g}, got '
                         f'{float(np.max(np.abs(values))):g}')
    return values


def edge_values(value: Any, graph: Graph, what: str, current: np.ndarray) -> np.ndarray:
    """Resolve a per-transition input to shape (n_edges,).

    ``value`` is a mapping ``{'a->b': v}`` (updates the named edges of ``current``), a vector
    (n,) per successor (``B[j, i] = T[j, i] b_j``), or a matrix (n, n) ``[successor, predecessor]``
    that must be zero off the edges.
    """
    out = current.astype(float).copy()
    if isinstance(value, Mapping):
        for k, v in value.items():
            out[_edge_key(graph, k, what)] = check_finite(f'{what}[{k!r}]', v)
        return out
    arr = _array(what, value)
    n = graph.n
    if arr.shape == (n,):
        return arr[graph.dst].copy()
    if arr.shape == (n, n):
        mask = graph.T() > 0
        off = np.argwhere((~mask) & (arr != 0.0))
        if off.size:
            j, i = off[0].tolist()
            names = graph.states
            raise InputError(f'{what}: entry [{j}, {i}] ({names[i]}{ARROW}{names[j]}) is not a '
                             f'transition of the graph and must be 0, got {arr[j, i]!r}')
        return arr[graph.dst, graph.src].copy()
    raise InputError(f'{what} must be a mapping by transition name, a vector ({n},) or a '
                     f'matrix ({n}, {n}); got shape {arr.shape}')


def state_values(value: Any, graph: Graph, what: str, current: np.ndarray) -> np.ndarray:
    """Resolve a per-state input (mapping by state name updates ``current``, or a vector (n,))."""
    out = current.astype(float).copy()
    if isinstance(value, Mapping):
        for k, v in value.items():
            try:
                idx = graph.state_index(k)
            except GraphError as exc:
                raise InputError(f'{what}: {exc}') from None
            out[idx] = check_finite(f'{what}[{k!r}]', v)
        return out
    arr = _array(what, value)
    if arr.shape != (graph.n,):
        raise InputError(f'{what} must be a mapping by state name or a vector ({graph.n},); '
                         f'got shape {arr.shape}')
    return arr.copy()


def speed_values(value: Any, graph: Graph, edges: np.ndarray,
                 states: np.ndarray, what: str = 'speed',
                 limit: Optional[float] = 60.0) -> tuple[np.ndarray, np.ndarray]:
    """Resolve speed exponents A: mapping by transition or state name, or a matrix (n, n).

    Returns ``(per edge, per state)``. ``|A|`` is limited to ``limit`` (2^60 is plenty).
    """
    e_out = edges.astype(float).copy()
    s_out = states.astype(float).copy()
    if isinstance(value, Mapping):
        for k, v in value.items():
            v = check_finite(f'{what}[{k!r}]', v)
            if isinstance(k, str) and ARROW in k:
                e_out[_edge_key(graph, k, what)] = v
            else:
                try:
                    s_out[graph.state_index(k)] = v
                except GraphError as exc:
                    raise InputError(f'{what}: {exc}') from None
    else:
        arr = _array(what, value)
        n = graph.n
        if arr.shape != (n, n):
            raise InputError(f'{what} must be a mapping by name or a matrix ({n}, {n}); '
                             f'got shape {arr.shape}')
        diag = np.diag(arr).copy()
        off = arr.copy()
        off[np.arange(n), np.arange(n)] = 0.0
        e_out = edge_values(off, graph, what, e_out)
        s_out = diag
    for name, arr in (('transition', e_out), ('state', s_out)):
        if limit is not None and arr.size and float(np.max(np.abs(arr))) > limit:
            raise InputError(f'{what}: |A| of a {name} must be <= {limit}, '
                             f'got {float(np.max(np.abs(arr)))}')
    return e_out, s_out
