"""``/robots``: the models, FK, IK and the static error analysis (read-only computations)."""

from __future__ import annotations

import json
import math
from typing import Annotated

from fastapi import APIRouter, Path

from app.accuracy.report import error_analysis_report
from app.api.context import in_thread
from app.api.responses import JsonBytes, json_response
from app.api.schemas.robots import (ErrorAnalysisIn, ErrorAnalysisOut, FkIn, FkOut, IkIn, IkOut,
                                    RobotList, RobotOut)
from app.api.security import Reader
from app.kinematics import known_robots
from app.kinematics.documents import fk_document, ik_document, robot_document
from app.prescribing.robots import fitted_robot, robot_by_id

router = APIRouter(prefix="/robots", tags=["robots"])
RobotId = Annotated[str, Path(min_length=1, max_length=40, description="robot id, e.g. exo6")]


@router.get("", response_model=RobotList, summary="The robot models")
async def list_robots(principal: Reader):
    return json_response({"robots": [robot_document(robot_by_id(r)) for r in known_robots()]})


@router.get("/{robot}", response_model=RobotOut, summary="One robot: device limits, segments")
async def get_robot(robot: RobotId, principal: Reader):
    return json_response(robot_document(robot_by_id(robot)))


@router.post("/{robot}/fk", response_model=FkOut, summary="Forward kinematics")
async def forward_kinematics(robot: RobotId, body: FkIn, principal: Reader):
    return json_response(fk_document(fitted_robot(robot, body.lengths()), body.q_deg))


@router.post("/{robot}/ik", response_model=IkOut,
             summary="Closed-form inverse kinematics: every solution within the device limits")
async def inverse_kinematics(robot: RobotId, body: IkIn, principal: Reader):
    fitted = fitted_robot(robot, body.lengths())
    return json_response(await in_thread(ik_document, fitted, body.position_m,
                                         body.xyz_fixed_rad, body.swivel_deg))


@router.post("/{robot}/error-analysis", response_model=ErrorAnalysisOut,
             summary="Static error analysis of the mechanism (as `rehab errors --json`)")
async def error_analysis(robot: RobotId, body: ErrorAnalysisIn, principal: Reader):
    robot_by_id(robot)
    return JsonBytes(await in_thread(_error_analysis_json, robot, body.model_dump(
        exclude_none=True)))


def _error_analysis_json(robot: str, body: dict) -> bytes:
    return json.dumps(_finite(error_analysis_report(robot, **body)), allow_nan=False,
                      separators=(",", ":")).encode()


def _finite(value):
    """Strict JSON: an undefined number (NaN, e.g. a share of a zero budget) becomes null."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value
