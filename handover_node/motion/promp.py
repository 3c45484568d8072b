"""Probabilistic movement primitives over a phase z in [0, 1] (Paraschos et al., NIPS 2013).

A ProMP represents a distribution over trajectories ``y(z) = Ψ(z)ᵀ w`` of ``n_dof`` joints with
``w ~ N(μ_w, Σ_w)``; ``Ψ`` are normalised Gaussian basis functions of the phase. The velocity is
``ẏ = dΨ/dz · ż · w``, and the part of the acceleration the path's curvature makes,
``d²Ψ/dz² · ż² · w``. Weights are ordered joint-major: ``w[d * n_basis + b]``.
"""

from __future__ import annotations

import pathlib

import numpy as np

__all__ = ['ProMP', 'basis', 'basis_derivative', 'basis_second_derivative', 'default_width']


def _centres(n_basis: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, n_basis)


def _raw(z: np.ndarray, n_basis: int, width: float) -> tuple[np.ndarray, np.ndarray]:
    c = _centres(n_basis)
    diff = np.asarray(z, dtype=float)[..., None] - c
    b = np.exp(-0.5 * diff ** 2 / width)
    db = -diff / width * b
    return b, db


def default_width(n_basis: int) -> float:
    """Return the default basis variance: the squared spacing of the centres."""
    return (1.0 / (n_basis - 1)) ** 2


def basis(z: np.ndarray | float, n_basis: int, width: float) -> np.ndarray:
    """Normalised Gaussian basis ``ψ_b(z) = b_b(z) / Σ b(z)``, shape ``z.shape + (n_basis,)``."""
    b, _ = _raw(z, n_basis, width)
    return b / b.sum(axis=-1, keepdims=True)


def basis_derivative(z: np.ndarray | float, n_basis: int, width: float) -> np.ndarray:
    """Return the derivative ``dψ/dz`` of the normalised basis, shape ``z.shape + (n_basis,)``."""
    b, db = _raw(z, n_basis, width)
    s = b.sum(axis=-1, keepdims=True)
    ds = db.sum(axis=-1, keepdims=True)
    return (db * s - b * ds) / s ** 2


def basis_second_derivative(z: np.ndarray | float, n_basis: int, width: float) -> np.ndarray:
    """Return ``d²ψ/dz²`` of the normalised basis, shape ``z.shape + (n_basis,)``."""
    b, db = _raw(z, n_basis, width)
    diff = np.asarray(z, dtype=float)[..., None] - _centres(n_basis)
    ddb = (diff ** 2 / width - 1.0) / width * b
    s = b.sum(axis=-1, keepdims=True)
    ds = db.sum(axis=-1, keepdims=True)
    dds = ddb.sum(axis=-1, keepdims=True)
    return ddb / s - 2.0 * db * ds / s ** 2 - b * dds / s ** 2 + 2.0 * b * ds ** 2 / s ** 3


class ProMP:
    """A Gaussian over basis weights for ``n_dof`` joints.

    Parameters
    ----------
    mean_w : ndarray, shape (n_dof * n_basis,)
    cov_w : ndarray, shape (n_dof * n_basis, n_dof * n_basis)
    n_dof, n_basis : int
    width : float
        Basis variance ``h`` in phase units² (``b = exp(-(z - c)² / 2h)``).

    """

    def __init__(self, mean_w: np.ndarray, cov_w: np.ndarray, n_dof: int, n_basis: int,
                 width: float, _trusted: bool = False) -> None:
        if _trusted:  # internal: conditioning results, already checked and symmetric
            self._set(mean_w, cov_w, n_dof, n_basis, width)
            return
        if n_dof < 1 or n_basis < 2:
            raise ValueError(f'need n_dof >= 1 and n_basis >= 2, got {n_dof}, {n_basis}')
        if not width > 0:
            raise ValueError(f'width must be > 0, got {width!r}')
        k = n_dof * n_basis
        mean_w = np.asarray(mean_w, dtype=float).reshape(-1)
        cov_w = np.asarray(cov_w, dtype=float)
        if mean_w.shape != (k,) or cov_w.shape != (k, k):
            raise ValueError(f'mean_w must be ({k},) and cov_w ({k}, {k}); got '
                             f'{mean_w.shape}, {cov_w.shape}')
        if not (np.all(np.isfinite(mean_w)) and np.all(np.isfinite(cov_w))):
            raise ValueError('mean_w and cov_w must be finite')
        self._set(mean_w, 0.5 * (cov_w + cov_w.T), n_dof, n_basis, width)

    def _set(self, mean_w: np.ndarray, cov_w: np.ndarray, n_dof: int, n_basis: int,
             width: float) -> None:
        self.n_dof, self.n_basis, self.width = int(n_dof), int(n_basis), float(width)
        self.mean_w = mean_w
        self.cov_w = cov_w
        self._mean_mat = self.mean_w.reshape(n_dof, n_basis)             # (d, b)
        # Σ_w as (d·b·e, c): contracting c then b with ψ gives H Σ_w Hᵀ in two mat-vecs
        self._cov_last = np.ascontiguousarray(self.cov_w.reshape(-1, n_basis))
        self._c_basis = _centres(n_basis)

    # ------------------------------------------------------------------ learning
    @classmethod
    def learn(cls, phases: np.ndarray, demos: list[np.ndarray], n_basis: int = 15,
              width: float | None = None, ridge: float = 1e-6,
              cov_reg: float = 1e-6) -> 'ProMP':
        """Learn from demonstrations by ridge regression per demo, then a Gaussian over weights.

        Parameters
        ----------
        phases : ndarray, shape (T,)
            Phase samples in [0, 1] (shared by all demos).
        demos : list of ndarray, shape (T, n_dof)
            At least 2 demonstrations.
        n_basis : int
            Number of basis functions (centres evenly spaced on [0, 1]).
        width : float, optional
            Basis variance (default: the squared centre spacing).
        ridge : float
            Ridge term of the per-demo weight regression.
        cov_reg : float
            Added to the diagonal of the weight covariance (rad²), keeps it positive definite.

        """
        if len(demos) < 2:
            raise ValueError(f'demos: need at least 2 demonstrations, got {len(demos)}')
        width = default_width(n_basis) if width is None else width
        ws = cls.fit_weights(phases, demos, n_basis, width, ridge)
        return cls.from_weights(ws, np.asarray(demos[0]).shape[1], n_basis, width, cov_reg)

    @staticmethod
    def fit_weights(phases: np.ndarray, demos: list[np.ndarray], n_basis: int, width: float,
                    ridge: float) -> np.ndarray:
        """Return the ridge-regressed weights of each demo, shape (n_demos, n_dof * n_basis)."""
        z = np.asarray(phases, dtype=float).reshape(-1)
        if z.size < n_basis or np.any(z < 0) or np.any(z > 1):
            raise ValueError('phases must be >= n_basis samples in [0, 1]')
        ys = [np.asarray(d, dtype=float) for d in demos]
        n_dof = ys[0].shape[1]
        for y in ys:
            if y.shape != (z.size, n_dof) or not np.all(np.isfinite(y)):
                raise ValueError(f'demos: each must be a finite ({z.size}, {n_dof}) array')
        psi = basis(z, n_basis, width)                                   # (T, b)
        gram = psi.T @ psi + ridge * np.eye(n_basis)
        return np.stack([np.linalg.solve(gram, psi.T @ y).T.reshape(-1) for y in ys])

    @classmethod
    def from_weights(cls, weights: np.ndarray, n_dof: int, n_basis: int, width: float,
                     cov_reg: float) -> 'ProMP':
        """Return the Gaussian of per-demo weights (n_demos >= 2, rows of :meth:`fit_weights`)."""
        ws = np.asarray(weights, dtype=float)
        if ws.ndim != 2 or ws.shape[0] < 2:
            raise ValueError(f'weights: need at least 2 rows, got shape {ws.shape}')
        cov_w = np.cov(ws, rowvar=False) + cov_reg * np.eye(ws.shape[1])
        return cls(ws.mean(axis=0), cov_w, n_dof, n_basis, width)

    # ------------------------------------------------------------------ evaluation
    def _psi(self, z: float) -> tuple[np.ndarray, np.ndarray]:
        diff = _clip01(z) - self._c_basis
        b = np.exp(diff * diff * (-0.5 / self.width))
        db = diff * b * (-1.0 / self.width)
        s = b.sum()
        return b / s, (db * s - b * db.sum()) / (s * s)

    def _cov_of(self, psi: np.ndarray) -> np.ndarray:
        d, nb = self.n_dof, self.n_basis
        x = (self._cov_last @ psi).reshape(d, nb, d)
        return np.einsum('dbe,b->de', x, psi)

    def mean(self, z: float) -> np.ndarray:
        """Mean position (n_dof,) at phase z."""
        return self._mean_mat @ self._psi(z)[0]

    def cov(self, z: float) -> np.ndarray:
        """Position covariance (n_dof, n_dof) at phase z."""
        return self._cov_of(self._psi(z)[0])

    def mean_cov(self, z: float) -> tuple[np.ndarray, np.ndarray]:
        """Mean (n_dof,) and covariance (n_dof, n_dof) of the position at phase z."""
        psi = self._psi(z)[0]
        return self._mean_mat @ psi, self._cov_of(psi)

    def evaluate(self, z: float, zdot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean position (n_dof,), its covariance (n_dof, n_dof) and mean velocity (n_dof,)."""
        psi, dpsi = self._psi(z)
        return self._mean_mat @ psi, self._cov_of(psi), self._mean_mat @ dpsi * zdot

    def velocity(self, z: float, zdot: float) -> np.ndarray:
        """Mean velocity ``dΨ/dz · ż · μ_w`` (n_dof,) at phase z and phase velocity ż (1/s)."""
        return self._mean_mat @ self._psi(z)[1] * zdot

    def acceleration(self, z: float, zdot: float) -> np.ndarray:
        """Mean acceleration of the path at phase z and phase velocity ż: ``d²Ψ/dz² · ż² · μ_w``.

        The term of the phase's own acceleration (``dΨ/dz · z̈ · μ_w``) is left out: this is
        what the path's curvature asks of the arm at the rate ż.
        """
        diff = _clip01(z) - self._c_basis
        b = np.exp(diff * diff * (-0.5 / self.width))
        db = diff * b * (-1.0 / self.width)
        ddb = (diff * diff / self.width - 1.0) * b / self.width
        s, ds, dds = b.sum(), db.sum(), ddb.sum()
        ddpsi = (ddb - (2.0 * db * ds + b * dds) / s + 2.0 * b * ds * ds / (s * s)) / s
        return self._mean_mat @ ddpsi * (zdot * zdot)

    def state_distribution(self, z: float, zdot: float) -> tuple[np.ndarray, np.ndarray]:
        """Mean (2 n_dof,) and covariance (2 n_dof, 2 n_dof) of ``(q, q̇)`` at (z, ż)."""
        h = self.observation_matrix(z, zdot, with_velocity=True)
        return h @ self.mean_w, h @ self.cov_w @ h.T

    def observation_matrix(self, z: float, zdot: float = 0.0,
                           with_velocity: bool = False) -> np.ndarray:
        """Block matrix H with ``y = H w``: (n_dof, K) or (2 n_dof, K) with velocities."""
        z = _clip01(z)
        psi = basis(z, self.n_basis, self.width)
        eye = np.eye(self.n_dof)
        h = np.kron(eye, psi[None, :])
        if with_velocity:
            dpsi = basis_derivative(z, self.n_basis, self.width) * zdot
            h = np.vstack([h, np.kron(eye, dpsi[None, :])])
        return h

    # ------------------------------------------------------------------ conditioning
    def condition(self, z: float, y: np.ndarray, cov_y: np.ndarray | float) -> 'ProMP':
        """Return a new ProMP conditioned on the position ``y ~ N(y*, Σ*)`` at phase z.

        ``K = Σ_w Hᵀ (Σ* + H Σ_w Hᵀ)⁻¹``, ``μ_w' = μ_w + K (y* − H μ_w)``,
        ``Σ_w' = Σ_w − K H Σ_w``.
        """
        y = np.asarray(y, dtype=float).reshape(-1)
        if y.shape != (self.n_dof,) or not np.all(np.isfinite(y)):
            raise ValueError(f'y must be a finite ({self.n_dof},) vector')
        s_y = np.asarray(cov_y, dtype=float)
        if s_y.ndim == 0:
            s_y = float(s_y) * np.eye(self.n_dof)
        if s_y.shape != (self.n_dof, self.n_dof) or not np.all(np.isfinite(s_y)):
            raise ValueError(f'cov_y must be a scalar or ({self.n_dof}, {self.n_dof})')
        d, nb = self.n_dof, self.n_basis
        psi = self._psi(z)[0]
        sh = (self._cov_last @ psi).reshape(d * nb, d)             # Σ_w Hᵀ (K, d)
        hsh = np.einsum('dbe,b->de', sh.reshape(d, nb, d), psi)    # H Σ_w Hᵀ (d, d)
        gain = np.linalg.solve(s_y + hsh, sh.T).T                  # (K, d)
        mean_w = self.mean_w + gain @ (y - self._mean_mat @ psi)
        cov_w = self.cov_w - gain @ sh.T
        return ProMP(mean_w, 0.5 * (cov_w + cov_w.T), d, nb, self.width, _trusted=True)

    # ------------------------------------------------------------------ I/O
    def save(self, path: str | pathlib.Path) -> None:
        """Save to an ``.npz`` file."""
        np.savez(path, mean_w=self.mean_w, cov_w=self.cov_w, n_dof=self.n_dof,
                 n_basis=self.n_basis, width=self.width)

    @classmethod
    def load(cls, path: str | pathlib.Path) -> 'ProMP':
        """Load from an ``.npz`` file written by :meth:`save`."""
        with np.load(path) as f:
            return cls(f['mean_w'], f['cov_w'], int(f['n_dof']), int(f['n_basis']),
                       float(f['width']))


def _clip01(z: float) -> float:
    return min(max(float(z), 0.0), 1.0)
