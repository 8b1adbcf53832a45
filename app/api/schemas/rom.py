"""A patient's ROM profile on one robot: joint ranges (anatomical degrees) and speed caps."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field

from app.api.schemas.common import FiniteFloat, Input, Text

# Floors of our choosing: below 1 deg/s (or 1 deg/s²) an exercise would take hours; the
# ceilings are the planner's (RomProfile).
MIN_VELOCITY_DEG_S = 1.0
MIN_ACCELERATION_DEG_S2 = 1.0


class JointRange(Input):
    min_deg: FiniteFloat = Field(description="anatomical degrees, within the device limits")
    max_deg: FiniteFloat


class RomIn(Input):
    """Joints left out keep the device's range; every PUT makes a new version."""

    robot: Text(40) = Field(description="robot id")
    kind: Literal["passive", "active"] = Field("passive", description=(
        "passive: moved by the clinician, the range that bounds every motion (the default); "
        "active: the patient's own range, kept beside it"))
    joints: Annotated[dict[Text(40), JointRange], Field(max_length=7)] = {}
    max_velocity_deg_s: FiniteFloat = Field(20.0, ge=MIN_VELOCITY_DEG_S, le=180.0)
    max_acceleration_deg_s2: FiniteFloat = Field(40.0, ge=MIN_ACCELERATION_DEG_S2, le=1000.0)
    humerus_twist: JointRange | None = Field(None, description=(
        "the humerus twist range, internal positive (app/kinematics/twist.py): the upper arm's "
        "axial rotation from the anatomical neutral; it narrows the anatomical default, "
        "external 90 deg, internal 70 deg (min_deg -90, max_deg 70)"))

    model_config = {"json_schema_extra": {"examples": [
        {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 10, "max_deg": 95},
                                     "shoulder_flexion": {"min_deg": 0, "max_deg": 95}},
         "max_velocity_deg_s": 15, "max_acceleration_deg_s2": 30}]}}


class RangeOut(BaseModel):
    min_deg: float
    max_deg: float


class RomOut(BaseModel):
    id: int
    patient_id: int
    robot: str
    kind: str = Field(description="passive (bounds motion) or active (the patient's own)")
    version: int
    joints: dict[str, RangeOut] = Field(description="every joint: the patient's range, or the "
                                                     "device's where none was given")
    given_joints: list[str] = Field(description="the joints the clinician set")
    max_velocity_deg_s: float
    max_acceleration_deg_s2: float
    humerus_twist: RangeOut = Field(description="the humerus twist range in force (internal "
                                                "positive): the clinician's, else the default")
    given_humerus_twist: bool = Field(description="whether the clinician set the twist range")
    created_by: str
    created_at: str


class RomHistory(BaseModel):
    versions: list[RomOut] = Field(description="newest first")


class RomProposalIn(Input):
    """A ROM assessment's result to propose: the ranges reached per joint (anatomical
    degrees; joints left out are not assessed), or a session whose motion-phase samples are
    the assessment."""

    robot: Text(40) = Field(description="robot id")
    kind: Literal["passive", "active"] = Field(description="who moved the arm: the clinician "
                                               "(passive) or the patient (active)")
    reached: Annotated[dict[Text(40), JointRange], Field(max_length=7)] | None = None
    session_id: int | None = Field(None, ge=1, description="a session of this patient on "
                                   "this robot (instead of reached)")


class RomProposalOut(BaseModel):
    id: int
    patient_id: int
    robot: str
    kind: str
    source: str = Field(description="reached (posted ranges) or session")
    session_id: int | None
    rom: dict = Field(description="the PUT /rom document the confirmation saves")
    joints: dict = Field(description="per joint: reached_min_deg, reached_max_deg, assessed, "
                                     "at_wall (the bound within 1 deg of the range it ran in)")
    status: str = Field(description="proposed, or confirmed")
    rom_version_id: int | None
    created_by: str
    created_at: str
    confirmed_by: str | None
    confirmed_at: str | None
