"""Cues to PSM inputs (biases B per transition, greediness g per state) from configuration.

The mapping is data, not code: each transition's bias and each state's greediness is an
arithmetic expression over named cues and named gains, written in ``config/handover.yaml``::

    mapping:
      gains: {g_abort: -2.0, g_decisive: 6.5}
      bias:
        holding->offer_left: "b_reach * readiness * extension_left"
      greediness:
        offer_left: "g_abort * (1 - readiness) + readiness * (...)"

The expression language is deliberately tiny and evaluated without ``eval()``: numbers, names
(cues and gains), ``+``, ``-`` (binary and unary), ``*``, parentheses, and the functions
``min(a, b, ...)``, ``max(a, b, ...)``, ``clip(x, lo, hi)``. Expressions are parsed once into
closures. Transitions without a bias expression get 0, states without a greediness expression
get ``default_greediness`` (1, the plain SHC). Results are clipped to ``bias_range`` and
``greediness_range``. Errors are :class:`MappingError` and name the field, e.g.
``mapping.bias['holding->offer_left']: unknown name 'extention_left'``.
"""

from __future__ import annotations

import math
import re
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from handover_node.errors import MappingError

__all__ = ['MappingError', 'CueMapping', 'compile_expression']

Env = Mapping[str, float]
Fn = Callable[[Env], float]

_TOKEN = re.compile(r'\s*(?:(\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)'
                    r'|([A-Za-z_][A-Za-z0-9_]*)|(.))')
_FUNCS = {'min': (2, None), 'max': (2, None), 'clip': (3, 3)}


def _tokenize(text: str, field: str) -> List[Tuple[str, str, int]]:
    """Split an expression into (kind, text, position) tokens."""
    tokens: List[Tuple[str, str, int]] = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:  # pragma: no cover - the pattern matches any character
            raise MappingError(f'{field}: cannot read {text[pos:]!r}')
        number, name, other = m.groups()
        start = m.start(m.lastindex)
        if number is not None:
            tokens.append(('num', number, start))
        elif name is not None:
            tokens.append(('name', name, start))
        elif other in '+-*(),':
            tokens.append(('op', other, start))
        else:
            raise MappingError(f'{field}: unexpected character {other!r} at position {start} '
                               f'in {text!r} (allowed: numbers, names, + - * ( ) ,)')
        pos = m.end()
    tokens.append(('end', '', len(text)))
    return tokens


class _Parser:
    """Recursive-descent parser producing closures over an environment mapping."""

    def __init__(self, text: str, names: Sequence[str], field: str) -> None:
        """Prepare to parse ``text`` with the allowed variable ``names``."""
        self.text = text
        self.names = set(names)
        self.field = field
        self.tokens = _tokenize(text, field)
        self.i = 0
        self.used: List[str] = []

    def _peek(self) -> Tuple[str, str, int]:
        """Return the current token."""
        return self.tokens[self.i]

    def _next(self) -> Tuple[str, str, int]:
        """Consume and return the current token."""
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def _fail(self, what: str, tok: Tuple[str, str, int]) -> MappingError:
        """Build a syntax error at ``tok``."""
        found = repr(tok[1]) if tok[0] != 'end' else 'the end'
        return MappingError(f'{self.field}: expected {what} at position {tok[2]} of '
                            f'{self.text!r}, found {found}')

    def parse(self) -> Fn:
        """Parse the whole expression."""
        fn = self._sum()
        if self._peek()[0] != 'end':
            raise self._fail('an operator or the end', self._peek())
        return fn

    def _sum(self) -> Fn:
        """Parse ``term (('+'|'-') term)*``."""
        fn = self._product()
        while self._peek()[:2] in (('op', '+'), ('op', '-')):
            op = self._next()[1]
            rhs = self._product()
            fn = _add(fn, rhs) if op == '+' else _sub(fn, rhs)
        return fn

    def _product(self) -> Fn:
        """Parse ``unary ('*' unary)*``."""
        fn = self._unary()
        while self._peek()[:2] == ('op', '*'):
            self._next()
            fn = _mul(fn, self._unary())
        return fn

    def _unary(self) -> Fn:
        """Parse ``'-' unary | '+' unary | atom``."""
        if self._peek()[:2] == ('op', '-'):
            self._next()
            inner = self._unary()
            return lambda env: -inner(env)
        if self._peek()[:2] == ('op', '+'):
            self._next()
            return self._unary()
        return self._atom()

    def _atom(self) -> Fn:
        """Parse a number, a name, a function call or a parenthesised expression."""
        tok = self._next()
        kind, text, _ = tok
        if kind == 'num':
            value = float(text)
            return lambda env: value
        if kind == 'op' and text == '(':
            fn = self._sum()
            if self._next()[:2] != ('op', ')'):
                raise self._fail("')'", self.tokens[self.i - 1])
            return fn
        if kind == 'name':
            if self._peek()[:2] == ('op', '('):
                return self._call(text, tok)
            if text not in self.names:
                raise MappingError(f'{self.field}: unknown name {text!r} in {self.text!r} '
                                   f'(known: {", ".join(sorted(self.names))})')
            self.used.append(text)
            return lambda env: env[text]
        raise self._fail('a number, a name or (', tok)

    def _call(self, name: str, tok: Tuple[str, str, int]) -> Fn:
        """Parse the argument list of a function call."""
        if name not in _FUNCS:
            raise MappingError(f'{self.field}: unknown function {name!r} in {self.text!r} '
                               f'(allowed: {", ".join(sorted(_FUNCS))})')
        self._next()
        args = [self._sum()]
        while self._peek()[:2] == ('op', ','):
            self._next()
            args.append(self._sum())
        if self._next()[:2] != ('op', ')'):
            raise self._fail("',' or ')'", self.tokens[self.i - 1])
        lo, hi = _FUNCS[name]
        if len(args) < lo or (hi is not None and len(args) > hi):
            raise MappingError(f'{self.field}: {name}() takes {lo}{"" if hi else "+"} '
                               f'arguments, got {len(args)} in {self.text!r}')
        if name == 'min':
            return lambda env: min(a(env) for a in args)
        if name == 'max':
            return lambda env: max(a(env) for a in args)
        x, a, b = args
        return lambda env: min(max(x(env), a(env)), b(env))


def _add(a: Fn, b: Fn) -> Fn:
    """Return the closure of ``a + b``."""
    return lambda env: a(env) + b(env)


def _sub(a: Fn, b: Fn) -> Fn:
    """Return the closure of ``a - b``."""
    return lambda env: a(env) - b(env)


def _mul(a: Fn, b: Fn) -> Fn:
    """Return the closure of ``a * b``."""
    return lambda env: a(env) * b(env)


def compile_expression(expr: object, names: Sequence[str], field: str) -> Tuple[Fn, List[str]]:
    """Compile a number or an expression string into ``(fn(env) -> float, names used)``.

    Raises
    ------
    MappingError
        Naming ``field`` on a syntax error, an unknown name or a non-finite constant.

    """
    if isinstance(expr, bool):
        raise MappingError(f'{field}: expected a number or an expression string, got {expr!r}')
    if isinstance(expr, (int, float)):
        value = float(expr)
        if not math.isfinite(value):
            raise MappingError(f'{field}: expected a finite number, got {expr!r}')
        return (lambda env: value), []
    if not isinstance(expr, str) or not expr.strip():
        raise MappingError(f'{field}: expected a number or an expression string, got {expr!r}')
    parser = _Parser(expr, names, field)
    return parser.parse(), parser.used


def _range(raw: object, field: str, default: Tuple[float, float]) -> Tuple[float, float]:
    """Validate a ``[lo, hi]`` pair."""
    if raw is None:
        return default
    if (not isinstance(raw, (list, tuple)) or len(raw) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw)
            or not raw[0] < raw[1]):
        raise MappingError(f'{field}: expected [lo, hi] with lo < hi, got {raw!r}')
    return float(raw[0]), float(raw[1])


class CueMapping:
    """Evaluate the configured bias and greediness expressions for one graph.

    Parameters
    ----------
    states : sequence of str
        State names, index order of the PSM.
    transitions : sequence of (str, str)
        Edges (from, to), edge order of the PSM.
    cue_names : sequence of str
        Names the expressions may use as cues.
    spec : mapping
        The ``mapping:`` block: ``gains`` (name -> number), ``bias`` ('from->to' -> expr),
        ``greediness`` (state -> expr), optional ``default_greediness``, ``bias_range``,
        ``greediness_range``.

    """

    def __init__(self, states: Sequence[str], transitions: Sequence[Tuple[str, str]],
                 cue_names: Sequence[str], spec: Mapping[str, object]) -> None:
        """Validate and compile the mapping; raise MappingError naming the field."""
        if not isinstance(spec, Mapping):
            raise MappingError(f'mapping: expected a mapping, got {type(spec).__name__}')
        known = {'gains', 'bias', 'greediness', 'default_greediness', 'bias_range',
                 'greediness_range'}
        for key in spec:
            if key not in known:
                raise MappingError(f'mapping.{key}: unknown key (known: '
                                   f'{", ".join(sorted(known))})')
        self.states = list(states)
        self.edges = [f'{a}->{b}' for a, b in transitions]
        self.cue_names = list(cue_names)
        self.gains: Dict[str, float] = {}
        raw_gains = spec.get('gains') or {}
        if not isinstance(raw_gains, Mapping):
            raise MappingError('mapping.gains: expected a mapping name -> number')
        for name, value in raw_gains.items():
            field = f'mapping.gains[{name!r}]'
            if not isinstance(name, str) or not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*', name):
                raise MappingError(f'{field}: expected an identifier name')
            if name in self.cue_names or name in _FUNCS:
                raise MappingError(f'{field}: the name clashes with a cue or function')
            self.set_gain(name, value, _field=field)
        names = self.cue_names + list(self.gains)
        default_g = spec.get('default_greediness', 1.0)
        if (isinstance(default_g, bool) or not isinstance(default_g, (int, float))
                or not math.isfinite(default_g)):
            raise MappingError(f'mapping.default_greediness: expected a number, got {default_g!r}')
        self.default_greediness = float(default_g)
        self.bias_range = _range(spec.get('bias_range'), 'mapping.bias_range', (-1.0, 1.0))
        self.greediness_range = _range(spec.get('greediness_range'),
                                       'mapping.greediness_range', (-5.0, 20.0))
        self._bias: List[Tuple[int, Fn]] = []
        self._greed: List[Tuple[int, Fn]] = []
        self.expressions: Dict[str, Dict[str, object]] = {'bias': {}, 'greediness': {}}
        for block, keys, target in (('bias', self.edges, self._bias),
                                    ('greediness', self.states, self._greed)):
            raw = spec.get(block) or {}
            if not isinstance(raw, Mapping):
                raise MappingError(f'mapping.{block}: expected a mapping')
            for key, expr in raw.items():
                field = f'mapping.{block}[{key!r}]'
                if key not in keys:
                    what = 'transition' if block == 'bias' else 'state'
                    raise MappingError(f'{field}: unknown {what} {key!r} (graph has: '
                                       f'{", ".join(keys)})')
                fn, _ = compile_expression(expr, names, field)
                target.append((keys.index(key), fn))
                self.expressions[block][key] = expr

    def set_gain(self, name: str, value: object, _field: Optional[str] = None) -> None:
        """Set a gain by name (finite number); raise MappingError for a bad value."""
        field = _field or f'mapping.gains[{name!r}]'
        if _field is None and name not in self.gains:
            raise MappingError(f'{field}: unknown gain (known: {", ".join(self.gains)})')
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value)):
            raise MappingError(f'{field}: expected a finite number, got {value!r}')
        self.gains[name] = float(value)

    def evaluate(self, cues: Mapping[str, float], gains: Optional[Mapping[str, float]] = None
                 ) -> Tuple[np.ndarray, np.ndarray]:
        """Return ``(bias per edge, shape (n_edges,), greediness per state, shape (n,))``.

        ``gains`` overrides some of the gains for this evaluation only.
        """
        env = dict(self.gains)
        if gains:
            env.update(gains)
        env.update(cues)
        bias = np.zeros(len(self.edges))
        greed = np.full(len(self.states), self.default_greediness)
        for k, fn in self._bias:
            bias[k] = fn(env)
        for k, fn in self._greed:
            greed[k] = fn(env)
        np.clip(bias, *self.bias_range, out=bias)
        np.clip(greed, *self.greediness_range, out=greed)
        return bias, greed
