"""Setting up an interactive run: the driver's law and walls, the supervisor's mode, the
simulated patient's intent and the schedule; one service for the dry run, the CLI and tests."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.interaction.modes import ModeSettings
from app.interaction.schedule import InteractionSchedule
from app.motion.drivers import InteractionDriver
from app.motion.interaction import InteractionLaw
from app.twin.active_patient import ActivePatient, intent_rows
from app.twin.device import load_device_parameters

if TYPE_CHECKING:                    # types only
    from app.control.controller import Motion
    from app.kinematics import Robot
    from app.safety import SafetyLimits
    from app.trajectory import ExercisePlan
    from app.twin.driver import TwinDriver

FloatArray = NDArray[np.float64]


class SetupDriver(InteractionDriver, Protocol):
    """What the set-up reads of a driver beyond the interaction protocol (the twin, the CANopen
    driver): its robot and its drives' torque limits [N·m] (dof,)."""

    @property
    def robot(self) -> Robot: ...
    @property
    def torque_limits_nm(self) -> FloatArray: ...


def keyframe_ticks(plan: ExercisePlan, period_s: float) -> list[int]:
    """The ticks of the plan's keyframes (the segments' ends) at the control period."""
    return sorted({round(k.t_s / period_s) for k in plan.keyframes})


def repetition_ticks(plan: ExercisePlan, period_s: float) -> list[int]:
    """The ticks where the plan's repetitions (cycles) start."""
    starts: dict[int, float] = {}
    for k in plan.keyframes:
        starts.setdefault(k.cycle, k.t_s)
    return sorted(round(t / period_s) for c, t in starts.items() if c >= 0)


# A rough inertia of the patient's segments about a joint [kg·m²], added to the drive's reflected
# rotor inertia to size the dampers.
_ARM_INERTIA_KG_M2 = 0.05
# The wall's damper, at full strength, slows the joint's inertia with this time constant [s]: gentle
# enough that braking a patient's movement in the zone stays under the supervisor's acceleration
# limit, firm enough to take most of the speed before the spring.
_WALL_TIME_CONSTANT_S = 0.05


def joint_inertia(driver: SetupDriver) -> FloatArray:
    """Each joint's inertia for sizing dampers [kg·m²]: the drive's reflected rotor inertia
    (the robot's model, ``models/twin/<robot>.toml``) plus a rough inertia of the patient's
    segments."""
    device = load_device_parameters(driver.robot)
    inertia: FloatArray = (device.array("rotor_inertia_kg_m2") * device.array("gear_ratio") ** 2
                           + _ARM_INERTIA_KG_M2)
    return inertia


def configure_driver(driver: SetupDriver, limits: SafetyLimits, settings: ModeSettings) -> None:
    """The driver's interaction law: its own friction compensated (from its model) and the ROM
    walls at the supervisor's commanded range."""
    friction, viscous = driver.compensation()
    law = InteractionLaw.for_range(limits.q_lo, limits.q_hi,
                                   torque_limit_nm=driver.torque_limits_nm,
                                   friction_nm=friction, viscous_nm_s_rad=viscous,
                                   ramp_deg=settings.wall_ramp_deg,
                                   wall_damping_nm_s_rad=joint_inertia(driver)
                                   / _WALL_TIME_CONSTANT_S)
    driver.configure_interaction(law, weight_support=settings.weight_support
                                 if settings.mode == "transparent" else 0.0,
                                 inertia_kg_m2=joint_inertia(driver))


def schedule_for(driver: SetupDriver, plan: ExercisePlan | None, motion: Motion,
                 settings: ModeSettings, arm_weight: Callable[[FloatArray], FloatArray], *,
                 assistance: ArrayLike | None = None, limits: SafetyLimits | None = None,
                 repetitions: Sequence[int] | None = None) -> InteractionSchedule:
    """The run's interaction schedule, repetitions from the plan's cycles (or the ticks
    ``repetitions`` where they start, when no plan is at hand); ``limits``: the supervisor's,
    whose acceleration cap a waiting reference keeps within."""
    if repetitions is None:
        repetitions = repetition_ticks(_given(plan, "repetitions"), driver.period_s)
    return InteractionSchedule(settings, motion, boundaries=repetitions,
                               torque_limit_nm=driver.torque_limits_nm,
                               inertia_kg_m2=joint_inertia(driver),
                               arm_weight=arm_weight, period_s=driver.period_s,
                               assistance=assistance,
                               qdd_max=None if limits is None else limits.qdd_max)


def bind_patient(driver: TwinDriver, plan: ExercisePlan | None, motion: Motion,
                 patient: ActivePatient, *, keyframes: Sequence[int] | None = None) -> None:
    """An active simulated patient in the twin, following the plan from now (its keyframes,
    or their ticks ``keyframes`` when no plan is at hand); its internal model of the arm is
    the twin's own (``driver.arm``)."""
    if keyframes is None:
        keyframes = keyframe_ticks(_given(plan, "keyframes"), driver.period_s)
    rows = intent_rows(motion.q, motion.qd, keyframes,
                       driver.arm.inverse_rows,
                       overshoot_rad=float(np.radians(patient.overshoot_deg)),
                       delay_ticks=round(patient.reaction_delay_s / driver.period_s),
                       period_s=driver.period_s, q_bounds=patient.q_bounds(driver.robot))
    driver.set_patient(patient, rows, t0_s=driver.read().t_s)


def prepare_interaction(driver: SetupDriver, plan: ExercisePlan | None, motion: Motion,
                        limits: SafetyLimits, settings: ModeSettings | None,
                        patient: ActivePatient | None,
                        arm_weight: Callable[[FloatArray], FloatArray], *,
                        keyframes: Sequence[int] | None = None,
                        repetitions: Sequence[int] | None = None) -> InteractionSchedule | None:
    """Everything an interactive run needs on an enabled driver at the motion's start: the
    active patient bound (when given: the twin), the law configured and the schedule (None:
    passive). ``keyframes``, ``repetitions``: the plan's ticks, where ``plan`` is None (a
    session's controller process has the trajectory, not the plan)."""
    if patient is not None:         # a simulated patient lives in the twin (a cast: no check)
        bind_patient(cast("TwinDriver", driver), plan, motion, patient, keyframes=keyframes)
    if settings is None or not settings.interactive:
        return None
    configure_driver(driver, limits, settings)
    return schedule_for(driver, plan, motion, settings, arm_weight, limits=limits,
                        repetitions=repetitions)


def _given(plan: ExercisePlan | None, ticks: str) -> ExercisePlan:
    """``plan``, which gives the ticks when they are not given themselves."""
    if plan is None:
        raise ValueError(f"an interactive run's set-up needs the plan or its {ticks} ticks")
    return plan
