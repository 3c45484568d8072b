"""The stateful phase-state machine: inputs, stepping and outputs over the pure core.

Seed: R. Deimel, "Timely Negotiation and Correction of Shared Intentions With Body Motion"
(phase-state machine on stable heteroclinic channel networks). See ``docs/psm_core.md``.
"""

from __future__ import annotations

import math
from typing import Any, Optional, Sequence, Union

import numpy as np

from phase_state_machine import activations as act
from phase_state_machine.dynamics import Model
from phase_state_machine.exceptions import InputError, NumericalError
from phase_state_machine.graph import Graph, edge_name
from phase_state_machine.hybrid import HybridCore
from phase_state_machine.inputs import (check_finite, check_magnitude, check_state_vector,
                                        edge_values, speed_values, state_values)
from phase_state_machine.kernel import Kernel
from phase_state_machine.params import PSMParams

__all__ = ['PhaseStateMachine']

MODES = ('continuous', 'hybrid')
MAX_BIAS = 1e3
MAX_GREEDINESS = 1e3
MAX_GAIN = 1e4


class PhaseStateMachine:
    """A phase-state machine on a graph (continuous SHC dynamics or the hybrid baseline).

    Parameters
    ----------
    graph : Graph
        The state graph.
    params : PSMParams, optional
        Parameters (default ``PSMParams()``).
    initial : str or array_like (n,), optional
        Start state name (``x = β_i e_i``) or a state vector; default: the first state.
    mode : {'continuous', 'hybrid'}
        ``'hybrid'`` switches instantly and irreversibly (the discrete baseline).
    dense : bool, optional
        Force the dense (True) or sparse (False) kernel; default by size.

    Notes
    -----
    Inputs given as mappings by name update only the named entries; arrays replace all.
    Inputs are validated at the boundary (ValueError subclasses naming the input); a step that
    would make ``x`` non-finite leaves it unchanged and raises :class:`NumericalError`.

    """

    def __init__(self, graph: Graph, params: Optional[PSMParams] = None,
                 initial: Union[str, Sequence[float], np.ndarray, None] = None,
                 mode: str = 'continuous', dense: Optional[bool] = None) -> None:
        """Build the machine at ``initial``."""
        if not isinstance(graph, Graph):
            raise InputError(f'graph must be a Graph, got {type(graph).__name__}')
        if params is None:
            params = PSMParams()
        if not isinstance(params, PSMParams):
            raise InputError(f'params must be a PSMParams, got {type(params).__name__}')
        if mode not in MODES:
            raise InputError(f'mode must be one of {MODES}, got {mode!r}')
        self._graph = graph
        self._params = params
        self._mode = mode
        self._dense = dense
        self._dt = params.dt
        self._model = Model.build(graph, params)
        self._signs = (self._model.signs.astype(float) if self._model.signs.any()
                       else None)
        self._ends = np.concatenate([self._model.src, self._model.dst])
        self._edge_list = list(zip(self._model.src.tolist(), self._model.dst.tolist(),
                                   self._model.signs.astype(float).tolist()))
        self._kernel = Kernel(self._model, params, dense=dense)
        n, e = graph.n, graph.n_edges
        self._bias = np.zeros(e)
        self._greed = np.ones(n)
        self._speed_e = np.zeros(e)
        self._speed_s = np.zeros(n)
        self._ptarget = np.zeros(e)
        self._pgain = np.zeros(e)
        self._t = 0.0
        self._cache: dict[str, Any] = {}
        self._hybrid: Optional[HybridCore] = None
        self.reset(initial)

    # -- set-up ---------------------------------------------------------------------------------
    def reset(self, initial: Union[str, Sequence[float], np.ndarray, None] = None,
              t: float = 0.0) -> None:
        """Put the machine at ``initial`` (name or vector) and time ``t``; inputs are kept."""
        x = self._initial_vector(initial)
        self._x = x
        self._backup = x.copy()
        self._t = check_finite('t', t)
        self._cache = {}
        self._kernel.reset_filters()
        if self._mode == 'hybrid':
            state = int(np.argmax(np.abs(x) / self._model.beta))
            core = HybridCore(self._model, state, self._params.hybrid_threshold,
                              self._params.hybrid_duration, self._params.filter_time_constant)
            core.g = self._greed.copy()
            core.b_target = self._bias.copy()
            core.b = self._bias.copy()
            core.speed_e = self._speed_e.copy()
            self._hybrid = core

    def _initial_vector(self, initial: Any) -> np.ndarray:
        """Resolve a start state name or vector."""
        n = self._graph.n
        if initial is None:
            initial = self._graph.states[0]
        if isinstance(initial, str):
            try:
                i = self._graph.state_index(initial)
            except ValueError as exc:
                raise InputError(f'initial: {exc}') from None
            x = np.zeros(n)
            x[i] = self._model.beta[i]
            return x
        x = check_state_vector(initial, n, 'initial')
        if not np.any(x):
            raise InputError('initial must not be the zero vector (the origin is a repeller '
                             'with no state)')
        return x

    def set_graph(self, graph: Graph) -> None:
        """Change the transitions at runtime (same states); ``x`` does not jump.

        Per-transition inputs are carried over by name; inputs of removed transitions are
        dropped; new transitions start with neutral inputs.
        """
        if not isinstance(graph, Graph):
            raise InputError(f'graph must be a Graph, got {type(graph).__name__}')
        if graph.states != self._graph.states:
            raise InputError(f'graph: the states must stay the same ({self._graph.states}), '
                             f'got {graph.states}')
        old = {name: k for k, name in enumerate(self._graph.edge_names)}
        remap = [old.get(name, -1) for name in graph.edge_names]
        idx = np.array(remap, dtype=np.intp)
        keep = idx >= 0

        def carry(values: np.ndarray, default: float) -> np.ndarray:
            out = np.full(graph.n_edges, default)
            out[keep] = values[idx[keep]]
            return out

        filtered_b = carry(self._kernel.b, 0.0)
        filtered_g = self._kernel.g.copy()
        self._bias = carry(self._bias, 0.0)
        self._speed_e = carry(self._speed_e, 0.0)
        self._ptarget = carry(self._ptarget, 0.0)
        self._pgain = carry(self._pgain, 0.0)
        self._graph = graph
        self._model = Model.build(graph, self._params)
        self._signs = (self._model.signs.astype(float) if self._model.signs.any()
                       else None)
        self._ends = np.concatenate([self._model.src, self._model.dst])
        self._edge_list = list(zip(self._model.src.tolist(), self._model.dst.tolist(),
                                   self._model.signs.astype(float).tolist()))
        kernel = Kernel(self._model, self._params, dense=self._dense)
        kernel.rng = self._kernel.rng
        kernel.set_greediness(self._greed)
        kernel.set_bias(self._bias)
        kernel.g = filtered_g
        kernel.b = filtered_b
        kernel._rebuild_coupling()
        kernel._rebuild_bias()
        kernel._refresh_filtering()
        kernel._update_kappa()
        kernel.set_speed(self._speed_e, self._speed_s)
        kernel.set_enslavement(self._ptarget, self._pgain)
        self._kernel = kernel
        if self._hybrid is not None:
            b_now = carry(self._hybrid.b, 0.0)
            self._hybrid.set_model(self._model)
            self._hybrid.b = b_now
            self._hybrid.b_target = self._bias.copy()
            self._hybrid.speed_e = self._speed_e.copy()
        self._cache = {}

    def set_transitions(self, transitions: Sequence[Sequence[str]]) -> None:
        """Shortcut for :meth:`set_graph` with the same states and new transitions."""
        self.set_graph(self._graph.with_transitions(transitions))

    # -- inputs ---------------------------------------------------------------------------------
    def set_bias(self, bias: Any) -> None:
        """Set biases ``B[j, i]``: ``{'a->b': v}``, a per-successor vector (n,), or (n, n)."""
        self._bias = check_magnitude('bias', edge_values(bias, self._graph, 'bias', self._bias),
                                     MAX_BIAS)
        self._kernel.set_bias(self._bias)
        if self._hybrid is not None:
            self._hybrid.b_target = self._bias.copy()
        self._cache = {}

    def set_edge_bias(self, bias: Any) -> None:
        """Set the biases per transition in edge order, shape (n_edges,).

        The same as :meth:`set_bias` with these values as the (n, n) matrix, without building
        and checking one (cheaper when the inputs change at every tick).
        """
        arr = check_state_vector(bias, self._graph.n_edges, 'bias')
        self._bias = check_magnitude('bias', arr, MAX_BIAS)
        self._kernel.set_bias(self._bias)
        if self._hybrid is not None:
            self._hybrid.b_target = self._bias.copy()
        self._cache = {}

    def set_inputs(self, bias: np.ndarray, greediness: np.ndarray) -> None:
        """Set the biases per transition (edge order) and the greediness per state together.

        The same as :meth:`set_edge_bias` and :meth:`set_greediness` with these vectors
        (validated alike; an invalid input raises their errors), at less cost per call.
        """
        n, e = self._graph.n, self._graph.n_edges
        b = np.array(bias, dtype=float)
        g = np.array(greediness, dtype=float)
        if b.shape != (e,) or g.shape != (n,):
            self.set_edge_bias(bias)  # raises the shape error
            self.set_greediness(greediness)
            return
        b_list, g_list = b.tolist(), g.tolist()
        if not (all(map(math.isfinite, b_list)) and all(map(math.isfinite, g_list))
                and max(map(abs, b_list), default=0.0) <= MAX_BIAS
                and max(map(abs, g_list)) <= MAX_GREEDINESS):
            self.set_edge_bias(b)  # raises the finiteness or magnitude error
            self.set_greediness(g)
            return
        self._bias = b
        self._greed = g
        self._kernel.set_inputs(b, g)
        if self._hybrid is not None:
            self._hybrid.b_target = b.copy()
            self._hybrid.g = g.copy()
        self._cache = {}

    def set_greediness(self, greediness: Any) -> None:
        """Set the greediness ``g`` per state: ``{'b': 2.0}`` or a vector (n,)."""
        self._greed = check_magnitude(
            'greediness', state_values(greediness, self._graph, 'greediness', self._greed),
            MAX_GREEDINESS)
        self._kernel.set_greediness(self._greed)
        if self._hybrid is not None:
            self._hybrid.g = self._greed.copy()
        self._cache = {}

    def set_speed(self, speed: Any) -> None:
        """Set speed exponents ``A``: ``{'a->b': -2.0, 'b': 0.0}`` or a matrix (n, n)."""
        self._speed_e, self._speed_s = speed_values(speed, self._graph, self._speed_e,
                                                    self._speed_s)
        self._kernel.set_speed(self._speed_e, self._speed_s)
        if self._hybrid is not None:
            self._hybrid.speed_e = self._speed_e.copy()
        self._cache = {}

    def set_phase_targets(self, targets: Any, gains: Any = None) -> None:
        """Enslave transition phases: targets ``{'a->b': Φ*}`` in [0, 1], gains (1/s) >= 0.

        A scalar ``gains`` applies to every named target. Gain 0 releases a transition.
        Combine with ``g_j = 0`` (a halted channel) for pure tracking; with ``g_j = 1`` the
        channel's own flow adds a lag of about (natural dΦ/dt) / gain.
        """
        tgt = edge_values(targets, self._graph, 'phase_target', self._ptarget)
        if np.any((tgt < 0.0) | (tgt > 1.0)):
            raise InputError(f'phase_target values must be in [0, 1], got {tgt.tolist()}')
        if gains is None:
            gain = self._pgain
        elif np.isscalar(gains) and isinstance(targets, dict):
            g = check_finite('phase_gain', gains)
            gain = self._pgain.copy()
            for k in targets:
                gain[self._graph.edge_index(k)] = g
        else:
            gain = edge_values(gains, self._graph, 'phase_gain', self._pgain)
        check_magnitude('phase_gain', gain, MAX_GAIN)
        if np.any(gain < 0.0):
            raise InputError(f'phase_gain values must be >= 0, got {gain.tolist()}')
        self._ptarget, self._pgain = tgt, gain
        self._kernel.set_enslavement(tgt, gain)
        self._cache = {}

    # -- stepping -------------------------------------------------------------------------------
    def step(self, dt: Optional[float] = None) -> None:
        """Advance by ``dt`` seconds (default ``params.dt``), sub-stepping as needed."""
        if dt is None:
            dt = self._dt
        else:
            if type(dt) is not float or not math.isfinite(dt):
                dt = check_finite('dt', dt)
            if dt <= 0.0:
                raise InputError(f'dt must be > 0, got {dt}')
        if self._hybrid is not None:
            self._hybrid.advance(dt)
            self._x = self._hybrid.x()
        else:
            x = self._x
            np.copyto(self._backup, x)
            self._kernel.advance(x, dt)
            if not math.isfinite(x.dot(x)):
                np.copyto(x, self._backup)
                raise NumericalError(f'step at t={self._t}: the state would become non-finite; '
                                     f'state unchanged (inputs too large for dt?)')
        self._t += dt
        if self._cache:
            self._cache = {}

    def advance(self, duration: float) -> None:
        """Advance by ``duration`` seconds in steps of ``params.dt`` (a shorter last step)."""
        duration = check_finite('duration', duration)
        if duration < 0.0:
            raise InputError(f'duration must be >= 0, got {duration}')
        k = int(duration / self._dt + 1e-9)
        for _ in range(k):
            self.step()
        rest = duration - k * self._dt
        if rest > 1e-12:
            self.step(rest)

    # -- outputs --------------------------------------------------------------------------------
    @property
    def graph(self) -> Graph:
        """Return the current graph."""
        return self._graph

    @property
    def params(self) -> PSMParams:
        """Return the parameters."""
        return self._params

    @property
    def mode(self) -> str:
        """``'continuous'`` or ``'hybrid'``."""
        return self._mode

    @property
    def t(self) -> float:
        """Time (s)."""
        return self._t

    @property
    def x(self) -> np.ndarray:
        """State vector, shape (n,) (a copy)."""
        return self._x.copy()

    @property
    def bias(self) -> np.ndarray:
        """Bias targets per edge, shape (n_edges,) (a copy)."""
        return self._bias.copy()

    @property
    def greediness(self) -> np.ndarray:
        """Greediness targets per state, shape (n,) (a copy)."""
        return self._greed.copy()

    @property
    def filtered_inputs(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the low-passed (bias per edge, greediness per state) the dynamics use."""
        if self._hybrid is not None:
            return self._hybrid.b.copy(), self._greed.copy()
        return self._kernel.b.copy(), self._kernel.g.copy()

    @property
    def velocity(self) -> np.ndarray:
        """Deterministic drift ``dx/dt`` at the current state, shape (n,)."""
        if 'dx' not in self._cache:
            if self._hybrid is not None:
                self._cache['dx'] = self._hybrid_velocity()
            else:
                self._cache['dx'] = self._kernel.drift(self._x.copy())
        return self._cache['dx'].copy()

    def _hybrid_velocity(self) -> np.ndarray:
        """Finite-difference velocity of the hybrid x along its running transition."""
        h = self._hybrid
        if h.edge_ij is None:
            return np.zeros(self._graph.n)
        p0 = h.phase
        dp = 1e-6
        h.phase = min(1.0, p0 + dp)
        x1 = h.x()
        h.phase = p0
        return (x1 - h.x()) / dp * h.rate

    def _edge_outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the per-edge Λ, Φ, dΦ/dt (cached per step)."""
        if 'edges' not in self._cache:
            if self._hybrid is not None:
                self._cache['edges'] = self._hybrid.edge_outputs()
            else:
                m = self._model
                lam = act.edge_activations(self._x, m.src, m.dst, m.signs)
                phi = act.edge_phases(self._x, m.src, m.dst)
                self._cache['edges'] = (lam, phi, None)
        lam, phi, dphi = self._cache['edges']
        if dphi is None:
            m = self._model
            dphi = act.edge_phase_velocities(self._x, self.velocity, m.src, m.dst)
            self._cache['edges'] = (lam, phi, dphi)
        return lam, phi, dphi

    def outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(edge Λ, edge Φ, state Λ)`` of the current state, computed in one pass.

        New arrays, equal to :attr:`edge_activations`, :attr:`edge_phases` and
        :attr:`state_activations` (cheaper than reading the three properties).
        """
        if self._hybrid is not None:
            lam, phi, _ = self._hybrid.edge_outputs()
            return lam, phi, self._hybrid.state_outputs()
        m = self._model
        if self._kernel.scalar:
            return act.outputs_small(self._x, self._edge_list)
        return act.outputs(self._x, m.src, m.dst, self._signs, self._ends)

    @property
    def edge_activations(self) -> np.ndarray:
        """Transition activations Λ, shape (n_edges,), edge order."""
        if 'lam' not in self._cache:
            if self._hybrid is not None:
                self._cache['lam'] = self._hybrid.edge_outputs()[0]
            else:
                m = self._model
                self._cache['lam'] = act.edge_activations(self._x, m.src, m.dst, m.signs)
        return self._cache['lam'].copy()

    @property
    def edge_phases(self) -> np.ndarray:
        """Transition phases Φ, shape (n_edges,), edge order (meaningful while Λ > 0)."""
        if self._hybrid is not None:
            return self._hybrid.edge_outputs()[1]
        m = self._model
        return act.edge_phases(self._x, m.src, m.dst)

    @property
    def edge_phase_velocities(self) -> np.ndarray:
        """Phase velocities dΦ/dt (1/s), shape (n_edges,), edge order."""
        if self._hybrid is not None:
            return self._hybrid.edge_outputs()[2]
        m = self._model
        return act.edge_phase_velocities(self._x, self.velocity, m.src, m.dst)

    @property
    def state_activations(self) -> np.ndarray:
        """State activations Λ[i, i], shape (n,)."""
        if self._hybrid is not None:
            return self._hybrid.state_outputs()
        return act.state_activations(self._x, self.edge_activations)

    @property
    def activations(self) -> np.ndarray:
        """Λ, shape (n, n): ``[j, i]`` = transition ``i -> j``, diagonal = states.

        The transition part can sum to more than 1 while two transitions compete; see
        :attr:`normalized_activations` for mixing weights.
        """
        m = self._model
        return act.to_matrix(m.n, m.src, m.dst, self.edge_activations, self.state_activations)

    @property
    def normalized_activations(self) -> np.ndarray:
        """Λ scaled to sum to exactly 1 (use these as mixing weights)."""
        return act.normalized(self.activations)

    @property
    def phases(self) -> np.ndarray:
        """Φ, shape (n, n): ``[j, i]`` = phase of ``i -> j`` (0 elsewhere)."""
        m = self._model
        return act.to_matrix(m.n, m.src, m.dst, self.edge_phases)

    @property
    def phase_velocities(self) -> np.ndarray:
        """dΦ/dt, shape (n, n), same layout as :attr:`phases`."""
        m = self._model
        return act.to_matrix(m.n, m.src, m.dst, self.edge_phase_velocities)

    def dominant(self) -> tuple[str, str, float, Optional[float]]:
        """Return the most active component: ``(kind, name, activation, phase or None)``."""
        lam = self.edge_activations
        st = self.state_activations
        i = int(np.argmax(st))
        if lam.size and float(lam.max()) > float(st[i]):
            e = int(np.argmax(lam))
            a, b = self._graph.transitions[e]
            return 'transition', edge_name(a, b), float(lam[e]), float(self.edge_phases[e])
        return 'state', self._graph.states[i], float(st[i]), None

    def __repr__(self) -> str:
        """Short description."""
        kind, name, a, _ = self.dominant()
        return f'PhaseStateMachine(n={self._graph.n}, t={self._t:.3f}, {kind} {name} {a:.2f})'
