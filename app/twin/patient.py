"""Patient models: the torques a patient's own arm exerts at each joint, in anatomical terms.

Three presets, every parameter per joint and overridable (``patient_model(name, overrides=...)``):

- ``relaxed``: the passive tone of a relaxed arm, a weak spring about a rest posture and a little
  viscosity (``stiffness_nm_rad``, ``rest_deg``, ``damping_nm_s_rad``). Every preset has it.
- ``spastic``: plus a velocity-dependent resistance to stretch above a catch velocity, in the
  Modified Ashworth sense (little resistance when moved slowly, a catch and a resistance growing
  with speed when moved faster): ``spastic_gain_nm_s_rad · (|v| - catch_velocity_deg_s)`` for
  ``|v|`` above the catch, against motion in the ``spastic_resists`` direction. The default is a
  severe post-stroke flexor pattern: elbow flexors (resisting elbow extension) with a catch at
  4 deg/s, below the default elbow lift's peak elbow speed of 11.25 deg/s, and strong enough that
  the interaction torque at the elbow passes 5 N·m during that lift; milder wrist flexors and
  pronators.
- ``stiff``: plus a contracture, a stiff spring (``end_range_stiffness_nm_rad``) resisting motion
  beyond an end-range angle inside the ROM (``end_range_min_deg`` / ``end_range_max_deg``): by
  default the last 15° of elbow extension (below 15° of flexion) at 100 N·m/rad.

Directions are anatomical: ``positive`` is motion toward larger anatomical angles (flexion,
abduction, internal rotation, pronation, radial deviation), ``negative`` the opposite. The default
numbers are our choice (orders of magnitude of relaxed and spastic arms, not from a table).

``active``: a relaxed tone; the patient's voluntary torques toward the exercise's targets are
:mod:`app.twin.active_patient`'s (bound to a twin with ``TwinDriver.set_patient``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from app.exceptions import InvalidInput
from app.kinematics import JOINT_ORDER

DIRECTIONS = ("positive", "negative", "both")


@dataclass(frozen=True)
class JointTone:
    """The patient's own torque law at one joint (anatomical angles and speeds)."""

    stiffness_nm_rad: float = 0.0
    rest_deg: float = 0.0
    damping_nm_s_rad: float = 0.0
    catch_velocity_deg_s: float = math.inf
    spastic_gain_nm_s_rad: float = 0.0
    spastic_resists: str = "both"
    end_range_min_deg: float = -math.inf
    end_range_max_deg: float = math.inf
    end_range_stiffness_nm_rad: float = 0.0

    def check(self, where: str) -> JointTone:
        """This tone, or :class:`InvalidInput` naming ``where.<field>``."""
        for name in ("stiffness_nm_rad", "damping_nm_s_rad", "spastic_gain_nm_s_rad",
                     "end_range_stiffness_nm_rad"):
            _number(self, name, where, minimum=0.0, finite=True)
        _number(self, "rest_deg", where, minimum=-360.0, finite=True)
        _number(self, "catch_velocity_deg_s", where, minimum=0.0, finite=False)
        for name in ("end_range_min_deg", "end_range_max_deg"):
            _number(self, name, where, minimum=-math.inf, finite=False)
        if self.spastic_resists not in DIRECTIONS:
            raise InvalidInput(f"{where}.spastic_resists", self.spastic_resists,
                               "one of " + ", ".join(DIRECTIONS))
        if self.end_range_min_deg >= self.end_range_max_deg:
            raise InvalidInput(f"{where}.end_range_min_deg", self.end_range_min_deg,
                               f"below end_range_max_deg ({self.end_range_max_deg})")
        return self


def _number(tone: JointTone, name: str, where: str, *, minimum: float, finite: bool) -> None:
    value = getattr(tone, name)
    ok = (not isinstance(value, bool) and isinstance(value, (int, float))
          and not math.isnan(value) and value >= minimum and (math.isfinite(value) or not finite))
    if not ok:
        what = "a finite number" if finite else "a number (inf allowed)"
        raise InvalidInput(f"{where}.{name}", value, f"{what} >= {minimum:g}")


_RELAXED = {
    "shoulder_abduction": JointTone(stiffness_nm_rad=1.0, damping_nm_s_rad=0.5),
    "shoulder_flexion": JointTone(stiffness_nm_rad=1.0, damping_nm_s_rad=0.5),
    "shoulder_rotation": JointTone(stiffness_nm_rad=1.0, damping_nm_s_rad=0.3),
    "elbow_flexion": JointTone(stiffness_nm_rad=1.5, rest_deg=70.0, damping_nm_s_rad=0.3),
    "forearm_rotation": JointTone(stiffness_nm_rad=0.5, damping_nm_s_rad=0.05),
    "wrist_flexion": JointTone(stiffness_nm_rad=1.0, damping_nm_s_rad=0.05),
    "wrist_deviation": JointTone(stiffness_nm_rad=1.0, damping_nm_s_rad=0.05),
}
_SPASTIC = {
    "elbow_flexion": dict(catch_velocity_deg_s=4.0, spastic_gain_nm_s_rad=80.0,
                          spastic_resists="negative"),
    "forearm_rotation": dict(catch_velocity_deg_s=4.0, spastic_gain_nm_s_rad=5.0,
                             spastic_resists="negative"),
    "wrist_flexion": dict(catch_velocity_deg_s=4.0, spastic_gain_nm_s_rad=10.0,
                          spastic_resists="negative"),
}
_STIFF = {
    "elbow_flexion": dict(end_range_min_deg=15.0, end_range_stiffness_nm_rad=100.0),
}
# "active": a relaxed tone; its voluntary torques are app.twin.active_patient's.
_PRESETS = {"relaxed": {}, "spastic": _SPASTIC, "stiff": _STIFF, "active": {}}
PATIENT_MODELS = tuple(_PRESETS)


@dataclass(frozen=True)
class PatientModel:
    """A named patient: one :class:`JointTone` per joint id (all seven; a 6-DOF robot uses six)."""

    name: str
    joints: dict[str, JointTone]


def patient_model(name: str = "relaxed", *,
                  overrides: dict[str, dict[str, object]] | None = None) -> PatientModel:
    """A preset (``relaxed``, ``spastic``, ``stiff``) with per-joint ``overrides``, e.g.
    ``{"elbow_flexion": {"catch_velocity_deg_s": 8.0}}``; bad values raise InvalidInput."""
    if name not in _PRESETS:
        raise InvalidInput("patient_model", name, "one of " + ", ".join(PATIENT_MODELS))
    known = {f.name for f in fields(JointTone)}
    joints = {}
    for joint in JOINT_ORDER:
        tone = replace(_RELAXED[joint], **_PRESETS[name].get(joint, {}))
        joints[joint] = tone
    for joint, values in (overrides or {}).items():
        if joint not in joints:
            raise InvalidInput("patient.joint", joint, "one of " + ", ".join(JOINT_ORDER))
        if not isinstance(values, dict):
            raise InvalidInput(f"patient.{joint}", values, "a table of parameters")
        for key in values:
            if key not in known:
                raise InvalidInput(f"patient.{joint}.{key}", values[key],
                                   "a parameter among " + ", ".join(sorted(known)))
        joints[joint] = replace(joints[joint], **values)
    for joint, tone in joints.items():
        tone.check(f"patient.{joint}")
    return PatientModel(name=name, joints=joints)


def as_patient_model(patient: PatientModel | str) -> PatientModel:
    """A :class:`PatientModel` from itself or from a preset name."""
    return patient if isinstance(patient, PatientModel) else patient_model(patient)


class PatientTorque:
    """A patient model compiled for a robot, in joint coordinates q (rad, rad/s, N·m).

    The linear tone (``stiffness``, ``springref``, ``damping``, each (dof,)) becomes MuJoCo joint
    properties; the spastic and end-range terms are evaluated by :meth:`nonlinear_torque` every
    physics step into ``qfrc_applied``. Only a few joints carry them, so that runs over those
    joints in plain floats: cheaper than whole-array numpy calls at this size.
    """

    def __init__(self, model: PatientModel, robot):
        tones = [model.joints[j] for j in robot.joint_names]
        self.model = model
        self.stiffness = np.array([t.stiffness_nm_rad for t in tones])
        self.damping = np.array([t.damping_nm_s_rad for t in tones])
        self.springref = robot.q_from_anatomical(np.radians([t.rest_deg for t in tones]))
        ends = robot.q_from_anatomical(np.radians([[t.end_range_min_deg for t in tones],
                                                   [t.end_range_max_deg for t in tones]]))
        q_lo, q_hi = np.sort(ends, axis=0)
        self._active = []
        for i, (tone, joint) in enumerate(zip(tones, robot.model.joints)):
            gain, k_end = tone.spastic_gain_nm_s_rad, tone.end_range_stiffness_nm_rad
            if gain == 0 and k_end == 0:
                continue
            positive = tone.spastic_resists in ("positive", "both")
            negative = tone.spastic_resists in ("negative", "both")
            if joint.anatomical_sign < 0:      # anatomical positive motion is negative in q
                positive, negative = negative, positive
            self._active.append((i, math.radians(tone.catch_velocity_deg_s),
                                 gain * positive, gain * negative,
                                 float(q_lo[i]), float(q_hi[i]), k_end))
        self.has_nonlinear = bool(self._active)

    def table(self) -> np.ndarray:
        """The spastic and end-range terms as numbers, one row per joint that has them:
        (joint index, catch velocity [rad/s], gain against positive and against negative q
        motion [N·m·s/rad], end-range q_lo, q_hi [rad], end-range stiffness [N·m/rad]); the
        compiled block loop (:mod:`app.twin.block_loop`) evaluates them as
        :meth:`nonlinear_torque` does."""
        return np.array(self._active, dtype=float).reshape(-1, 7)

    def nonlinear_torque(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray) -> None:
        """Spastic plus end-range torque at (q, qd), each (dof,), into ``out`` [N·m]; joints
        without those terms are left as they are (zero)."""
        q_list, qd_list = q.tolist(), qd.tolist()
        for i, catch, gain_up, gain_down, q_lo, q_hi, k_end in self._active:
            v, x = qd_list[i], q_list[i]
            tau = 0.0
            if v > catch:
                tau = gain_up * (catch - v)
            elif v < -catch:
                tau = gain_down * (-catch - v)
            if x < q_lo:
                tau += k_end * (q_lo - x)
            elif x > q_hi:
                tau += k_end * (q_hi - x)
            out[i] = tau
