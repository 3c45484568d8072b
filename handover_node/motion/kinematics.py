"""Panda forward kinematics, Jacobian and damped-least-squares IK (Pinocchio, example-robot-data).

The model is the example-robot-data 6.0.0 Panda URDF (nq = 9: 7 arm joints and 2 fingers); the
tool frame is ``panda_hand_tcp``. All poses are in the robot base frame ``panda_link0``.
"""

from __future__ import annotations

import dataclasses
import enum
import pathlib

import numpy as np
import pinocchio as pin

from handover_node.robot import (GRIPPER_MAX_OPENING, panda_urdf_path, Q_HOME, Q_MAX, Q_MIN,
                                 TCP_FRAME)

__all__ = ['IKStatus', 'IKResult', 'PandaKinematics', 'DOWN']

#: TCP orientation "gripper pointing down" (TCP z = -world z), as at ``Q_HOME``.
DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


class IKStatus(enum.Enum):
    """Outcome of an IK solve."""

    CONVERGED = 'converged'      #: target reached within tolerance
    UNREACHABLE = 'unreachable'  #: solver settled at the nearest reachable pose
    FAILED = 'failed'            #: no settled solution (iteration budget exhausted)


@dataclasses.dataclass(frozen=True)
class IKResult:
    """Detailed IK result: joints (7,), status, position error (m), rotation error (rad)."""

    q: np.ndarray
    status: IKStatus
    pos_error: float
    rot_error: float
    iterations: int


class PandaKinematics:
    """Kinematics of the Panda arm (7 joints) with the fingers held at a fixed opening.

    Parameters
    ----------
    margin : float
        Joint position margin (rad) kept from Franka's limits by the IK.
    finger : float
        Finger opening (m) used for the two finger joints (does not affect the TCP).
    urdf : str or Path, optional
        URDF file (default: the installed example-robot-data Panda).

    """

    def __init__(self, margin: float = 0.05, finger: float = GRIPPER_MAX_OPENING,
                 urdf: str | pathlib.Path | None = None) -> None:
        if not (0.0 <= margin < 0.5):
            raise ValueError(f'margin must be in [0, 0.5) rad, got {margin!r}')
        path = pathlib.Path(urdf) if urdf is not None else panda_urdf_path()
        self.model = pin.buildModelFromUrdf(str(path))
        if self.model.nq != 9:
            raise ValueError(f'expected a Panda model with nq = 9, got {self.model.nq}')
        self.data = self.model.createData()
        self.frame_id = self.model.getFrameId(TCP_FRAME)
        self.margin = float(margin)
        self.q_lo = np.maximum(self.model.lowerPositionLimit[:7], Q_MIN) + margin
        self.q_hi = np.minimum(self.model.upperPositionLimit[:7], Q_MAX) - margin
        self._q9 = np.zeros(9)
        self._q9[7:] = finger
        #: the frames of the URDF's links (base first), for link_poses and link_tree
        self._links = [i for i, f in enumerate(self.model.frames)
                       if f.type == pin.FrameType.BODY]

    def _update(self, q7: np.ndarray) -> pin.SE3:
        self._q9[:7] = q7
        pin.framesForwardKinematics(self.model, self.data, self._q9)
        return self.data.oMf[self.frame_id]

    def fk(self, q7: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the TCP position (3,) and rotation matrix (3, 3) for joints q7 (7,) in rad."""
        q7 = _check_q(q7)
        m = self._update(q7)
        return m.translation.copy(), m.rotation.copy()

    def pose(self, q7: np.ndarray) -> np.ndarray:
        """Return the TCP pose as a homogeneous matrix (4, 4)."""
        pos, rot = self.fk(q7)
        out = np.eye(4)
        out[:3, :3] = rot
        out[:3, 3] = pos
        return out

    def link_poses(self, q7: np.ndarray,
                   finger: float | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Return every link's pose in ``panda_link0``: ``{link: (position (3,), rotation)}``.

        ``finger`` (m per finger) places the two fingers; None keeps the opening of the
        constructor.
        """
        q7 = _check_q(q7)
        if finger is not None:
            self._q9[7:] = finger
        self._update(q7)
        return {self.model.frames[i].name: (self.data.oMf[i].translation.copy(),
                                            self.data.oMf[i].rotation.copy())
                for i in self._links}

    @property
    def link_tree(self) -> list[tuple[str, str]]:
        """Return ``(parent link, child link)`` of every joint of the URDF, from the base out."""
        frames = self.model.frames
        return [(frames[frames[frames[i].parentFrame].parentFrame].name, frames[i].name)
                for i in self._links[1:]]

    @property
    def fixed_links(self) -> frozenset[str]:
        """Return the links the URDF attaches to their parent by a fixed joint."""
        frames = self.model.frames
        return frozenset(frames[i].name for i in self._links[1:]
                         if frames[frames[i].parentFrame].type == pin.FrameType.FIXED_JOINT)

    def jacobian(self, q7: np.ndarray) -> np.ndarray:
        """Return the TCP Jacobian (6, 7), linear rows first, in the base-aligned frame."""
        q7 = _check_q(q7)
        self._q9[:7] = q7
        jac = pin.computeFrameJacobian(self.model, self.data, self._q9, self.frame_id,
                                       pin.LOCAL_WORLD_ALIGNED)
        return jac[:, :7].copy()

    def tcp_motion(self, q7: np.ndarray, dq7: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the TCP position (3,) and linear velocity (3,) at joints q7 moving at dq7.

        One Jacobian evaluation, which also places the TCP frame (cheaper than :meth:`fk`,
        which places every frame of the model).
        """
        jac = self.jacobian(q7)
        return self.data.oMf[self.frame_id].translation.copy(), jac[:3] @ np.asarray(dq7)

    def ik(self, target_pos: np.ndarray, target_rot: np.ndarray | None = None,
           q_seed: np.ndarray | None = None, **kwargs) -> tuple[np.ndarray, IKStatus]:
        """Solve the IK; return ``(q7, status)``. See :meth:`solve` for the keyword arguments."""
        res = self.solve(target_pos, target_rot, q_seed, **kwargs)
        return res.q, res.status

    def solve(self, target_pos: np.ndarray, target_rot: np.ndarray | None = None,
              q_seed: np.ndarray | None = None, tol: float = 1e-4, rot_tol: float = 1e-3,
              max_iter: int = 200, damping: float = 1e-3, rot_weight: float = 0.3,
              restarts: int = 0, seed: int = 0) -> IKResult:
        """Damped least squares IK with joint limits (projection into the margined limits).

        Iterates ``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` (position error ``e_p`` in m, rotation error
        ``log(R* Rᵀ)`` weighted by ``rot_weight``) and clips q into ``[q_lo, q_hi]``. The limit
        handling zeroes the Jacobian columns of joints that are pinned at a limit and pushed
        outwards, so the remaining joints keep reducing the error.

        Parameters
        ----------
        target_pos : ndarray, shape (3,)
            TCP position (m) in ``panda_link0``.
        target_rot : ndarray, shape (3, 3), optional
            TCP orientation; position-only IK when None.
        q_seed : ndarray, shape (7,), optional
            Start configuration (default ``Q_HOME``).
        tol, rot_tol : float
            Convergence tolerances on the position (m) and rotation (rad) errors.
        max_iter : int
            Iteration budget per attempt.
        damping : float
            Damping λ of the least squares step.
        rot_weight : float
            Weight (m/rad) of the rotation error against the position error.
        restarts : int
            Extra attempts from seeded random configurations when the first does not converge.
        seed : int
            Seed of the restart configurations.

        Returns
        -------
        IKResult
            ``CONVERGED`` within ``tol`` / ``rot_tol``; ``UNREACHABLE`` when the iteration settled
            (step below 1e-7 rad or no progress
            for 15 iterations) away from the target: q is the nearest reachable pose found;
            ``FAILED`` when the iteration budget ran out without settling (q is then the best
            iterate).

        """
        p_t = np.asarray(target_pos, dtype=float).reshape(-1)
        if p_t.shape != (3,) or not np.all(np.isfinite(p_t)):
            raise ValueError(f'target_pos must be a finite (3,) vector, got {target_pos!r}')
        r_t = None
        if target_rot is not None:
            r_t = np.asarray(target_rot, dtype=float)
            if r_t.shape != (3, 3) or not np.all(np.isfinite(r_t)):
                raise ValueError('target_rot must be a finite (3, 3) rotation matrix')
        q0 = Q_HOME if q_seed is None else _check_q(q_seed)
        best = self._solve_once(p_t, r_t, q0, tol, rot_tol, max_iter, damping, rot_weight)
        rng = np.random.default_rng(seed)
        for _ in range(restarts):
            if best.status is IKStatus.CONVERGED:
                break
            qr = rng.uniform(self.q_lo, self.q_hi)
            res = self._solve_once(p_t, r_t, qr, tol, rot_tol, max_iter, damping, rot_weight)
            if _cost(res, rot_weight) < _cost(best, rot_weight) or \
                    res.status is IKStatus.CONVERGED:
                best = res
        return best

    def _solve_once(self, p_t, r_t, q0, tol, rot_tol, max_iter, damping, rot_weight) -> IKResult:
        q = np.clip(q0, self.q_lo, self.q_hi)
        lam2 = damping ** 2
        dim = 3 if r_t is None else 6
        eye = np.eye(dim)
        e_p = np.zeros(3)
        e_r = np.zeros(3)
        status = IKStatus.FAILED
        it = 0
        best_q, best_c, since = q.copy(), np.inf, 0
        for it in range(1, max_iter + 1):
            m = self._update(q)
            e_p = p_t - m.translation
            if r_t is not None:
                e_r = pin.log3(r_t @ m.rotation.T)
            if np.linalg.norm(e_p) < tol and np.linalg.norm(e_r) < rot_tol:
                status = IKStatus.CONVERGED
                break
            cost = float(np.linalg.norm(e_p) + rot_weight * np.linalg.norm(e_r))
            if cost < best_c - 1e-7:
                best_q, best_c, since = q.copy(), cost, 0
            else:
                since += 1
                if since >= 15:  # no progress for 15 iterations: settled away from the target
                    status = IKStatus.UNREACHABLE
                    q = best_q
                    break
            jac = pin.computeFrameJacobian(self.model, self.data, self._q9, self.frame_id,
                                           pin.LOCAL_WORLD_ALIGNED)[:dim, :7]
            err = e_p if r_t is None else np.concatenate([e_p, rot_weight * e_r])
            if r_t is not None:
                jac = jac.copy()
                jac[3:] *= rot_weight
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * eye, err)
            # joints at a limit and pushed outwards do not move: drop their columns and re-solve
            pinned = ((q <= self.q_lo + 1e-9) & (dq < 0)) | ((q >= self.q_hi - 1e-9) & (dq > 0))
            if np.any(pinned):
                jac = jac.copy()
                jac[:, pinned] = 0.0
                dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * eye, err)
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q_new = np.clip(q + dq, self.q_lo, self.q_hi)
            if np.linalg.norm(q_new - q) < 1e-7:
                status = IKStatus.UNREACHABLE
                q = q_new
                break
            q = q_new
        if status is IKStatus.FAILED:
            q = best_q
        m = self._update(q)
        e_p = p_t - m.translation
        if r_t is not None:
            e_r = pin.log3(r_t @ m.rotation.T)
        pe, re = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
        if pe < tol and re < rot_tol:
            status = IKStatus.CONVERGED
        return IKResult(q.copy(), status, pe, re, it)


def _cost(res: IKResult, rot_weight: float) -> float:
    return res.pos_error + rot_weight * res.rot_error


def _check_q(q7: np.ndarray) -> np.ndarray:
    q = np.asarray(q7, dtype=float).reshape(-1)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise ValueError(f'q7 must be a finite (7,) joint vector, got shape {q.shape}')
    return q
