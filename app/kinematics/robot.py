"""The Robot: a loaded model with its kinematics, anatomical mapping and limit checks."""

from __future__ import annotations

import math

import numpy as np

from app.exceptions import InvalidInput, JointLimitViolation
from app.kinematics import chain
from app.kinematics.ik import ClosedFormIK, IKBatch
from app.kinematics.model import RobotModel, load_model
from app.kinematics.twist import HumerusTwist


class Robot:
    """Kinematics of one robot model. Angles in rad, lengths in m, q in joint order.

    ``q`` holds the standard D-H joint angles θ_i; anatomical angles are the clinician's
    goniometric angles, ``anatomical_deg = offset_deg + sign * q_deg`` per joint.
    """

    def __init__(self, model: RobotModel):
        self.model = model
        self.id = model.id
        self.dof = len(model.links)
        self.joint_names = tuple(j.id for j in model.joints)
        self._constants = chain.link_constants(model.links)
        self._offset = np.radians([j.anatomical_offset_deg for j in model.joints])
        self._sign = np.array([float(j.anatomical_sign) for j in model.joints])
        anat_limits = np.radians([[j.min_deg for j in model.joints],
                                  [j.max_deg for j in model.joints]])
        q_limits = self.q_from_anatomical(anat_limits)
        self.q_limits = np.sort(q_limits, axis=0)
        self.q_limits.setflags(write=False)
        self._ik = ClosedFormIK(model, self.q_limits)
        self.humerus_twist = HumerusTwist(self)
        """q (..., dof) -> the humerus twist (...) [rad], internal positive (app.kinematics.twist)"""

    def __repr__(self) -> str:
        return f"Robot({self.id!r}, dof={self.dof}, segments_m={self.model.segments_m})"

    def with_segments(self, **lengths_m: float) -> Robot:
        """This robot fitted to a patient: upper_arm, forearm, hand [m]."""
        return Robot(self.model.with_segments(**lengths_m))

    # -- forward kinematics -------------------------------------------------------------------
    def fk(self, q) -> np.ndarray:
        """q (..., dof) [rad] -> T_base_hand (..., 4, 4) [m]."""
        q = self._q_array(q)
        if q.ndim == 1:
            c, s, _ = chain.cos_sin(q)
            x, y, z, p = chain.walk(self._constants, c, s, keep_all=False)[-1]
            return np.array([[x[0], y[0], z[0], p[0]], [x[1], y[1], z[1], p[1]],
                             [x[2], y[2], z[2], p[2]], [0.0, 0.0, 0.0, 1.0]])
        return _in_chunks(q, (4, 4), self._fk_block)

    def _fk_block(self, q: np.ndarray) -> np.ndarray:
        c, s, batch = chain.cos_sin(q)
        end = chain.walk(self._constants, c, s, keep_all=False)[-1]
        return chain.matrices([end], batch)[..., 0, :, :]

    def frames(self, q) -> np.ndarray:
        """q (..., dof) -> T_base_i (..., dof + 1, 4, 4): the base frame, then each joint's frame
        (frame i moves with joint i; the last is the hand)."""
        q = self._q_array(q)
        c, s, batch = chain.cos_sin(q)
        return chain.matrices(chain.walk(self._constants, c, s), batch)

    def jacobian(self, q) -> np.ndarray:
        """q (..., dof) -> geometric Jacobian (..., 6, dof) in the base frame, rows [v; ω]."""
        q = self._q_array(q)
        if q.ndim == 1:
            return self._jacobian_block(q)
        return _in_chunks(q, (6, self.dof), self._jacobian_block)

    def _jacobian_block(self, q: np.ndarray) -> np.ndarray:
        c, s, batch = chain.cos_sin(q)
        return chain.jacobian_from_frames(chain.walk(self._constants, c, s), batch)

    # -- inverse kinematics -------------------------------------------------------------------
    def ik(self, T, *, swivel: float | None = None, q_ref=None) -> np.ndarray:
        """Every closed-form solution within the device limits: T (4, 4) -> (k, dof), k >= 0.

        Sorted by distance to ``q_ref`` when given. For exo7, ``swivel`` [rad] picks the elbow
        circle (default: the swivel of ``q_ref``, else 0, the elbow lowest).
        """
        T = np.asarray(T, dtype=float)
        if T.shape != (4, 4):
            raise InvalidInput("T", T.shape, "a 4x4 homogeneous matrix")
        ref = None if q_ref is None else self._q_array(q_ref)
        if self.dof == 7 and swivel is None:
            swivel = 0.0 if ref is None else self._ik.swivel_of(ref)
        q = self._ik.solve_one(T, swivel=None if swivel is None else float(swivel), q_ref=ref)
        if len(q) > 1:
            q = _unique(q)
        if ref is not None and len(q) > 1:
            q = q[np.argsort(np.linalg.norm(q - ref, axis=-1), kind="stable")]
        return q

    def ik_batch(self, T, *, swivel=None, q_ref=None) -> IKBatch:
        """All branches for many poses: T (N, 4, 4) -> IKBatch(q (N, B, dof), valid (N, B))."""
        T = np.asarray(T, dtype=float)
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise InvalidInput("T", T.shape, "an array of 4x4 matrices (N, 4, 4)")
        n = T.shape[0]
        ref = None if q_ref is None else np.broadcast_to(self._q_array(q_ref), (n, self.dof))
        if self.dof == 7 and swivel is None:
            swivel = 0.0 if ref is None else self.swivel(ref)
        sw = None if swivel is None else np.broadcast_to(np.asarray(swivel, float), (n,))
        return self._ik.solve(T, swivel=sw, q_ref=ref)

    def swivel(self, q) -> np.ndarray | float:
        """Swivel angle [rad] of configurations q (..., dof): the elbow's angle on its circle
        about shoulder->wrist, 0 with the elbow lowest."""
        return self._ik.swivel_of(self._q_array(q))

    # -- anatomical angles and limits ---------------------------------------------------------
    def anatomical_from_q(self, q) -> np.ndarray:
        """Joint angles q (..., dof) [rad] -> anatomical angles (..., dof) [rad]."""
        return self._offset + self._sign * np.asarray(q, dtype=float)

    def q_from_anatomical(self, angles) -> np.ndarray:
        """Anatomical angles (..., dof) [rad] -> joint angles q (..., dof) [rad]."""
        return self._sign * (np.asarray(angles, dtype=float) - self._offset)

    def check_limits(self, q, *, tol: float = 1e-9) -> None:
        """Raise :class:`JointLimitViolation` naming the first joint of q (dof,) outside the
        device limits (tolerance ``tol`` rad)."""
        q = self._q_array(q)
        for i, joint in enumerate(self.model.joints):
            if not self.joints_within_limits(q, tol=tol)[i]:
                raise JointLimitViolation(joint.id, math.degrees(self.anatomical_from_q(q)[i]),
                                          joint.min_deg, joint.max_deg)

    def joints_within_limits(self, q, *, tol: float = 1e-9) -> np.ndarray:
        """q (..., dof) -> bool (..., dof): each joint inside its device limits (tolerance
        ``tol`` rad): the one device-limit test."""
        q = np.asarray(q, dtype=float)
        return (q >= self.q_limits[0] - tol) & (q <= self.q_limits[1] + tol)

    def within_limits(self, q, *, tol: float = 1e-9) -> np.ndarray:
        """q (..., dof) -> bool (...): every joint inside the device limits."""
        return np.all(self.joints_within_limits(q, tol=tol), axis=-1)

    def _q_array(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.dof:
            raise InvalidInput("q", f"shape {q.shape}", f"(..., {self.dof}) joint angles in rad")
        return q


_CHUNK = 32768   # configurations per block: keeps the per-component temporaries in cache


def _in_chunks(q: np.ndarray, item_shape: tuple[int, ...], block) -> np.ndarray:
    """Apply ``block`` ((M, dof) -> (M, *item_shape)) over q (..., dof) in cache-sized blocks."""
    flat = q.reshape(-1, q.shape[-1])
    if len(flat) <= _CHUNK:
        return block(flat).reshape(q.shape[:-1] + item_shape)
    out = np.empty((len(flat),) + item_shape)
    for start in range(0, len(flat), _CHUNK):
        out[start:start + _CHUNK] = block(flat[start:start + _CHUNK])
    return out.reshape(q.shape[:-1] + item_shape)


def _unique(q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    keep = []
    for row in q:
        if all(np.max(np.abs(row - k)) > tol for k in keep):
            keep.append(row)
    return np.array(keep)


def load_robot(robot_id: str, **segments_m: float) -> Robot:
    """The robot of ``models/<robot_id>.toml``, optionally fitted to patient segment lengths."""
    model = load_model(robot_id)
    return Robot(model.with_segments(**segments_m) if segments_m else model)
