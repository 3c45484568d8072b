"""The state graph of a phase-state machine: named states and directed transitions.

The graph matrix follows the seed paper (Deimel, "Timely negotiation and correction of shared
intentions with body motion"): ``T[j, i] = 1`` iff the transition ``i -> j`` exists (column =
predecessor, row = successor).
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from phase_state_machine.exceptions import GraphError

__all__ = ['Graph', 'edge_name', 'parse_edge_name']

ARROW = '->'


def edge_name(src: str, dst: str) -> str:
    """Return the canonical name ``'src->dst'`` of a transition."""
    return f'{src}{ARROW}{dst}'


def parse_edge_name(name: str) -> tuple[str, str]:
    """Split ``'src->dst'`` into ``(src, dst)``; raise GraphError on a malformed name."""
    if not isinstance(name, str) or name.count(ARROW) != 1:
        raise GraphError(f"transition name must look like 'from->to', got {name!r}")
    src, dst = (part.strip() for part in name.split(ARROW))
    if not src or not dst:
        raise GraphError(f"transition name must look like 'from->to', got {name!r}")
    return src, dst


class Graph:
    """A directed graph of named states; edges are kept in the order given.

    Parameters
    ----------
    states : sequence of str
        Unique, non-empty state names; their order defines the coordinate order of ``x``.
    transitions : iterable of (str, str)
        Directed transitions ``(from, to)``. Self loops and duplicates are rejected. A pair
        ``a -> b`` and ``b -> a`` is a *bidirectional* edge (see :attr:`edge_signs`).

    Raises
    ------
    GraphError
        On an empty graph, a duplicate or empty state name, an unknown state, a self loop, a
        duplicate transition or a malformed transition entry.

    """

    def __init__(self, states: Sequence[str], transitions: Iterable[Sequence[str]]) -> None:
        """Validate and store the graph."""
        if isinstance(states, str) or not isinstance(states, Sequence):
            raise GraphError(f'states must be a list of names, got {type(states).__name__}')
        states = list(states)
        if not states:
            raise GraphError('states must not be empty (a graph needs at least one state)')
        for s in states:
            if not isinstance(s, str) or not s.strip():
                raise GraphError(f'states: every state name must be a non-empty string, got {s!r}')
            if ARROW in s:
                raise GraphError(f"states: name {s!r} must not contain '{ARROW}'")
        seen: set[str] = set()
        for s in states:
            if s in seen:
                raise GraphError(f'states: duplicate state name {s!r}')
            seen.add(s)
        self._states = tuple(states)
        self._index = {s: k for k, s in enumerate(states)}
        if isinstance(transitions, (str, Mapping)):
            raise GraphError('transitions must be a list of [from, to] pairs')
        edges: list[tuple[str, str]] = []
        edge_set: set[tuple[str, str]] = set()
        for k, tr in enumerate(transitions):
            if isinstance(tr, str):
                tr = parse_edge_name(tr)
            if not isinstance(tr, Sequence) or len(tr) != 2:
                raise GraphError(f'transitions[{k}] must be a [from, to] pair, got {tr!r}')
            src, dst = tr
            for end, name in (('from', src), ('to', dst)):
                if name not in self._index:
                    raise GraphError(f'transitions[{k}]: unknown state {name!r} ({end}); '
                                     f'known states: {list(self._states)}')
            if src == dst:
                raise GraphError(f'transitions[{k}]: self loop {src!r} -> {dst!r} is not allowed')
            if (src, dst) in edge_set:
                raise GraphError(f'transitions[{k}]: duplicate transition {edge_name(src, dst)!r}')
            edge_set.add((src, dst))
            edges.append((src, dst))
        self._edges = tuple(edges)
        self._edge_index = {edge_name(a, b): k for k, (a, b) in enumerate(edges)}
        self.src = np.array([self._index[a] for a, _ in edges], dtype=np.intp)
        self.dst = np.array([self._index[b] for _, b in edges], dtype=np.intp)
        self.src.flags.writeable = False
        self.dst.flags.writeable = False
        signs = np.zeros(len(edges), dtype=np.int8)
        for k, (a, b) in enumerate(edges):
            if (b, a) in edge_set:
                # the first listed direction of a pair is +1, the other -1 (see edge_signs)
                signs[k] = 1 if self._edge_index[edge_name(a, b)] < \
                    self._edge_index[edge_name(b, a)] else -1
        signs.flags.writeable = False
        self._signs = signs

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Any) -> 'Graph':
        """Build a graph from ``{'states': [...], 'transitions': [[from, to], ...]}``."""
        if not isinstance(data, Mapping):
            raise GraphError(f'graph must be a mapping with states and transitions, '
                             f'got {type(data).__name__}')
        unknown = set(data) - {'states', 'transitions'}
        if unknown:
            raise GraphError(f'graph: unknown field(s) {sorted(unknown)}; '
                             f'expected states, transitions')
        if 'states' not in data:
            raise GraphError('graph: missing field states')
        transitions = data.get('transitions', [])
        if transitions is None:
            transitions = []
        return cls(data['states'], transitions)

    @classmethod
    def from_yaml(cls, text_or_path: str) -> 'Graph':
        """Build a graph from YAML text or a YAML file path (a ``graph:`` block or the mapping)."""
        import os

        import yaml
        text = text_or_path
        if '\n' not in text_or_path and os.path.exists(text_or_path):
            with open(text_or_path, encoding='utf-8') as f:
                text = f.read()
        data = yaml.safe_load(text)
        if isinstance(data, Mapping) and 'graph' in data:
            data = data['graph']
        return cls.from_dict(data)

    def to_dict(self) -> dict:
        """Return ``{'states': [...], 'transitions': [[from, to], ...]}`` (the YAML/JSON form)."""
        return {'states': list(self._states), 'transitions': [list(e) for e in self._edges]}

    def with_transitions(self, transitions: Iterable[Sequence[str]]) -> 'Graph':
        """Return a graph over the same states with other transitions."""
        return Graph(self._states, transitions)

    # -- queries ------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Return the number of states."""
        return len(self._states)

    @property
    def n_edges(self) -> int:
        """Return the number of transitions."""
        return len(self._edges)

    @property
    def states(self) -> list[str]:
        """State names in coordinate order."""
        return list(self._states)

    @property
    def transitions(self) -> list[tuple[str, str]]:
        """Transitions ``(from, to)`` in edge-index order."""
        return list(self._edges)

    @property
    def edge_names(self) -> list[str]:
        """Transition names ``'from->to'`` in edge-index order."""
        return [edge_name(a, b) for a, b in self._edges]

    @property
    def edge_signs(self) -> np.ndarray:
        """Per edge: 0 for a one-way edge, +1/-1 for the first/second listed direction of a pair.

        A signed edge ``i -> j`` only exists in the quadrant where ``sign * x_i * x_j >= 0``
        (the signed-antistate solution for 2-cycles, see ``docs/psm_core.md``).
        """
        return self._signs.copy()

    def state_index(self, name: str) -> int:
        """Return the coordinate index of a state; GraphError if unknown."""
        try:
            return self._index[name]
        except (KeyError, TypeError):
            raise GraphError(f'unknown state {name!r}; known states: {list(self._states)}') \
                from None

    def edge_index(self, name: str | tuple[str, str]) -> int:
        """Return the index of a transition given as ``'a->b'`` or ``('a', 'b')``."""
        if isinstance(name, tuple):
            key = edge_name(*name) if len(name) == 2 else str(name)
        else:
            src, dst = parse_edge_name(name)
            key = edge_name(src, dst)
        try:
            return self._edge_index[key]
        except KeyError:
            raise GraphError(f'unknown transition {key!r}; known transitions: '
                             f'{self.edge_names}') from None

    def has_edge(self, src: str, dst: str) -> bool:
        """Return whether the transition ``src -> dst`` exists."""
        return edge_name(src, dst) in self._edge_index

    def successors(self, state: str) -> list[str]:
        """Successor state names of ``state`` (edge order)."""
        self.state_index(state)
        return [b for a, b in self._edges if a == state]

    def predecessors(self, state: str) -> list[str]:
        """Predecessor state names of ``state`` (edge order)."""
        self.state_index(state)
        return [a for a, b in self._edges if b == state]

    @property
    def terminal_states(self) -> list[str]:
        """States without successors."""
        has_out = set(a for a, _ in self._edges)
        return [s for s in self._states if s not in has_out]

    def T(self) -> np.ndarray:
        """Return the graph matrix, shape (n, n): ``T[j, i] = 1`` iff ``i -> j`` exists."""
        t = np.zeros((self.n, self.n))
        t[self.dst, self.src] = 1.0
        return t

    def sibling_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Directed competitor pairs ``(j, k)``, j != k, that share a predecessor (each once)."""
        pairs: set[tuple[int, int]] = set()
        succ: dict[int, list[int]] = {}
        for s, d in zip(self.src.tolist(), self.dst.tolist()):
            succ.setdefault(s, []).append(d)
        for group in succ.values():
            for j in group:
                for k in group:
                    if j != k:
                        pairs.add((j, k))
        ordered = sorted(pairs)
        pj = np.array([p[0] for p in ordered], dtype=np.intp)
        pk = np.array([p[1] for p in ordered], dtype=np.intp)
        return pj, pk

    def C(self) -> np.ndarray:
        """Return the competitor matrix: ``C[j, k] = 1`` if j != k share a predecessor."""
        c = np.zeros((self.n, self.n))
        pj, pk = self.sibling_pairs()
        c[pj, pk] = 1.0
        return c

    def __eq__(self, other: object) -> bool:
        """Graphs are equal when states and transitions (in order) are equal."""
        return isinstance(other, Graph) and self._states == other._states and \
            self._edges == other._edges

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        """Short description."""
        return f'Graph(n={self.n}, transitions={self.n_edges})'
