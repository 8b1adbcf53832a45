"""The patient's arm alone, strapped to the robot's chain: the torque it takes to move it.

Inverse dynamics of an arm-only copy of the twin (the patient's segments with their anthropometric
masses and inertias, and their passive tone; no exoskeleton, no drives) at joint coordinates q:
``M_arm(q) qdd + c_arm(q, qd) + g_arm(q) - tau_tone(q, qd)``. The twin's interaction-torque
sensor is this minus the patient's spastic and end-range torque; a supervisor can use
``torque(q)`` as the load a relaxed arm puts on the robot at rest (its weight and tone).

Computed as MuJoCo's recursive Newton-Euler (``mj_rne`` after the position and velocity
kinematics) minus the passive tone, the arm model's joint springs and dampers: the arm model has
no constraints and no armature, so this is ``mj_inverse``'s answer (equal to 1e-12, tested) at
about half its cost, since the mass matrix and its factorisation are never built. The MuJoCo
calls keep the GIL. The tone is vectorised (:meth:`ArmDynamics.passive`), so a block of samples
pays for it once.
"""

from __future__ import annotations

import mujoco
import numpy as np

from app.exceptions import InvalidInput
from app.twin.mjcf import DEFAULT_BODY_MASS_KG, twin_mjcf
from app.twin.patient import PatientModel

_kinematics, _com_pos, _com_vel = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_comVel
_rne = mujoco.mj_rne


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
        d = self.data
        self._qpos, self._qvel, self._qacc = d.qpos, d.qvel, d.qacc
        m = self.model
        self._stiffness, self._damping = m.jnt_stiffness.copy(), m.dof_damping.copy()
        self._spring_q = m.qpos_spring.copy()

    def rne_into(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                 out: np.ndarray) -> None:
        """``M_arm(q) qdd + c_arm(q, qd) + g_arm(q)`` (dof,) [N·m] for q, qd, qdd, each (dof,)
        [rad, rad/s, rad/s²], written into ``out``. No checks: the hot path."""
        m, d = self.model, self.data
        self._qpos[:] = q
        self._qvel[:] = qd
        self._qacc[:] = qdd
        _kinematics(m, d)
        _com_pos(m, d)
        _com_vel(m, d)
        _rne(m, d, 1, out)

    def passive(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The arm's passive tone at (q, qd), each (..., dof): ``-k (q - q_rest) - b qd``."""
        return -self._stiffness * (q - self._spring_q) - self._damping * qd

    def inverse(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """The generalized torque (dof,) [N·m] the cuffs apply to the arm for (q, qd, qdd):
        :meth:`rne_into` minus :meth:`passive`; a new array."""
        out = np.empty(self.dof)
        self.rne_into(q, qd, qdd, out)
        out -= self.passive(q, qd)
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
        self.data = mujoco.MjData(self.model)      # qvel stays 0, so the RNE is gravity alone
        self._qpos = self.data.qpos

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """q (n, dof) [rad] -> the arm's weight at each joint (n, dof) [N·m]."""
        m, d, qpos = self.model, self.data, self._qpos
        out = np.empty((len(q), self.dof))
        for i in range(len(q)):
            qpos[:] = q[i]
            _kinematics(m, d)
            _com_pos(m, d)
            _rne(m, d, 0, out[i])
        return out
