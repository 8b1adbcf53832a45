"""The patient's arm alone, strapped to the robot's chain: the torque it takes to move it.

Inverse dynamics of an arm-only copy of the twin (the patient's segments with their anthropometric
masses and inertias, and their passive tone; no exoskeleton, no drives) at joint coordinates q:
``M_arm(q) qdd + c_arm(q, qd) + g_arm(q) - tau_tone(q, qd)``. The twin's interaction-torque
sensor is this minus the patient's spastic and end-range torque; a supervisor can use
``torque(q)`` as the load a relaxed arm puts on the robot at rest (its weight and tone).

Computed as the recursive Newton-Euler of the arm model's chain (:mod:`app.twin.arm_rne`,
compiled, from the model's own bodies: ``mj_rne`` to rounding) minus the passive tone, the arm
model's joint springs and dampers: the arm model has no constraints and no armature, so this is
``mj_inverse``'s answer (equal to 1e-12, tested), at about a tenth of its cost through the
bindings, since neither the mass matrix nor anything but the chain is computed. It keeps the
GIL. Both it and the tone are evaluated over a block of samples at once (:meth:`rne_rows`,
:meth:`ArmDynamics.passive`).
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np
from numba import types

from app.exceptions import InvalidInput
from app.twin.arm_rne import chain_table, gravity_rows, rne_rows
from app.twin.mjcf import DEFAULT_BODY_MASS_KG, twin_mjcf
from app.twin.patient import PatientModel


class ArmDynamics:
    """Inverse dynamics of ``robot``'s patient arm (fitted segments, ``body_mass_kg``)."""

    def __init__(self, robot, *, patient: PatientModel | str = "relaxed",
                 body_mass_kg: float = DEFAULT_BODY_MASS_KG, **mjcf_options):
        self.dof = robot.dof
        self.model = mujoco.MjModel.from_xml_string(
            twin_mjcf(robot, patient=patient, body_mass_kg=body_mass_kg, arm_only=True,
                      **mjcf_options))
        if self.model.dof_armature.any() or self.model.neq or self.model.njnt != self.dof:
            raise ValueError("the arm model must be a bare chain (no armature, no equality)")
        self.data = mujoco.MjData(self.model)
        self._chain = chain_table(self.model)
        m = self.model
        self._stiffness, self._damping = m.jnt_stiffness.copy(), m.dof_damping.copy()
        self._spring_q = m.qpos_spring.copy()

    def rne_into(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                 out: np.ndarray) -> None:
        """``M_arm(q) qdd + c_arm(q, qd) + g_arm(q)`` (dof,) [N·m] for q, qd, qdd, each (dof,)
        [rad, rad/s, rad/s²], written into ``out`` (a writable C-contiguous array). No checks:
        the hot path."""
        if not out.flags.c_contiguous:       # a reshape would copy, and the result be lost
            raise ValueError("out must be C-contiguous")
        rne_rows(self._chain, _row(q), _row(qd), _row(qdd), out.reshape(1, -1))

    def rne_rows(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                 out: np.ndarray) -> None:
        """:meth:`rne_into` for each row of q, qd, qdd ((n, dof) each) into ``out`` (n, dof):
        one call for a block of samples, the same numbers as row by row."""
        rne_rows(self._chain, np.ascontiguousarray(q, dtype=float),
                 np.ascontiguousarray(qd, dtype=float), np.ascontiguousarray(qdd, dtype=float),
                 out)

    def passive(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The arm's passive tone at (q, qd), each (..., dof): ``-k (q - q_rest) - b qd``."""
        q, qd = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
        out = np.zeros(q.shape)
        self.subtract_passive(q, qd, out)
        out *= -1.0
        return out

    def subtract_passive(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray) -> None:
        """``out -= passive(q, qd)`` in one compiled pass (q, qd, out (..., dof); out
        C-contiguous): the interaction-torque sensor's last step, without temporaries."""
        if not out.flags.c_contiguous or out.shape != np.shape(q) or out.shape != np.shape(qd):
            raise ValueError("out must be C-contiguous and shaped like q and qd")
        dof = self.dof
        _subtract_passive(np.ascontiguousarray(q, dtype=float).reshape(-1, dof),
                          np.ascontiguousarray(qd, dtype=float).reshape(-1, dof),
                          self._stiffness, self._damping, self._spring_q, out.reshape(-1, dof))

    def inverse(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """The generalized torque (dof,) [N·m] the cuffs apply to the arm for (q, qd, qdd):
        :meth:`rne_into` minus :meth:`passive`; a new array."""
        out = np.empty(self.dof)
        self.rne_into(q, qd, qdd, out)
        self.subtract_passive(q, qd, out)
        return out

    def inverse_rows(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """:meth:`inverse` for each row of q, qd, qdd ((n, dof) each): (n, dof) [N·m]."""
        out = np.empty(np.shape(q))
        self.rne_rows(q, qd, qdd, out)
        out -= self.passive(np.asarray(q, float), np.asarray(qd, float))
        return out

    def torque(self, q, qd=None, qdd=None) -> np.ndarray:
        """:meth:`inverse` with checks; qd and qdd default to zero (the arm held still)."""
        arrays = [np.asarray(x if x is not None else np.zeros(self.dof), dtype=float)
                  for x in (q, qd, qdd)]
        for name, x in zip(("q", "qd", "qdd"), arrays):
            if x.shape != (self.dof,) or not np.all(np.isfinite(x)):
                raise InvalidInput(name, x.tolist(), f"{self.dof} finite numbers")
        return self.inverse(*arrays)


class ArmWeight:
    """The torque the weight of the patient's arm puts on each joint at q [N·m]: what the cuffs
    carry while the arm is held still (the anthropometric segments of :class:`ArmDynamics`,
    gravity only: no tone, no motion). The supervisor subtracts it from the interaction torque,
    so its threshold is on the patient's resistance and the same for a light or a heavy arm."""

    def __init__(self, robot, *, body_mass_kg: float = DEFAULT_BODY_MASS_KG):
        self.dof = robot.dof
        self.model = mujoco.MjModel.from_xml_string(
            twin_mjcf(robot, body_mass_kg=body_mass_kg, arm_only=True))
        self._chain = chain_table(self.model)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """q (n, dof) [rad] -> the arm's weight at each joint (n, dof) [N·m]: the RNE of the
        arm held still (:func:`gravity_rows`, equal to :func:`rne_rows` at rest)."""
        q = np.ascontiguousarray(q, dtype=float)
        out = np.empty_like(q)
        gravity_rows(self._chain, q, out)
        return out


_m, _v = types.float64[:, ::1], types.float64[::1]


@numba.njit(types.void(_m, _m, _v, _v, _v, _m), cache=True)
def _subtract_passive(q, qd, k, b, q_rest, out):     # pragma: no cover - compiled
    # out -= -k (q - q_rest) - b qd, operation for operation as numpy evaluates it
    for i in range(q.shape[0]):
        for j in range(q.shape[1]):
            out[i, j] -= (-k[j]) * (q[i, j] - q_rest[j]) - b[j] * qd[i, j]


def _row(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float).reshape(1, -1)
