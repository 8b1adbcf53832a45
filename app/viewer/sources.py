"""What a view shows, read from the console's database (read only): a prescription's planned
motion (preview), a session's recording (replay), a session's context (live), a patient's arm
in the composer's posture (posture)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlite_utils import Database

from app.kinematics import Robot

from app.prescribing import plan_from_record
from app.prescribing.robots import fitted_robot
from app.storage import patients as patient_store
from app.storage import prescriptions as prescription_store
from app.storage import samples as sample_store
from app.storage import sessions as session_store
from app.trajectory import Samples

from app.viewer.postures import PostureTarget

PREVIEW_RATE_HZ = 30.0
MODES = ("preview", "live", "replay", "posture")


@dataclass(frozen=True)
class SceneData:
    """One view's content. t_s (n,) [s]; q, q_cmd (n, dof) [rad] (q_cmd None: no ghost);
    q_path (m, dof) the prescribed trajectory, whose hand path is drawn; rom_deg the patient's
    ranges (anatomical deg) the motion was planned within."""

    mode: str
    item_id: int
    robot: Robot
    title: str
    rom_deg: dict[str, Any]
    q_path: NDArray[np.float64]
    t_s: NDArray[np.float64]
    q: NDArray[np.float64]
    q_cmd: NDArray[np.float64] | None
    session_id: int | None = None
    status: str | None = None
    stop_reason: str | None = None


def load_scene(db: Database, mode: str, item_id: int, *,
               posture: PostureTarget | None = None) -> SceneData:
    """The content of a ``preview`` (item: prescription id), ``live`` or ``replay`` (item:
    session id) or ``posture`` view (item: the posture scene, ``posture`` its target); raises
    ``NotFound`` for an unknown id."""
    if mode == "preview":
        return _preview(db, item_id)
    if mode == "posture":
        if posture is None:
            raise LookupError(f"posture scene {item_id} is not open")
        return _posture(db, item_id, posture)
    session = session_store.require_session(db, item_id)
    prescription = prescription_store.require_prescription(db, session["prescription_id"])
    plan = _planned(prescription)
    robot = fitted_robot(prescription["robot"], prescription["segments_m"])
    common = dict(mode=mode, item_id=item_id, robot=robot, rom_deg=prescription["rom"]["joints"],
                  q_path=plan.q, session_id=item_id, status=session["status"],
                  stop_reason=session["stop_reason"],
                  title=f"{_exercise(prescription)} · session {item_id}")
    if mode == "live":
        return SceneData(t_s=plan.t_s[:1], q=plan.q[:1], q_cmd=plan.q[:1], **common)
    if mode == "replay":
        t_s, q, q_cmd = _recording(db, item_id, robot.dof)
        if not len(t_s):
            t_s, q, q_cmd = plan.t_s[:1], plan.q[:1], plan.q[:1]
        return SceneData(t_s=t_s, q=q, q_cmd=q_cmd, **common)
    raise ValueError(f"unknown view mode {mode!r}; one of {', '.join(MODES)}")


def _preview(db: Database, prescription_id: int) -> SceneData:
    prescription = prescription_store.require_prescription(db, prescription_id)
    plan = _planned(prescription)
    robot = fitted_robot(prescription["robot"], prescription["segments_m"])
    return SceneData(mode="preview", item_id=prescription_id, robot=robot,
                     title=f"{_exercise(prescription)} · prescription {prescription_id}",
                     rom_deg=prescription["rom"]["joints"], q_path=plan.q, t_s=plan.t_s,
                     q=plan.q, q_cmd=None)


def _posture(db: Database, scene_id: int, target: PostureTarget) -> SceneData:
    """The patient's arm, fitted to their segments, in the composer's pose, with their current
    range on the robot (the device's where none is set)."""
    patient = patient_store.require_patient(db, target.patient_id)
    robot = fitted_robot(target.robot_id, patient_store.segments_m(patient))
    rom = patient_store.current_rom(db, target.patient_id, target.robot_id)
    q = target.q[None, :]
    return SceneData(mode="posture", item_id=scene_id, robot=robot,
                     title=f"composing for patient {target.patient_id} on {robot.id}",
                     rom_deg=rom["joints"] if rom else {}, q_path=q, t_s=np.zeros(1), q=q,
                     q_cmd=None)


def _planned(prescription: dict[str, Any]) -> Samples:
    """The stored plan re-made (against its own ROM snapshot) and sampled for drawing."""
    return plan_from_record(prescription).sample(PREVIEW_RATE_HZ)


def _recording(db: Database, session_id: int, dof: int
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """t_s (n,), q and q_cmd (n, dof) [rad] as stored (a non-finite value is NaN)."""
    block = sample_store.read_samples(db, session_id, dof)
    return block.t_s, block.values["q"], block.values["q_cmd"]


def _exercise(prescription: dict[str, Any]) -> str:
    exercise: str = prescription["exercise"]
    return exercise.replace("_", " ")
