"""Patients: create, update (partial), read, list."""

from __future__ import annotations

import datetime
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, Field

from app.api.schemas.common import Input, Name, Text

Side = Literal["left", "right"]
Sex = Literal["female", "male", "other", "unknown"]
Mrn = Text(64)


def _past(value: datetime.date | None) -> datetime.date | None:
    if value is not None and not datetime.date(1900, 1, 1) <= value <= datetime.date.today():
        raise ValueError("a birth date from 1900-01-01 to today")
    return value


BirthDate = Annotated[datetime.date | None, AfterValidator(_past)]
HeightM = Annotated[float | None, Field(gt=0.3, le=2.8, allow_inf_nan=False)]
MassKg = Annotated[float | None, Field(gt=1.0, le=500.0, allow_inf_nan=False)]
SegmentM = Annotated[float | None, Field(ge=0.05, le=0.8, allow_inf_nan=False)]

EXAMPLE = {"mrn": "MRN-000123", "name": "Ada Example", "side": "right", "sex": "female",
           "birth_date": "1961-04-12", "height_m": 1.68, "mass_kg": 64.0,
           "upper_arm_m": 0.29, "forearm_m": 0.24, "hand_m": 0.08}


class _PatientDetails(Input):
    """The optional part of a record: birth date, height, mass, segment lengths [m] (they fit
    the robots to the patient's arm)."""

    sex: Sex | None = Field(None, description="as recorded (FHIR Patient.gender); null: not "
                                              "recorded")
    birth_date: BirthDate = None
    height_m: HeightM = None
    mass_kg: MassKg = None
    upper_arm_m: SegmentM = None
    forearm_m: SegmentM = None
    hand_m: SegmentM = None


class PatientCreate(_PatientDetails):
    """A new patient."""

    mrn: Mrn = Field(description="medical record number, unique")
    name: Name
    side: Side = Field(description="the treated arm")

    model_config = {"json_schema_extra": {"examples": [EXAMPLE]}}


class PatientUpdate(_PatientDetails):
    """The fields to change; an optional field set to null is cleared."""

    mrn: Mrn | None = None
    name: Name | None = None
    side: Side | None = None

    model_config = {"json_schema_extra": {"examples": [{"mass_kg": 66.5, "forearm_m": 0.25}]}}


class PatientOut(BaseModel):
    id: int
    mrn: str
    name: str
    side: Side
    sex: Sex | None
    birth_date: str | None
    height_m: float | None
    mass_kg: float | None
    upper_arm_m: float | None
    forearm_m: float | None
    hand_m: float | None
    created_at: str
    updated_at: str
    revision: int = Field(description="counts the saves of this record; the ETag is "
                          "W/\"<revision>\": send it as If-Match on PATCH")

    model_config = {"json_schema_extra": {"examples": [
        {"id": 1, **EXAMPLE, "created_at": "2026-11-01T09:00:00.000000+00:00",
         "updated_at": "2026-11-01T09:00:00.000000+00:00", "revision": 1}]}}


class PatientList(BaseModel):
    patients: list[PatientOut]
    total: int = Field(description="patients matching the search, all pages")
    limit: int
    offset: int


class SessionSummary(BaseModel):
    """A session in a patient's history (``GET /sessions/{sid}`` adds samples and events)."""

    id: int
    prescription_id: int
    patient_id: int
    driver: str
    realtime: bool
    status: Literal["pending", "running", "completed", "stopped", "aborted", "interrupted"]
    stop_reason: str | None
    started_at: str | None
    ended_at: str | None
    metrics: dict | None
    created_by: str
    created_at: str
    station: str | None = Field(description="the station that runs the session (only it "
                                "controls its motion); null: recorded before stations")


class SessionHistory(BaseModel):
    sessions: list[SessionSummary]
