"""Prescriptions: an exercise planned within the patient's current ROM."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from app.api.schemas.common import FiniteFloat, Id, Input, Text


class InteractionIn(Input):
    """The interaction mode and its parameters (README *Interactive therapy*); parameters left
    out take their defaults."""

    mode: Literal["passive", "transparent", "assist", "resist"] = "passive"
    assist_max: FiniteFloat | None = None
    assist_initial: FiniteFloat | None = None
    forgetting_factor: FiniteFloat | None = None
    learning_gain_per_deg: FiniteFloat | None = None
    wait_max_s: FiniteFloat | None = None
    wait_band_deg: FiniteFloat | None = None
    resist_damping_nm_s_rad: FiniteFloat | None = None
    resist_stiffness_nm_rad: FiniteFloat | None = None
    weight_support: FiniteFloat | None = None
    wall_ramp_deg: FiniteFloat | None = None
    power_max_w: FiniteFloat | None = None


class BackOffIn(Input):
    """The spasm back-off: after a resistance stop has come to rest, a short move back, away from
    the resisted direction, inside the ROM (README *Safety supervisor and controller*)."""

    distance_deg: FiniteFloat = Field(description="how far the joint that moved most goes back "
                                                  "(> 0, <= 20)")
    speed_fraction: FiniteFloat = Field(0.25, description="its peak speed, as a fraction of the "
                                                          "velocity cap (> 0, <= 1)")


class PrescriptionCreate(Input):
    """Template parameters left out take the template's defaults (``GET /exercises``)."""

    robot: Text(40)
    exercise: Text(60) | Id = Field(description="a template id (GET /exercises) or a custom "
                                     "exercise of the patient: custom-<id>, or the id itself")
    repetitions: int | None = Field(None, ge=1, le=200)
    duration_s: FiniteFloat | None = Field(None, gt=0, le=600,
                                           description="moving time of one repetition")
    hold_s: FiniteFloat | None = Field(None, ge=0, le=60)
    fraction: FiniteFloat | None = Field(None, gt=0, le=1,
                                         description="single-joint exercises: part of the range")
    fit_fraction: FiniteFloat | None = Field(None, gt=0, le=1, description=(
        "fit the keyframes into this central part of the patient's range (reported)"))
    warm_up_cycles: int = Field(0, ge=0, le=10)
    warm_up_start_deg: FiniteFloat = Field(10.0, ge=0, le=45)
    notes: Text(2000) | None = None
    interaction: InteractionIn | None = Field(None, description="the interaction mode "
                                              "(default passive) and its parameters")
    back_off: BackOffIn | None = Field(None, description="the spasm back-off after a "
                                       "resistance stop (default: none, the arm holds)")

    model_config = {"json_schema_extra": {"examples": [
        {"robot": "exo6", "exercise": "elbow_lift", "repetitions": 3, "duration_s": 20}]}}


class KeyframeOut(BaseModel):
    name: str
    cycle: int
    t_s: float
    q_deg: list[float]
    source: str


class PrescriptionOut(BaseModel):
    id: int
    patient_id: int
    robot: str
    exercise: str
    exercise_name: str = Field(description="what a person reads: the template's or the custom "
                                           "exercise's name")
    repetitions: int
    duration_s: float = Field(description="moving time of one repetition, as asked")
    parameters: dict[str, float]
    planned_duration_s: float = Field(description="the whole planned motion")
    rom_profile_id: int
    rom_version: int
    rom: dict = Field(description="snapshot of the ROM version planned within")
    segments_m: dict[str, float]
    keyframes: list[KeyframeOut]
    adjustments: list[str]
    notes: str | None
    interaction: dict = Field(description="the interaction mode and its parameters")
    back_off: dict | None = Field(description="the spasm back-off (distance_deg, "
                                  "speed_fraction); null: none")
    created_by: str
    created_at: str


class PrescriptionSummary(BaseModel):
    id: int
    patient_id: int
    robot: str
    exercise: str
    exercise_name: str = Field(description="what a person reads: the template's or the custom "
                                           "exercise's name")
    parameters: dict[str, float]
    rom_profile_id: int
    notes: str | None
    interaction: dict | None = None
    back_off: dict | None = None
    created_by: str
    created_at: str


class PrescriptionList(BaseModel):
    prescriptions: list[PrescriptionSummary]


class TrajectoryOut(BaseModel):
    """The ``rehab plan --json`` document (more keys than listed here)."""

    model_config = {"extra": "allow"}

    prescription_id: int
    robot: str
    exercise: str
    rate_hz: float
    duration_s: float
    t_s: list[float]
    q_deg: list[list[float]]
    qd_deg_s: list[list[float]]
    qdd_deg_s2: list[list[float]]
    anatomical_deg: list[list[float]]
