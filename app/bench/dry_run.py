"""The dry run against MuJoCo's own ``mj_step`` for the same model, in the same run (issue 16).

Per round, on the exo6 and the exo7 twin with a relaxed arm: the dry run of the paper's elbow lift (20 s at
1 kHz: controller, supervisor with the arm's weight, recording and summary, as
:func:`app.control.rehearsal.rehearse` runs it), then the same twin's physics alone, two ways:
``mj_step(model, data, nstep=n)`` holding the start pose (raw MuJoCo as one would time it), and
``mj_step`` after writing each of the run's set-points into ``ctrl``, in a compiled loop with no
Python in it (the physics of the very motion: a moving arm costs MuJoCo more than a held one,
its joint friction constraints being active). Times are CPU time of this process (the machine
is shared; wall time would count other jobs), best of the rounds; the ratio is raw rate over
dry-run rate, target at least 0.7.
"""

from __future__ import annotations

import time

import mujoco
import numba
import numpy as np
from numba import types

from app.bench import Timing
from app.control.controller import Motion
from app.control.rehearsal import rehearse
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver
from app.twin import block_loop  # noqa: F401  (loads MuJoCo's library for the compiled loop)

TARGET_RATIO = 0.7
_mj_step = types.ExternalFunction("mj_step", types.void(types.intp, types.intp))


@numba.njit(cache=True)
def _replay(m, d, ctrl, set_points):                  # pragma: no cover - compiled
    for i in range(set_points.shape[0]):
        for j in range(set_points.shape[1]):
            ctrl[j] = set_points[i, j]
        _mj_step(m, d)


def run(*, quick: bool, robots: tuple[str, ...] = ("exo6", "exo7")) -> list[Timing]:
    """Per robot: raw ``mj_step`` held, raw ``mj_step`` on the run's set-points, the dry-run
    tick (its name carries both ratios)."""
    return [timing for robot_id in robots for timing in _against_mj_step(robot_id, quick)]


def _against_mj_step(robot_id: str, quick: bool) -> list[Timing]:
    robot = load_robot(robot_id)
    rom = RomProfile.for_robot(robot)
    samples = plan_exercise(robot, "elbow_lift", rom=rom).sample(1000)
    motion = Motion(samples.q, samples.qd, samples.qdd)
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    arm_weight = ArmWeight(robot)
    set_points = np.ascontiguousarray(np.concatenate((motion.q, motion.qd), axis=1))
    n = len(set_points)
    warm = _twin(robot, motion)                 # compiles the replay loop (or loads its cache)
    _replay(warm.model._address, warm.data._address, warm.data.ctrl, set_points[:1])
    best = {"dry": np.inf, "held": np.inf, "replay": np.inf}
    for _ in range(2 if quick else 5):
        twin = _twin(robot, motion)
        start = time.process_time()
        result = rehearse(twin, robot, limits, motion, arm_weight=arm_weight)
        best["dry"] = min(best["dry"], (time.process_time() - start) / result["samples"])
        if result["status"] != "completed":
            raise RuntimeError(f"the bench's dry run ended {result['status']}: "
                               f"{result['stop_reason']}")
        twin = _twin(robot, motion)
        start = time.process_time()
        mujoco.mj_step(twin.model, twin.data, nstep=n)
        best["held"] = min(best["held"], (time.process_time() - start) / n)
        twin = _twin(robot, motion)
        start = time.process_time()
        _replay(twin.model._address, twin.data._address, twin.data.ctrl, set_points)
        best["replay"] = min(best["replay"], (time.process_time() - start) / n)
    dry, held, replay = best["dry"], best["held"], best["replay"]
    return [
        Timing("control", f"{robot_id} raw mj_step, pose held", n, "step", held),
        Timing("control", f"{robot_id} raw mj_step, the run's set-points", n, "step", replay),
        Timing("control", f"{robot_id} dry-run tick: {held / dry:.2f} of held, {replay / dry:.2f} "
               "of set-point mj_step (target 0.7)", n, "tick", dry, replay / TARGET_RATIO)]


def _twin(robot, motion: Motion) -> TwinDriver:
    twin = TwinDriver(robot, q0=motion.q[0])
    twin.enable()
    return twin
