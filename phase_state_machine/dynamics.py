"""The phase-state machine's differential equation (seed Eq. 1) as pure functions.

Model (see ``docs/psm_core.md`` and ``psm-math.md``)::

    ẋ = η · x ∘ (α + M · |x|^γ) + δ̇ + e + ε · W(t)
    M = ρ0 + ρΔ ∘ (T + G)
    ρ0 = (α ⊗ β⁻¹) ∘ (I − 11ᵀ − α ⊗ α⁻¹),  ρΔ = (α ∘ (1 + ν⁻¹)) ⊗ β⁻¹
    G = T∘Gf − (T∘Gf)ᵀ − C∘Gc,  Gf[j, i] = clip((g_j − 1)/2, −1, 0),  Gc[j, k] = (g_k − 1)/2
    δ̇_j = Σ_i B[j, i] · (1 − |x_j|/β_j) · |x_i| x_i / β_i²                  (B[j, i] > 0)
    δ̇_j = Σ_i B[j, i] · (x_i/β_i)² · clip(2 α_j x_j / |B[j, i]|, −1, 1)        (B[j, i] < 0)
    η = 2^(Σ Λ̂ ∘ A)   (Λ̂: Λ normalised to sum 1)

``e`` is the phase-enslavement term (:func:`enslavement_term`). Bidirectional pairs use signed
edges: edge ``i -> j`` with sign σ ≠ 0 contributes its T and G entries only where
``σ · x_i · x_j >= 0`` (the vector field stays continuous because the switched terms vanish on
the switching planes ``x_i = 0`` / ``x_j = 0``).

``ρ0 · y`` needs no matrix: ``(ρ0 y)_j = α_j y_j/β_j − α_j Σ_i y_i/β_i − α_j² Σ_i y_i/(β_i α_i)``;
the ``ρΔ∘(T + G)`` part is a sum over edges and sibling pairs, so a step costs O(edges).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from phase_state_machine.activations import TINY, edge_activations
from phase_state_machine.graph import Graph
from phase_state_machine.params import PSMParams

__all__ = ['Model', 'Inputs', 'rho0_matvec', 'coupling_entries', 'bias_term',
           'speed_factor', 'enslavement_term', 'limit_speed', 'rhs']


@dataclass(frozen=True)
class Model:
    """The constant structure of a PSM: graph index arrays and per-state parameters.

    Attributes
    ----------
    n : int
        Number of states.
    src, dst, signs : ndarray, shape (n_edges,)
        Edge predecessor/successor indices and the signs of bidirectional edges (0 = one-way).
    pj, pk : ndarray, shape (n_pairs,)
        Directed sibling pairs (competitor ``k`` inhibits ``j``).
    alpha, beta, nu : ndarray, shape (n,)
        Growth rates (1/s), saddle positions, channel shapes.
    gamma : float
        Exponent of ``|x|``.

    """

    n: int
    src: np.ndarray
    dst: np.ndarray
    signs: np.ndarray
    pj: np.ndarray
    pk: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    nu: np.ndarray
    gamma: float

    @classmethod
    def build(cls, graph: Graph, params: PSMParams) -> 'Model':
        """Resolve the graph and parameters into arrays."""
        pj, pk = graph.sibling_pairs()
        return cls(n=graph.n, src=graph.src, dst=graph.dst, signs=graph.edge_signs,
                   pj=pj, pk=pk, alpha=params.per_state('alpha', graph.states),
                   beta=params.per_state('beta', graph.states),
                   nu=params.per_state('nu', graph.states), gamma=float(params.gamma))

    @property
    def bias_signs(self) -> np.ndarray:
        """Per edge: the direction (+1/-1) the bias pushes the successor relative to x_i."""
        return np.where(self.signs < 0, -1.0, 1.0)

    def rho_delta(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Entries ``ρΔ[rows, cols] = α_r (1 + 1/ν_r) / β_c``."""
        return self.alpha[rows] * (1.0 + 1.0 / self.nu[rows]) / self.beta[cols]


@dataclass(frozen=True)
class Inputs:
    """Runtime inputs, all resolved to arrays (see :class:`PhaseStateMachine` for setters).

    Attributes
    ----------
    bias : ndarray, shape (n_edges,)
        ``B[dst, src]`` per edge.
    greediness : ndarray, shape (n,)
        ``g`` per (successor) state.
    speed_edges, speed_states : ndarray, shapes (n_edges,), (n,)
        Speed exponents ``A`` of transitions and states.
    phase_target, phase_gain : ndarray, shape (n_edges,)
        Phase-enslavement targets in [0, 1] and gains (1/s, 0 = off).

    """

    bias: np.ndarray
    greediness: np.ndarray
    speed_edges: np.ndarray
    speed_states: np.ndarray
    phase_target: np.ndarray
    phase_gain: np.ndarray

    @classmethod
    def zeros(cls, n: int, n_edges: int) -> 'Inputs':
        """Neutral inputs: no bias, greediness 1, speed 0, no enslavement."""
        return cls(np.zeros(n_edges), np.ones(n), np.zeros(n_edges), np.zeros(n),
                   np.zeros(n_edges), np.zeros(n_edges))


def rho0_matvec(y: np.ndarray, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Return ``ρ0 · y`` in O(n) without forming ρ0."""
    yb = y / beta
    return alpha * (yb - yb.sum()) - alpha * alpha * float(np.dot(y, 1.0 / (beta * alpha)))


def coupling_entries(model: Model,
                     g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the sparse entries of ``ρΔ ∘ (T + G)`` for greediness ``g``.

    Returns
    -------
    rows, cols, vals : ndarray
        Entry positions and values (duplicates add up).
    edge : ndarray of int
        Per entry the edge whose sign gates it, or -1 for an always-active entry.

    """
    src, dst = model.src, model.dst
    gf = np.clip((g[dst] - 1.0) * 0.5, -1.0, 0.0)
    fwd = model.rho_delta(dst, src) * (1.0 + gf)
    back = -model.rho_delta(src, dst) * gf
    comp = -model.rho_delta(model.pj, model.pk) * (g[model.pk] - 1.0) * 0.5
    e_idx = np.arange(src.size)
    gate = np.where(model.signs != 0, e_idx, -1)
    rows = np.concatenate([dst, src, model.pj])
    cols = np.concatenate([src, dst, model.pk])
    vals = np.concatenate([fwd, back, comp])
    edge = np.concatenate([gate, gate, np.full(model.pj.size, -1)])
    return rows, cols, vals, edge


def edge_gates(x: np.ndarray, model: Model) -> np.ndarray:
    """Return per edge 1.0 where the edge exists at ``x`` (signed edges by quadrant), else 0."""
    prod = x[model.src] * x[model.dst] * model.signs
    return np.where((model.signs == 0) | (prod >= 0.0), 1.0, 0.0)


def bias_term(x: np.ndarray, model: Model, bias: np.ndarray) -> np.ndarray:
    """Return the bias velocity δ̇, shape (n,).

    A positive ``B[j, i]`` pushes towards ``j`` at full strength at the saddle ``i``:
    ``δ̇_j = B (1 − |x_j|/β_j) |x_i| x_i / β_i²`` (a signed edge pushes with its sign). A negative
    one *avoids* ``j``: a bounded push towards ``x_j = 0``,
    ``δ̇_j = B (x_i/β_i)² clip(2 α_j x_j / |B|, −1, 1)``, that holds ``x_j`` at 0 (net rate
    ``−α_j``) while ``|x_j| < |B|/α_j``. (Pushing ``x_j`` negative would not avoid ``j``:
    ``−e_j`` is a saddle of the same state.) Both forms vanish continuously as ``B -> 0``.
    """
    ax = np.abs(x)
    src, dst = model.src, model.dst
    pos = np.where(bias > 0.0, bias, 0.0)
    q = pos * model.bias_signs * ax[src] * x[src] / model.beta[src] ** 2
    out = np.bincount(dst, q, minlength=model.n) * (1.0 - ax / model.beta)
    neg = np.flatnonzero(bias < 0.0)
    if neg.size:
        i, j = src[neg], dst[neg]
        b = bias[neg]
        w = b * (x[i] / model.beta[i]) ** 2 * np.clip(2.0 * model.alpha[j] * x[j] / -b, -1.0, 1.0)
        out += np.bincount(j, w, minlength=model.n)
    return out


def speed_factor(x: np.ndarray, model: Model, speed_edges: np.ndarray,
                 speed_states: np.ndarray) -> float:
    """Return ``η = 2^(Σ Λ̂ ∘ A)`` with Λ normalised to sum 1."""
    lam = edge_activations(x, model.src, model.dst, model.signs)
    total = float(lam.sum())
    n2 = float(np.dot(x, x)) + TINY
    st = x * x * (max(0.0, 1.0 - total) / n2)
    expo = (float(np.dot(lam, speed_edges)) + float(np.dot(st, speed_states))) / max(1.0, total)
    return 2.0 ** expo


def enslavement_term(x: np.ndarray, model: Model, target: np.ndarray,
                     gain: np.ndarray) -> np.ndarray:
    """Return the phase-enslavement velocity that drives each edge's Φ towards its target.

    In the plane of edge ``i -> j`` write ``|x_i| = r cos θ``, ``|x_j| = r sin θ``; then
    ``dΦ/dθ = 1/(cos θ + sin θ)²``. The term rotates the state in that plane at
    ``θ̇ = k (Φ* − Φ) (|x_i| + |x_j|)² / (x_i² + x_j²)`` so that, on its own, it gives
    ``Φ̇ = k (Φ* − Φ)``: ``ẋ_i = −s_i |x_j| θ̇``, ``ẋ_j = s_j |x_i| θ̇`` (s: the coordinate's sign,
    for ``x_j = 0`` the edge's channel direction). It keeps the radius.
    """
    out = np.zeros(model.n)
    on = np.flatnonzero(gain)
    if on.size == 0:
        return out
    i = model.src[on]
    j = model.dst[on]
    xi, xj = x[i], x[j]
    ui, uj = np.abs(xi), np.abs(xj)
    si = np.where(xi >= 0.0, 1.0, -1.0)
    sj = np.where(xj > 0.0, 1.0, np.where(xj < 0.0, -1.0, si * model.bias_signs[on]))
    s = ui + uj
    phi = uj / (s + TINY)
    th = gain[on] * (target[on] - phi) * s * s / (ui * ui + uj * uj + TINY)
    np.add.at(out, i, -si * uj * th)
    np.add.at(out, j, sj * ui * th)
    return out


def limit_speed(dx: np.ndarray, limit: float) -> np.ndarray:
    """Scale ``dx`` down so that its norm is at most ``limit``."""
    if not np.isfinite(limit):
        return dx
    norm = float(np.sqrt(np.dot(dx, dx)))
    return dx * (limit / norm) if norm > limit else dx


def rhs(x: np.ndarray, graph: Graph, params: PSMParams,
        inputs: Optional[Inputs] = None) -> np.ndarray:
    """Return the deterministic drift ``ẋ`` at ``x`` (checked public version, no noise).

    Parameters
    ----------
    x : ndarray, shape (n,)
        State.
    graph : Graph
        The state graph.
    params : PSMParams
        Parameters.
    inputs : Inputs, optional
        Runtime inputs (default: neutral).

    Returns
    -------
    ndarray, shape (n,)
        ``ẋ`` (1/s), after the speed limit.

    """
    from phase_state_machine.inputs import check_state_vector
    model = Model.build(graph, params)
    x = check_state_vector(x, model.n, 'x')
    if inputs is None:
        inputs = Inputs.zeros(model.n, graph.n_edges)
    y = np.abs(x) ** model.gamma
    rows, cols, vals, edge = coupling_entries(model, inputs.greediness)
    gates = edge_gates(x, model)
    w = vals * np.where(edge >= 0, gates[np.maximum(edge, 0)], 1.0) * y[cols]
    m = rho0_matvec(y, model.alpha, model.beta) + np.bincount(rows, w, minlength=model.n)
    eta = speed_factor(x, model, inputs.speed_edges, inputs.speed_states)
    dx = eta * x * (model.alpha + m) + bias_term(x, model, inputs.bias)
    dx = dx + enslavement_term(x, model, inputs.phase_target, inputs.phase_gain)
    return limit_speed(dx, params.speed_limit)
