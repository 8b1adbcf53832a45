"""Interaction-mode timings on the exo6 twin with the simulated active patient: the interaction
command's tick (the law and the patient every physics step) in blocks (the dry run) and one at a
time (a real-time session's path), the schedule's command for one tick, and the real-time
mode's period error at 1 kHz while the interaction law runs."""

from __future__ import annotations

import contextlib
import time

import numpy as np

from app.bench import Timing
from app.control.controller import Motion
from app.interaction import ModeSettings
from app.interaction.setup import prepare_interaction
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver, realtime_priority
from app.twin.active_patient import ActivePatient


def run(*, quick: bool) -> list[Timing]:
    robot = load_robot("exo6")
    rom = RomProfile.for_robot(robot)
    plan = plan_exercise(robot, "elbow_lift", rom=rom)
    samples = plan.sample(1000.0)
    motion = Motion(samples.q, samples.qd, samples.qdd)
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    ticks = 2000 if quick else 10_000
    timings = []
    for mode in ("transparent", "assist"):
        driver, schedule = _ready(robot, plan, motion, limits, mode, realtime=False)
        timings.append(Timing("interaction", f"exo6 {mode} tick in blocks of 1024", ticks,
                              "tick", _block_tick_s(driver, schedule, ticks), 20e-6))
        driver, schedule = _ready(robot, plan, motion, limits, mode, realtime=False)
        timings.append(Timing("interaction", f"exo6 {mode} tick one at a time", ticks, "tick",
                              _single_tick_s(driver, schedule, ticks), 200e-6))
    seconds = 0.5 if quick else 2.0
    # as a real-time session's worker runs its loop (SCHED_FIFO where permitted), and at the
    # ordinary priority, which a loaded machine preempts
    for fifo in (True, False):
        driver, schedule = _ready(robot, plan, motion, limits, "assist", realtime=True)
        with realtime_priority() if fifo else contextlib.nullcontext(False) as applied:
            _single_tick_s(driver, schedule, round(seconds / driver.period_s))
        stats = driver.pacing_stats()
        driver.close()
        how = ("SCHED_FIFO" if applied else "FIFO refused, normal priority") if fifo else (
            "normal priority")
        timings += [Timing("interaction", f"exo6 assist rt jitter p50 ({how})", stats.n,
                           "period", stats.period_error_p50_s),
                    Timing("interaction", f"exo6 assist rt jitter p99 ({how})", stats.n,
                           "period", stats.period_error_p99_s, 1e-3 if fifo else None)]
    return timings


def _ready(robot, plan, motion, limits, mode: str, *, realtime: bool):
    driver = TwinDriver(robot, q0=motion.q[0], realtime=realtime)
    driver.enable()
    schedule = prepare_interaction(driver, plan, motion, limits, ModeSettings(mode=mode),
                                   ActivePatient(capacity=0.6), ArmWeight(robot))
    schedule.begin_repetition(0, np.zeros((0, robot.dof)), np.zeros((0, robot.dof)))
    return driver, schedule


def _block_tick_s(driver, schedule, ticks: int) -> float:
    n = ticks // 1024 * 1024
    start = time.perf_counter()
    for first in range(0, n, 1024):
        driver.run_block_interaction(schedule.command(first, first + 1024))
    per = (time.perf_counter() - start) / n
    driver.close()
    return per


def _single_tick_s(driver, schedule, ticks: int) -> float:
    """command (the schedule's row included) + sync + read, per tick."""
    start = time.perf_counter()
    for i in range(ticks):
        driver.command_interaction(schedule.command(i, i + 1).row(0))
        driver.sync()
        driver.read()
    per = (time.perf_counter() - start) / ticks
    if not driver.realtime:
        driver.close()
    return per
