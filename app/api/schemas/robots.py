"""Robots: models, forward and inverse kinematics, the static error analysis."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.api.schemas.common import FiniteFloat, Input

SegmentM = Annotated[float | None, Field(ge=0.05, le=0.8, allow_inf_nan=False,
                                         description="patient segment length [m]")]
Triple = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
MAX_ANALYSIS_SAMPLES = 20_000
MAX_MONTE_CARLO_WORK = 4_100_000      # draws x samples: about 2 s of perturbed FK


class JointOut(BaseModel):
    id: str
    min_deg: float = Field(description="device limit, anatomical degrees")
    max_deg: float
    anatomical_offset_deg: float
    anatomical_sign: int
    limits_source: str
    q_min_deg: float = Field(description="the same limit in robot joint coordinates")
    q_max_deg: float


class TwistRangeOut(BaseModel):
    min_deg: float = Field(description="the anatomical default, internal positive")
    max_deg: float
    limits_source: str


class RobotOut(BaseModel):
    id: str
    name: str
    dof: int
    side: str
    segments_m: dict[str, float]
    joints: list[JointOut]
    humerus_twist: TwistRangeOut = Field(description="the humerus twist (the upper arm's axial "
                                         "rotation from neutral): its default range, which a "
                                         "patient's ROM may narrow")


class RobotList(BaseModel):
    robots: list[RobotOut]


class Segments(Input):
    upper_arm_m: SegmentM = None
    forearm_m: SegmentM = None
    hand_m: SegmentM = None

    def lengths(self) -> dict[str, float]:
        """The segments given, as ``robot.with_segments`` takes them."""
        return {name[:-2]: getattr(self, name) for name in Segments.model_fields
                if getattr(self, name) is not None}


class FkIn(Segments):
    q_deg: list[FiniteFloat] = Field(min_length=1, max_length=7,
                                     description="q1..qn [deg], robot joint coordinates")

    model_config = {"json_schema_extra": {"examples": [{"q_deg": [-90, 45, 0, -90, -90, 90]}]}}


class FkOut(BaseModel):
    robot: str
    q_deg: list[float]
    T: list[list[float]] = Field(description="T_base_hand, 4x4 [m]")
    position_m: list[float]
    xyz_fixed_rad: list[float]
    anatomical_deg: list[float]
    outside_device_limits: list[str]


class IkIn(Segments):
    position_m: Triple = Field(description="hand position in the base frame [m]")
    xyz_fixed_rad: Triple = Field(description="hand orientation, X-Y-Z fixed angles [rad]")
    swivel_deg: FiniteFloat | None = Field(None, description="exo7: elbow swivel angle [deg]")

    model_config = {"json_schema_extra": {"examples": [
        {"position_m": [0.2, 0.45, -0.1], "xyz_fixed_rad": [0.3, 0.2, 1.2], "swivel_deg": 20}]}}


class IkSolution(BaseModel):
    q_deg: list[float]
    anatomical_deg: list[float]
    swivel_deg: float


class IkOut(BaseModel):
    robot: str
    solutions: list[IkSolution]


class ErrorAnalysisIn(Input):
    """As ``rehab errors``: one budget on every parameter, optionally per kind (``budget``)."""

    length_error_mm: FiniteFloat = Field(ge=0, le=100)
    angle_error_rad: FiniteFloat = Field(ge=0, le=1)
    mode: Literal["paper", "worst", "rss", "exact"] = "paper"
    samples: int = Field(2001, ge=1, le=MAX_ANALYSIS_SAMPLES,
                         description="samples of the paper's motion law")
    q_deg: list[Annotated[list[FiniteFloat], Field(min_length=1, max_length=7)]] | None = Field(
        None, max_length=MAX_ANALYSIS_SAMPLES, description="a custom motion (n, dof) [deg]")
    t_s: list[FiniteFloat] | None = Field(None, max_length=MAX_ANALYSIS_SAMPLES)
    budget: dict[Literal["theta_rad", "d_mm", "a_mm", "alpha_rad"],
                 FiniteFloat | Annotated[list[FiniteFloat], Field(max_length=7)]] | None = None
    monte_carlo_draws: int = Field(0, ge=0, le=5000)
    seed: int = Field(0, ge=0, le=2 ** 32 - 1)
    series: bool = False

    model_config = {"json_schema_extra": {"examples": [
        {"length_error_mm": 0.05, "angle_error_rad": 0.02, "mode": "worst"}]}}

    @model_validator(mode="after")
    def _bounded_work(self):
        n = len(self.q_deg) if self.q_deg is not None else self.samples
        if self.monte_carlo_draws * n > MAX_MONTE_CARLO_WORK:
            raise ValueError(f"monte_carlo_draws x samples at most {MAX_MONTE_CARLO_WORK}")
        return self


class ErrorAnalysisOut(BaseModel):
    """The ``rehab errors --json`` document (more keys than listed here)."""

    model_config = ConfigDict(extra="allow")

    robot: str
    mode: str
    samples: int
    max_abs: dict[str, float | None]
    by_parameter: list[dict]
