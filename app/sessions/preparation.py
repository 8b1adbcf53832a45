"""One way to prepare a run of a stored prescription: what a session start hands the controller.

:func:`prepare_run` is the whole of it, used by ``POST /prescriptions/{id}/sessions`` and by
``rehab simulate --db FILE --prescription ID`` (and so by anything that drives either, the
benchmarks among them): the prescription and its patient read, the robot fitted to the patient
once (its model file read once per console, :func:`app.prescribing.robots.robot_by_id`), the
treated side checked, the stored plan re-made and validated against the patient's CURRENT ROM
at the stored rate and at the control rate (from the segments' exact extremes, so 30 minutes
cost what 20 s do), the ROM profile built once, the safety limits converted once (the device's
stops, the resistance ceilings, the console's heartbeat), the interaction mode and the twin's
patient, the body mass and its source, the spasm back-off. Every refusal names its field.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.control.braking import BackOff
from app.control.motion_source import PlannedMotion
from app.exceptions import InvalidInput
from app.kinematics import Robot
from app.prescribing import plan_from_record
from app.prescribing.plans import rom_profile
from app.prescribing.robots import check_side, fitted_robot, patient_body_mass
from app.safety import SafetyLimits, limits_for
from app.sessions.interaction_start import mode_of, session_interaction
from app.sessions.runs import DriverSpec, InteractionRun, RunRequest
from app.storage import drive_references as reference_store
from app.storage import patients as patient_store
from app.storage import prescriptions as prescription_store
from app.trajectory import RomProfile


@dataclass(frozen=True)
class RunOptions:
    """How to run it (``POST …/sessions``'s body): the driver, real-time pacing, the twin's arm
    (``patient_model``; the active patient's capacity and overshoot) and the resistance
    thresholds (``interaction_max_nm``: one number, per joint id, or None for the defaults)."""

    driver: str = "twin"
    realtime: bool = True
    patient_model: str | None = None
    patient_capacity: float | None = None
    patient_overshoot_deg: float | None = None
    interaction_max_nm: object = None


@dataclass(frozen=True)
class Console:
    """What of the console a run depends on: its control and record rates [Hz], the heartbeat
    timeout [s], the driver it was started with and its CAN interface and channel, its station
    (whose stored drive references a CANopen run starts from)."""

    control_rate_hz: float = 1000.0
    record_rate_hz: float = 100.0
    heartbeat_timeout_s: float = 1.0
    driver: str = "twin"
    can_interface: str = "virtual"
    can_channel: str = "rehab"
    station: str | None = None

    @classmethod
    def of(cls, settings) -> Console:
        """From the API's settings (any object with these attributes)."""
        return cls(**{name: getattr(settings, name) for name in cls.__dataclass_fields__})


@dataclass(frozen=True)
class PreparedRun:
    """A prescription made ready to run; :meth:`request` is what crosses to the controller
    once the session has its id."""

    prescription: dict
    patient: dict
    robot: Robot
    rom: RomProfile
    plan: object                       # app.trajectory.ExercisePlan
    limits: SafetyLimits
    interaction: InteractionRun | None
    driver: DriverSpec
    dry_run: DriverSpec
    arm: dict                          # body_mass_kg and body_mass_source
    record_every: int

    @property
    def mode(self) -> str:
        return mode_of(self.interaction)

    @property
    def back_off(self) -> BackOff | None:
        stored = self.prescription.get("back_off")    # None: the arm holds after a spasm
        return None if stored is None else BackOff(**stored)

    def session_metrics(self) -> dict:
        """What the session row starts with: the arm's sizing, the back-off, the mode."""
        return {"arm": self.arm, "back_off": self.prescription.get("back_off"),
                "mode": self.mode}

    def request(self, session_id: int) -> RunRequest:
        motion = PlannedMotion(self.plan.trajectory, self.driver.control_period_s)
        return RunRequest(session_id=session_id, motion=motion, limits=self.limits,
                          driver=self.driver, dry_run=self.dry_run,
                          record_every=self.record_every, back_off=self.back_off,
                          interaction=self.interaction)


def prepare_run(db, prescription_id: int, options: RunOptions, console: Console) -> PreparedRun:
    """The stored prescription ``prescription_id`` made ready to run with ``options`` on
    ``console``; raises the refusal (422 naming the field, 404 for an unknown id) otherwise.
    Blocking (the plan's validation): call it from a worker thread on a server."""
    if options.driver == "canopen" and console.driver != "canopen":
        raise InvalidInput("driver", options.driver, "twin (this console was started without "
                           "`rehab serve --driver canopen`)")
    prescription = prescription_store.require_prescription(db, prescription_id)
    patient = patient_store.require_patient(db, prescription["patient_id"])
    robot = fitted_robot(prescription["robot"], prescription["segments_m"])
    check_side(robot, patient)
    rom_row = patient_store.current_rom(db, patient["id"], prescription["robot"])
    rom = rom_profile(robot, rom_row or prescription["rom"])
    # O(segments): validated by the segments' exact extremes at the stored rate and the
    # control rate; the controller samples the trajectory as its loops reach it.
    plan = plan_from_record(prescription, robot=robot, rom=rom, by_extremes=True)
    plan.validated.check_rate(console.control_rate_hz)
    limits = limits_for(robot, rom, interaction_max_nm=options.interaction_max_nm,
                        heartbeat_timeout_s=console.heartbeat_timeout_s)
    period_s = 1.0 / console.control_rate_hz
    interaction, tone = session_interaction(
        prescription.get("interaction"), driver=options.driver,
        patient_model=options.patient_model, patient_capacity=options.patient_capacity,
        patient_overshoot_deg=options.patient_overshoot_deg, plan=plan, period_s=period_s,
        limits=limits, joint_names=robot.joint_names)
    mass, mass_source = patient_body_mass(patient)
    twin = dict(robot_id=robot.id, segments_m=dict(robot.model.segments_m),
                patient_model=tone, body_mass_kg=mass, control_period_s=period_s)
    stored = (tuple(reference_store.current_references(db, station=console.station,
                                                       robot=robot.id))
              if options.driver == "canopen" else ())
    driver = DriverSpec(kind=options.driver, realtime=options.realtime, can={
        "interface": console.can_interface, "channel": console.can_channel},
        references=stored, **twin)
    return PreparedRun(prescription, patient, robot, rom, plan, limits, interaction, driver,
                       DriverSpec(kind="twin", realtime=False, **twin),
                       {"body_mass_kg": mass, "body_mass_source": mass_source},
                       max(1, round(console.control_rate_hz / console.record_rate_hz)))
