"""Trajectory timings: planning and validating a 20 s, 7-joint exercise at 1 kHz (issue target
2 ms; touch_abdomen_back on exo7, its IK included), its parts, and Peter Corke's
roboticstoolbox ``jtraj`` for the same samples when that toolbox is importable (it is not a
dependency; the row is left out without it)."""

from __future__ import annotations

import importlib.util

import numpy as np

from app.bench import Timing, best_of
from app.kinematics import load_robot
from app.trajectory import CONTROL_RATE_HZ, RomProfile, plan_exercise, sample_times, validate

_EXERCISE = "touch_abdomen_back"       # 3 repetitions in 20 s by default
_TARGET_S = 2e-3


def run(*, quick: bool) -> list[Timing]:
    robot = load_robot("exo7")
    # Caps that leave the template's 20 s as it is, so the samples are the 20 s asked for.
    rom = RomProfile.for_robot(robot, max_velocity_deg_s=120.0, max_acceleration_deg_s2=400.0)
    plan = plan_exercise(robot, _EXERCISE, rom=rom)
    trajectory = plan.trajectory
    n = len(sample_times(trajectory.duration_s, CONTROL_RATE_HZ))
    repeat, number = (3, 5) if quick else (7, 20)
    ours = best_of(lambda: plan_exercise(robot, _EXERCISE, rom=rom), repeat=repeat,
                   number=number)
    rows = [
        Timing("trajectory", f"plan+validate exo7 {trajectory.duration_s:.0f} s @ 1 kHz", n,
               "plan", ours, _TARGET_S),
        Timing("trajectory", "sample 7 joints 1 kHz", n, "trajectory",
               best_of(lambda: trajectory.sample(CONTROL_RATE_HZ), repeat=repeat,
                       number=number)),
        Timing("trajectory", "validate 7 joints 1 kHz", n, "trajectory",
               best_of(lambda: validate(trajectory, robot, rom), repeat=repeat,
                       number=number)),
    ]
    if importlib.util.find_spec("roboticstoolbox") is not None:
        jtraj = _jtraj_same_samples(plan)
        theirs = best_of(jtraj, repeat=repeat, number=number)
        rows.append(Timing("trajectory", "rtb jtraj, same samples, no checks", n, "plan",
                           theirs))
        rows[0] = rows[0]._replace(target_s=min(_TARGET_S, theirs))
    return rows


def _jtraj_same_samples(plan):
    """jtraj over every move of the plan, at the plan's 1 kHz sample times, concatenated: the
    same samples from the toolbox's quintic (it takes end velocities, not accelerations)."""
    from roboticstoolbox import jtraj

    trajectory = plan.trajectory
    t = sample_times(trajectory.duration_s, CONTROL_RATE_HZ)
    q_keys = np.stack([k.q for k in plan.keyframes])
    at_keys = trajectory.at([k.t_s for k in plan.keyframes])
    edges = np.searchsorted(t, [k.t_s for k in plan.keyframes])
    pieces = [(q_keys[i], q_keys[i + 1], at_keys.qd[i], at_keys.qd[i + 1],
               t[edges[i]:edges[i + 1] + 1] - t[edges[i]]) for i in range(len(q_keys) - 1)]

    def run_jtraj():
        out = [jtraj(q0, q1, tt, qd0=v0, qd1=v1) for q0, q1, v0, v1, tt in pieces]
        return (np.concatenate([o.q[:-1] for o in out]), np.concatenate([o.qd[:-1] for o in out]),
                np.concatenate([o.qdd[:-1] for o in out]))

    return run_jtraj
