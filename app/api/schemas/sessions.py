"""Request and response models of the session routes."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field

from app.api.schemas.common import Input, Text
from app.api.schemas.patients import SessionSummary
from app.safety.interaction import INTERACTION_CEILING_NM

# Bounds are checked per joint (app.safety.interaction), so the refusal names the joint.
Threshold = Annotated[float, Field(allow_inf_nan=False)]


class SessionStart(Input):
    """How to run a prescription. The twin dry run in fast mode always comes first."""

    driver: Literal["twin", "canopen"] = "twin"
    realtime: bool = Field(True, description="pace the twin to the wall clock (live sessions)")
    patient_model: Literal["relaxed", "spastic", "stiff", "active"] | None = Field(
        None, description="the twin's arm (twin driver and the dry run); active: the simulated "
        "patient who moves the arm himself (twin only). Default: active in an interaction "
        "mode on the twin, else relaxed")
    patient_capacity: float | None = Field(
        None, allow_inf_nan=False, description="active patient: capacity 0..1 of a healthy "
        "adult's effort (default 1)")
    patient_overshoot_deg: float | None = Field(
        None, allow_inf_nan=False, description="active patient: aim this far past every "
        "keyframe [deg] (tests the ROM walls; default 0)")
    interaction_max_nm: Threshold | dict[Text(40), Threshold] | None = Field(
        None, description="spasm protection: the largest resistance (interaction torque minus "
        "the arm's weight) [N·m], one number for every joint or per joint id over the "
        "defaults; each at most its joint's ceiling (" + ", ".join(
            f"{j} {c:g}" for j, c in INTERACTION_CEILING_NM.items()) + "); default per joint")

    model_config = {"json_schema_extra": {"examples": [{"driver": "twin", "realtime": True}]}}


class StopRequest(Input):
    reason: Text(500) | None = None


class SafetyEventOut(BaseModel):
    id: int
    t_s: float | None
    kind: str
    joint: str | None
    value: float | None
    limit_value: float | None
    message: str


class SessionOut(SessionSummary):
    """A session with its dry run, sample count and safety events."""

    dry_run: dict | None
    samples: int
    events: list[SafetyEventOut]


class DriveReferenceOut(BaseModel):
    robot: str
    joint: str
    node_id: int
    referenced: bool
    method: str | None = Field(None, description="confirmed_pose or homing")
    homing_method: int | None = Field(None, description="the CiA 402 homing method (homing)")
    zero_offset_counts: int | None = None
    by_whom: str | None = None
    at: str = Field(description="when referenced, or when found unreferenced (ISO 8601)")
    reason: str | None = Field(None, description="why it is not referenced")


class ControllerOut(BaseModel):
    alive: bool
    active_session: int | None
    stopped_by: str | None = Field(None, description="the stop that latched (supervisor, "
                                   "e-stop, controller death), if any: resume explicitly")
    down: str | None = Field(None, description="why no controller process is up (it died, "
                             "is starting again, or the console runs without one); stops "
                             "answer 503 meanwhile")
    restarts: int = Field(0, description="controller processes started after one died")
    heartbeat_gap_max_ms: float | None = Field(None, description="the longest the console's "
                                               "heartbeat to the controller went unbeaten since "
                                               "the last session was started")
    resumed: bool | None = None
    reason: str | None = None
    station: str | None = Field(None, description="this console's station")
    drive_references: list[DriveReferenceOut] | None = Field(None, description=(
        "the station's incremental axes, each its newest stored state: referenced or not, how "
        "and when (GET /controller only)"))
