"""The simulated patient ``active``: voluntary joint torques toward the exercise's next target.

The patient follows an *intent*: the planned motion delayed by a reaction time (default 200 ms,
the order of a simple visual reaction time, e.g. Welford 1980; Kosinski 2013's review gives
180-220 ms for young adults), optionally aiming ``overshoot_deg`` beyond every keyframe in the
direction of travel (to test the ROM walls). At every physics step the muscles produce

    tau = capacity · sat_strength( ID_arm(intent) + kp (q_intent - q(t - delay))
                                   + kd (qd_intent - qd(t - delay))
                                   + k_i (q_intent - q) + b_i (qd_intent - qd) )

an internal model of the arm (its inverse dynamics along the intent: weight, inertia and the
arm's own passive tone, the twin's ``ArmDynamics``), a feedback on what the
patient perceived a reaction time ago, and the muscles' intrinsic stiffness and viscosity about
the intended motion (no delay: the co-contracted muscle itself), saturated at the joint's
strength, all scaled by the
capacity 0..1 (a paretic arm activates that fraction of what the movement needs, and never more
than that fraction of a healthy adult's strength). Optional fatigue: the capacity falls as
``exp(-W / fatigue_work_j)`` with the positive work W the patient has done. Spasticity and
contracture come from the tone presets (``spastic``, ``stiff``), which combine with it.

Strength: maximal isometric joint torques of healthy adults, rounded, for a 75 kg adult and
scaled with body mass: shoulder flexion 60 N·m, abduction 50, rotation 35, elbow flexion 60
(Harbo, Brincks & Andersen 2012, Eur J Appl Physiol 112:267, 178 healthy subjects), forearm
rotation 8 (Gallagher et al. 1997, J Hand Surg), wrist flexion 12 and deviation 10 (Delp,
Grierson & Buchanan 1996, J Biomech 29:1371). The feedback gains are our choice: stable with
the reaction delay on the exo6 and exo7 twins, and stiff enough to follow the slow exercises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import types

from app.exceptions import InvalidInput

STRENGTH_NM_75KG = {"shoulder_abduction": 50.0, "shoulder_flexion": 60.0,
                    "shoulder_rotation": 35.0, "elbow_flexion": 60.0, "forearm_rotation": 8.0,
                    "wrist_flexion": 12.0, "wrist_deviation": 10.0}
# Gains by joint: on the delayed perception (kp [N·m/rad], kd [N·m·s/rad]) and intrinsic
# (k_i [N·m/rad], b_i [N·m·s/rad]).
_GAINS = {"shoulder_abduction": (8.0, 2.0, 15.0, 3.0), "shoulder_flexion": (8.0, 2.0, 15.0, 3.0),
          "shoulder_rotation": (5.0, 1.0, 8.0, 1.5), "elbow_flexion": (6.0, 1.5, 8.0, 1.5),
          "forearm_rotation": (0.5, 0.05, 1.0, 0.1), "wrist_flexion": (0.5, 0.05, 1.0, 0.1),
          "wrist_deviation": (0.5, 0.05, 1.0, 0.1)}
# Columns of the per-joint table: strength, kp, kd, k_i, b_i.
# ring index, intent t0 [s], intent period [s], capacity, fatigue work [J] (0: none), positive
# work done [J], physics timestep [s]
STATE_SIZE = 7


@dataclass(frozen=True)
class ActivePatient:
    """The voluntary part of a simulated patient. capacity 0..1; overshoot_deg >= 0 past each
    keyframe; reaction_delay_s 0..1; fatigue_work_j: the positive work after which capacity
    has fallen to 1/e (None: no fatigue); range_deg: the patient's own active range of some
    joints, ``{joint: (min, max)}`` anatomical degrees: the patient never aims beyond it (the
    truth a ROM assessment should find)."""

    capacity: float = 1.0
    overshoot_deg: float = 0.0
    reaction_delay_s: float = 0.2
    fatigue_work_j: float | None = None
    range_deg: dict | None = None

    def __post_init__(self):
        _check("patient_capacity", self.capacity, 0.0, 1.0)
        _check("patient_overshoot_deg", self.overshoot_deg, 0.0, 45.0)
        _check("patient_reaction_delay_s", self.reaction_delay_s, 0.0, 1.0)
        if self.fatigue_work_j is not None:
            _check("patient_fatigue_work_j", self.fatigue_work_j, 1e-6, 1e9)
        for joint, bounds in (self.range_deg or {}).items():
            if joint not in STRENGTH_NM_75KG or len(bounds) != 2 or not bounds[0] < bounds[1]:
                raise InvalidInput(f"patient_range_deg.{joint}", bounds,
                                   "a known joint with (min, max), min < max")

    def q_bounds(self, robot) -> np.ndarray | None:
        """The patient's own range in joint coordinates (2, dof) [rad] (inf elsewhere)."""
        if not self.range_deg:
            return None
        lo, hi = np.full(robot.dof, -np.inf), np.full(robot.dof, np.inf)
        for joint, (a, b) in self.range_deg.items():
            j = robot.joint_names.index(joint)
            ends = np.sort(robot.q_from_anatomical(np.radians(np.full((2, robot.dof), 0.0)
                                                              + np.array([[a], [b]])))[:, j])
            lo[j], hi[j] = ends
        return np.stack([lo, hi])

    def joint_table(self, joint_names, body_mass_kg: float) -> np.ndarray:
        """(dof, 5): strength [N·m], kp, kd, k_i, b_i per joint."""
        scale = body_mass_kg / 75.0
        return np.array([(STRENGTH_NM_75KG[j] * scale, *_GAINS[j]) for j in joint_names])


def _check(field: str, value, lo: float, hi: float) -> None:
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or not lo <= value <= hi):
        raise InvalidInput(field, value, f"a number from {lo:g} to {hi:g}")


def intent_rows(q: np.ndarray, qd: np.ndarray, keyframe_ticks, arm_model, *,
                overshoot_rad: float, delay_ticks: int, period_s: float,
                q_bounds: np.ndarray | None = None) -> np.ndarray:
    """The patient's intent at the control period ``period_s`` from the planned q, qd (n, dof) and the
    ticks of its keyframes: (n, 3 dof) rows of q_intent, qd_intent and the torque the patient's
    internal model of the arm says the intended motion takes (``arm_model``: q, qd, qdd
    (n, dof) -> (n, dof) N·m: the arm's inverse dynamics, its weight and passive tone included). Every keyframe a joint moves into is aimed
    ``overshoot_rad`` past it in the direction of travel: the aim's offset moves from one
    keyframe's to the next along a minimum-jerk profile of the segment's time, so the intent
    stays smooth. ``q_bounds`` ((2, dof) [rad]): the patient's own range, where the intent
    stops. Then the whole is delayed by ``delay_ticks`` (the patient starts late and holds the
    first pose)."""
    q, qd = np.array(q, float), np.array(qd, float)
    n = len(q)
    if overshoot_rad > 0 and n > 1:
        ticks = sorted({0, *(int(k) for k in keyframe_ticks if 0 < k < n), n - 1})
        offsets = [np.zeros(q.shape[1])]
        for a, b in zip(ticks[:-1], ticks[1:]):
            delta = q[b] - q[a]
            offsets.append(np.where(np.abs(delta) > 1e-6, np.sign(delta) * overshoot_rad, 0.0))
        for (a, b), o_a, o_b in zip(zip(ticks[:-1], ticks[1:]), offsets[:-1], offsets[1:]):
            tau = (np.arange(a + 1, b + 1) - a) / (b - a)
            shape = (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5)[:, None]
            rate = ((30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4)
                    / ((b - a) * period_s))[:, None]
            q[a + 1:b + 1] += o_a + (o_b - o_a) * shape
            qd[a + 1:b + 1] += (o_b - o_a) * rate
    if q_bounds is not None and (np.clip(q, *q_bounds) != q).any():
        # stop at the own range, the corner rounded over 2 x 0.3 s (a smooth intent)
        width = max(1, round(0.3 / period_s))
        kernel = np.ones(width) / width
        clipped = np.clip(q, q_bounds[0], q_bounds[1])
        padded = np.concatenate((np.repeat(clipped[:1], width, axis=0), clipped,
                                 np.repeat(clipped[-1:], width, axis=0)))
        kernel = np.convolve(kernel, kernel)       # twice: a smooth velocity too
        smooth = np.column_stack([np.convolve(padded[:, j], kernel, mode="same")
                                  for j in range(q.shape[1])])[width:width + n]
        q = np.clip(smooth, q_bounds[0], q_bounds[1])
        qd = np.gradient(q, period_s, axis=0)
    if delay_ticks > 0:
        q = np.concatenate((np.repeat(q[:1], delay_ticks, axis=0), q))[:n]
        qd = np.concatenate((np.zeros((delay_ticks, q.shape[1])), qd))[:n]
    qdd = np.gradient(qd, period_s, axis=0)
    return np.ascontiguousarray(np.concatenate((q, qd, arm_model(q, qd, qdd)), axis=1))


_vec, _mat = types.float64[::1], types.float64[:, ::1]


@numba.njit(types.void(types.float64, _vec, _vec, _mat, _mat, _mat, _vec, _vec), cache=True)
def voluntary_torque(time, qpos, qvel, intent, joints, ring, state, applied):  # pragma: no cover
    """Add the patient's voluntary torque at driver ``time`` to ``applied`` (dof,), from the
    intent rows, the joint table (strength, kp, kd), the perception ``ring`` (delay steps,
    2 dof) and ``state`` (STATE_SIZE); the ring and the state advance by one step."""
    dof = qpos.shape[0]
    idx = int(state[0])
    i = int((time - state[1]) / state[2] + 0.5)
    if i < 0:
        i = 0
    n = intent.shape[0]
    if i > n - 1:
        i = n - 1
    capacity = state[3]
    if state[4] > 0.0:
        capacity *= math.exp(-state[5] / state[4])
    power = 0.0
    for j in range(dof):
        tau = (intent[i, 2 * dof + j] + joints[j, 1] * (intent[i, j] - ring[idx, j])
               + joints[j, 2] * (intent[i, dof + j] - ring[idx, dof + j])
               + joints[j, 3] * (intent[i, j] - qpos[j])
               + joints[j, 4] * (intent[i, dof + j] - qvel[j]))
        limit = joints[j, 0]
        if tau > limit:
            tau = limit
        elif tau < -limit:
            tau = -limit
        tau *= capacity
        applied[j] += tau
        p = tau * qvel[j]
        if p > 0.0:
            power += p
        ring[idx, j] = qpos[j]
        ring[idx, dof + j] = qvel[j]
    state[5] += power * state[6]
    state[0] = (idx + 1) % ring.shape[0]


class PatientIntent:
    """An active patient's intent and perception, bound to a twin: the arrays the compiled
    loop reads and advances. ``snapshot()``/``restore()`` for the block driver's rewind."""

    def __init__(self, patient: ActivePatient, joints: np.ndarray, rows: np.ndarray, *,
                 t0_s: float, period_s: float, timestep_s: float, q: np.ndarray,
                 qd: np.ndarray):
        steps = max(1, round(patient.reaction_delay_s / timestep_s))
        self.patient = patient
        self.joints = np.ascontiguousarray(joints, dtype=float)
        self.rows = np.ascontiguousarray(rows, dtype=float)
        self.ring = np.ascontiguousarray(np.tile(np.concatenate((q, qd)), (steps, 1)))
        self.state = np.array([0.0, t0_s, period_s, patient.capacity,
                               patient.fatigue_work_j or 0.0, 0.0, timestep_s])
        self.timestep_s = timestep_s

    def snapshot(self):
        return self.ring.copy(), self.state.copy()

    def restore(self, saved) -> None:
        self.ring[:], self.state[:] = saved
