"""Interactive dry runs on one reused twin, for the interaction-mode tests: the same services as
``rehab simulate --mode`` (app.interaction.setup.prepare_interaction, then rehearse)."""

from __future__ import annotations

import math

import numpy as np

from app.control.controller import BLOCK_TICKS, Motion
from app.control.rehearsal import rehearse
from app.interaction import ModeSettings
from app.interaction.setup import prepare_interaction
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver
from app.twin.active_patient import ActivePatient

NARROW_ROM = {"shoulder_flexion": (40.0, 80.0), "elbow_flexion": (40.0, 80.0)}


class InteractiveRig:
    """One exo6 twin (and the arm's weight model) reused across runs."""

    def __init__(self, robot_id: str = "exo6", *, tone: str = "relaxed"):
        self.robot = load_robot(robot_id)
        self.twin = TwinDriver(self.robot, patient=tone)
        self.arm_weight = ArmWeight(self.robot)
        self._plans: dict = {}

    def prepare(self, exercise: str, *, rom: dict | None = None,
                fit_fraction: float | None = None, max_velocity_deg_s: float = 20.0,
                **template):
        """(plan, motion at the control rate, safety limits), cached per arguments."""
        key = (exercise, tuple(sorted((rom or {}).items())), fit_fraction, max_velocity_deg_s,
               tuple(sorted(template.items())))
        if key not in self._plans:
            robot = self.robot
            profile = RomProfile.for_robot(robot, rom or {},
                                           max_velocity_deg_s=max_velocity_deg_s)
            plan = plan_exercise(robot, exercise, rom=profile, fit_fraction=fit_fraction,
                                 **template)
            samples = plan.sample(1.0 / self.twin.period_s)
            limits = limits_for(robot, profile,
                                interaction_max_nm=interaction_limits_nm(robot.joint_names))
            self._plans[key] = (plan, Motion(samples.q, samples.qd, samples.qdd), limits)
        return self._plans[key]

    def run(self, exercise: str, *, mode: str, capacity: float, overshoot_deg: float = 0.0,
            assistance=None, settings: dict | None = None, block_ticks: int = BLOCK_TICKS,
            patient_range_deg: dict | None = None, **plan_options):
        plan, motion, limits = self.prepare(exercise, **plan_options)
        self.twin.reset(motion.q[0])
        self.twin.enable()
        mode_settings = None if mode == "passive" else ModeSettings(mode=mode, **(settings or {}))
        patient = ActivePatient(capacity=capacity, overshoot_deg=overshoot_deg,
                                range_deg=patient_range_deg)
        schedule = prepare_interaction(self.twin, plan, motion, limits, mode_settings, patient,
                                       self.arm_weight)
        if schedule is not None and assistance is not None:
            schedule.assistance = np.array(assistance, dtype=float)
        summary = rehearse(self.twin, self.robot, limits, motion, arm_weight=self.arm_weight,
                           interaction=schedule, block_ticks=block_ticks)
        summary["limits"] = limits
        summary["schedule"] = schedule
        return summary


def rom_excursion_deg(summary) -> float:
    """How far the recorded measured angles leave the commanded range, at most [deg] (0 inside)."""
    rec, lim = summary["recording"], summary["limits"]
    if rec is None or not rec.n:
        return 0.0
    beyond = np.maximum(lim.q_lo - rec.q, rec.q - lim.q_hi)
    return max(0.0, math.degrees(float(beyond.max())))
