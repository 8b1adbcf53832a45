"""What crosses into the controller process: picklable descriptions of drivers and runs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.control.motion_source import first_set_point
from app.motion.drivers import Driver
from app.prescribing.robots import fitted_robot


@dataclass(frozen=True)
class DriverSpec:
    """How to build a driver in the process that will own it.

    kind 'twin' (MuJoCo twin; ``realtime`` paced to the wall clock) or 'canopen';
    ``segments_m`` fit the robot to the patient; ``patient_model`` and ``body_mass_kg`` set up
    the twin's arm; ``can`` holds the CANopen interface and channel; ``references`` the
    station's stored drive references for this robot (``app.storage.drive_references`` rows),
    reused where the drives prove them valid (not compared: a new one does not rebuild a
    driver that runs).
    """

    kind: str
    robot_id: str
    segments_m: dict = field(default_factory=dict)
    patient_model: str = "relaxed"
    body_mass_kg: float = 75.0
    realtime: bool = True
    control_period_s: float = 0.001
    can: dict = field(default_factory=dict)
    references: tuple = field(default=(), compare=False)

    def robot(self):
        """The robot fitted to ``segments_m``, its model file read once per process."""
        return fitted_robot(self.robot_id, self.segments_m)

    def build(self, q0: np.ndarray | None = None) -> Driver:
        """The driver, enabled and holding its start pose ``q0`` (rad) when given."""
        robot = self.robot()
        if self.kind == "twin":
            from app.twin import TwinDriver
            return TwinDriver(robot, patient=self.patient_model, body_mass_kg=self.body_mass_kg,
                              realtime=self.realtime, period_s=self.control_period_s, q0=q0)
        if self.kind == "canopen":
            from app.drives import canopen_driver_from_settings
            return canopen_driver_from_settings(robot, q0=q0, stored_references=self.references,
                                                **self.can)
        raise ValueError(f"unknown driver kind {self.kind!r}; one of twin, canopen")

    def arm_weight(self):
        """The weight of the patient's arm on the fitted robot's joints, for the supervisor's
        resistance check (:class:`app.twin.arm.ArmWeight`)."""
        from app.twin import ArmWeight
        return ArmWeight(self.robot(), body_mass_kg=self.body_mass_kg)


@dataclass(frozen=True)
class InteractionRun:
    """A session's interaction for the controller process: ``settings`` (an
    :class:`app.interaction.ModeSettings`), the twin's simulated ``patient`` (an
    :class:`app.twin.active_patient.ActivePatient`, None: the arm's tone alone), and the
    plan's ``keyframe_ticks`` and ``repetition_ticks`` at the control period (the controller
    process has the trajectory, not the plan)."""

    settings: object
    patient: object | None
    keyframe_ticks: tuple[int, ...]
    repetition_ticks: tuple[int, ...]

    @property
    def mode(self) -> str:
        return self.settings.mode


@dataclass(frozen=True)
class RunRequest:
    """One session's motion for the controller process.

    motion: the set-points at the control period, a :class:`PlannedMotion` (the checked
    trajectory's segments, sampled by each process as its loop reaches them: kilobytes however
    long the session) or a ``Motion`` of arrays (n, dof) [rad, rad/s, rad/s²]; limits: the
    SafetyLimits to enforce; dry_run: the twin spec for the fast-mode rehearsal that runs ahead
    of the real run (None: no rehearsal); record_every: control ticks per recorded sample;
    back_off: the prescription's spasm back-off (``app.control.braking.BackOff``; None: off).
    interaction: the mode and the twin's active patient (None: passive, the arm's tone alone).
    """

    session_id: int
    motion: object
    limits: object
    driver: DriverSpec
    dry_run: DriverSpec | None
    record_every: int = 10
    back_off: object = None
    interaction: InteractionRun | None = None

    @property
    def q0(self) -> np.ndarray:
        """Where the motion starts (dof,) [rad]."""
        return first_set_point(self.motion)
