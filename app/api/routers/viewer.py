"""``GET /api/v1/viewer/scene``: where the dashboard's iframe finds the 3D view of a
prescription (preview) or a session (live, replay), with the ticket the viewer asks for.
``POST /viewer/postures`` opens a posture scene for the composer (the patient's arm on a robot)
and ``PUT /viewer/postures/{id}`` sends it each slider pose, checked against the patient's
current ROM within the device limits (422 naming the joint, else the view follows).

A plain router, always served: when the console runs without its 3D view (``start_viewer``
off, or the viewer failed to start) the route answers 503 with a body that says so, and the
dashboard shows that the 3D view is off. The viewer itself (``app.viewer``) is started by the
app's lifespan and found in ``app.state.viewer``; it imports nothing of the API.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request
from pydantic import BaseModel, Field

from app.api.context import Db
from app.api.responses import json_response
from app.api.schemas.common import MAX_ID, FiniteFloat, Id, Input, PathId, Text
from app.api.security import ClinicianWriter, Reader
from app.prescribing import rom_profile
from app.prescribing.postures import q_from_posture
from app.prescribing.robots import check_side, fitted_robot
from app.storage import patients as patient_store
from app.storage import prescriptions as prescription_store
from app.storage import sessions as session_store
from app.trajectory import RomProfile

VIEWER_OFF = "the 3D view is off on this console (it was started without it)"
router = APIRouter(prefix="/viewer", tags=["viewer"])


class ViewerSceneOut(BaseModel):
    mode: Literal["preview", "live", "replay", "posture"]
    id: int
    port: int = Field(description="the viewer's port on the console's host")
    path: str = Field(description="the websocket path to give the viewer: "
                                  "http://HOST:PORT/?websocket=ws://HOST:PORT{path}")


@router.get("/scene", response_model=ViewerSceneOut,
            summary="The 3D view of a prescription (preview) or a session (live, replay)",
            responses={503: {"description": "the console runs without its 3D view"}})
async def viewer_scene(request: Request, db: Db, principal: Reader,
                       mode: Annotated[Literal["preview", "live", "replay"], Query()],
                       id: Annotated[int, Query(ge=1, le=MAX_ID, description=(
                           "prescription id for preview, session id otherwise"))]):
    if mode == "preview":
        prescription_store.require_prescription(db, id)
    else:
        session_store.require_session(db, id)
    viewer = _viewer(request)
    return json_response({"mode": mode, "id": id, "port": viewer.port,
                          "path": viewer.scene_path(mode, id)})


PostureDeg = dict[Text(40), FiniteFloat]
_POSTURE_DEG = Field(description="anatomical degrees per joint id (left out: neutral, 0°)")


class PostureOpen(Input):
    patient_id: Id
    robot: Text(40)
    posture_deg: PostureDeg = _POSTURE_DEG


class PostureIn(Input):
    posture_deg: PostureDeg = _POSTURE_DEG


class PostureOut(ViewerSceneOut):
    patient_id: int
    robot: str
    anatomical_deg: dict[str, float]


@router.post("/postures", status_code=201, response_model=PostureOut,
             summary="Open the composer's 3D view: the patient's arm in a posture",
             responses={422: {"description": "a joint beyond the patient's ROM or the device "
                                             "limits (names it), or an unknown joint"},
                        503: {"description": "the console runs without its 3D view"}})
async def open_posture(request: Request, db: Db, principal: ClinicianWriter, body: PostureOpen):
    patient = patient_store.require_patient(db, body.patient_id)
    robot = fitted_robot(body.robot, patient_store.segments_m(patient))
    check_side(robot, patient)
    q = _checked(db, body.patient_id, robot, body.posture_deg)
    viewer = _viewer(request)
    scene_id = viewer.open_posture(body.patient_id, robot.id, q)
    return json_response(_posture_document(viewer, scene_id, body.patient_id, robot, q), 201)


@router.put("/postures/{scene_id}", response_model=PostureOut,
            summary="The composer's new slider pose: the 3D view follows it",
            responses={404: {"description": "no such posture scene (open one)"},
                       422: {"description": "a joint beyond the patient's ROM or the device "
                                            "limits (names it), or an unknown joint"},
                       503: {"description": "the console runs without its 3D view"}})
async def show_posture(request: Request, db: Db, principal: ClinicianWriter,
                       scene_id: PathId("posture scene"), body: PostureIn):
    viewer = _viewer(request)
    target = viewer.posture_target(scene_id)
    patient = patient_store.require_patient(db, target.patient_id)
    robot = fitted_robot(target.robot_id, patient_store.segments_m(patient))
    q = _checked(db, target.patient_id, robot, body.posture_deg)
    viewer.show_posture(scene_id, q)
    return json_response(_posture_document(viewer, scene_id, target.patient_id, robot, q))


def _viewer(request: Request):
    viewer = request.app.state.viewer
    if viewer is None:
        raise HTTPException(503, VIEWER_OFF)
    return viewer


def _checked(db, pid: int, robot, posture_deg: dict[str, float]) -> np.ndarray:
    """q (dof,) [rad] of the posture, within the patient's current ROM on ``robot`` (the
    device limits where none is set)."""
    rom_row = patient_store.current_rom(db, pid, robot.id)
    rom = RomProfile.for_robot(robot) if rom_row is None else rom_profile(robot, rom_row)
    return q_from_posture(robot, rom, posture_deg)


def _posture_document(viewer, scene_id: int, pid: int, robot, q: np.ndarray) -> dict:
    angles = np.degrees(robot.anatomical_from_q(q))
    return {"mode": "posture", "id": scene_id, "port": viewer.port,
            "path": viewer.scene_path("posture", scene_id), "patient_id": pid,
            "robot": robot.id,
            "anatomical_deg": {j: round(float(a), 6) for j, a in zip(robot.joint_names, angles)}}
