"""Planning an exercise for one patient: the entry point the CLI and the server call.

Steps: the template's cycle of keyframes is resolved for the patient (postures; hand targets by
IK; the band of a single-joint exercise), fitted into the range if asked, preceded by warm-up
cycles if asked, repeated, optionally preceded by a move from the measured pose; the moves are
timed from the template's shares of the repetition's duration and stretched until the caps hold;
the keyframes are joined by C2 quintics; and the result is validated at the control rate. Every
change to what the template asked for is listed in ``adjustments``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from app.kinematics import Robot
from app.exceptions import InvalidInput, TwistViolation
from app.trajectory.fit import FitChange, check_fraction, fit_keyframes
from app.trajectory.keyframes import join
from app.trajectory.library import PARAMETERS, ExerciseTemplate, exercise_template
from app.trajectory.piecewise import PiecewiseQuintic, Samples
from app.trajectory.rom import RomProfile
from app.trajectory.targets import solve_pose
from app.trajectory.timing import fit_to_caps
from app.trajectory.validation import ValidatedTrajectory, validate
from app.trajectory.warmup import check_warm_up, warm_up_cycle, warm_up_margins_deg

_MIN_APPROACH_S = 0.5
MAX_PLANNED_S = 1800.0            # our bound on one plan (half an hour of motion)
_AT_START_RAD = 1e-6


@dataclass(frozen=True, eq=False)
class PlannedKeyframe:
    """A keyframe of the plan: its name, cycle (-1: the approach from the measured pose;
    cycles count warm-up first), arrival t_s [s], q (dof,) [rad] and where q came from."""

    name: str
    cycle: int
    t_s: float
    q: np.ndarray
    source: str


@dataclass(frozen=True, eq=False)
class ExercisePlan:
    """A validated exercise trajectory and how it was made."""

    exercise: str
    robot_id: str
    parameters: dict[str, float | int]
    validated: ValidatedTrajectory
    keyframes: tuple[PlannedKeyframe, ...]
    adjustments: tuple[str, ...]
    fit: tuple[FitChange, ...]
    warm_up_margins_deg: tuple[float, ...]
    nominal_duration_s: float

    @property
    def trajectory(self) -> PiecewiseQuintic:
        return self.validated.trajectory

    @property
    def duration_s(self) -> float:
        return self.validated.duration_s

    def sample(self, rate_hz: float) -> Samples:
        """The trajectory every 1/rate_hz s; the samples are checked again (fail closed)."""
        return self.validated.sample(rate_hz)


def plan_exercise(robot: Robot, exercise_id: str | ExerciseTemplate, *, rom: RomProfile | None = None,
                  duration_s: float | None = None, repetitions: int | None = None,
                  hold_s: float | None = None, fraction: float | None = None,
                  fit_fraction: float | None = None, warm_up_cycles: int = 0,
                  warm_up_start_deg: float = 10.0, start_q: ArrayLike | None = None
                  ) -> ExercisePlan:
    """Plan ``exercise_id`` on ``robot`` (fitted to the patient's segments) within ``rom``
    (default: the device limits and the default caps). Template parameters left as None take
    the template's defaults. ``start_q`` (dof,) [rad] is the measured pose to start from.
    ``exercise_id`` may be a template itself (a patient's custom exercise, app.mocap)."""
    template = exercise_id if isinstance(exercise_id, ExerciseTemplate) \
        else exercise_template(exercise_id, robot)
    rom = RomProfile.for_robot(robot) if rom is None else rom
    if rom.robot_id != robot.id:
        raise InvalidInput("rom.robot", rom.robot_id, f"{robot.id!r}, the robot planned for")
    params = _parameters(template, duration_s=duration_s, repetitions=repetitions,
                         hold_s=hold_s, fraction=fraction)
    warm_up_cycles, warm_up_start_deg = check_warm_up(warm_up_cycles, warm_up_start_deg)
    adjustments: list[str] = []

    q_cycle, sources = _cycle(robot, rom, template, params, adjustments)
    changes: list[FitChange] = []
    if fit_fraction is not None:
        q_cycle, changes = fit_keyframes(robot, rom, q_cycle, check_fraction(fit_fraction))
        adjustments += [c.describe() for c in changes]
        if not changes:
            adjustments.append(f"fit: every joint already within {fit_fraction:.0%} of its range")

    margins = warm_up_margins_deg(warm_up_cycles, warm_up_start_deg)
    if margins:
        adjustments.append("warm-up: " + ", ".join(f"{m:.1f}" for m in margins)
                           + " deg short of the full excursion, then the full range")
    repetitions = int(params["repetitions"])              # a whole number, as PARAMETERS checks
    cycles = [warm_up_cycle(q_cycle, m) for m in margins] + [q_cycle] * repetitions
    seq = _sequence(template, params, cycles, sources)
    if start_q is not None:
        start = _start_pose(robot, start_q)
        if np.abs(start - seq.q[0]).max() > _AT_START_RAD:
            seq = _from(start, seq)
            adjustments.append("approach: a rest-to-rest move from the measured pose to "
                               f"{template.keyframes[0].name!r}")
    q, nominal, stop, dwell = seq.q, seq.nominal_s, seq.stop, seq.dwell_s
    timing = fit_to_caps(q, nominal, stop, max_velocity=rom.max_velocity,
                         max_acceleration=rom.max_acceleration)
    if timing.stretched:
        before, after = timing.nominal_s.sum(), timing.moving_s.sum()
        adjustments.append(f"time scaling: moves stretched from {before:.2f} s to {after:.2f} s "
                           f"to hold {math.degrees(rom.max_velocity):g} deg/s and "
                           f"{math.degrees(rom.max_acceleration):g} deg/s²")
    _check_total(template.id, timing.moving_s.sum() + dwell.sum(), len(cycles), repetitions)
    trajectory, arrival = join(q, timing.moving_s, stop, dwell, v=timing.v, a=timing.a)
    try:
        validated = validate(trajectory, robot, rom)
    except TwistViolation as refusal:
        held = [a for a in adjustments if a.startswith("held: ")]
        if held:               # say why: the held posture was clamped into a twisting pose
            refusal.append_reason("the template's held posture was moved into the patient's ROM ("
                             + "; ".join(h[6:] for h in held) + "), which twists the humerus")
        raise
    keyframes = tuple(PlannedKeyframe(name, c, float(t), qk, src) for name, c, t, qk, src in
                      zip(seq.names, seq.cycle_of, arrival, q, seq.sources))
    return ExercisePlan(template.id, robot.id, params, validated, keyframes, tuple(adjustments),
                        tuple(changes), tuple(margins),
                        float(timing.nominal_s.sum() + dwell[1:-1].sum()))


def _check_total(exercise: str, total_s: float, cycles: int, repetitions: int) -> None:
    """Refuse a plan that would move longer than MAX_PLANNED_S, before it is sampled (the
    time-scaled moves and dwells give its exact length)."""
    if total_s <= MAX_PLANNED_S:
        return
    if cycles > 1:
        most = max(1, math.floor(MAX_PLANNED_S / (total_s / cycles)))
        raise InvalidInput("repetitions", repetitions,
                           f"repetitions + warm_up_cycles <= {most}: one repetition of "
                           f"{exercise} takes {total_s / cycles:.1f} s within this ROM and a "
                           f"plan moves at most {MAX_PLANNED_S:g} s")
    raise InvalidInput("duration_s", round(total_s, 3),
                       f"a plan that moves at most {MAX_PLANNED_S:g} s; within these caps one "
                       f"repetition of {exercise} takes {total_s:.1f} s")


class _Sequence(NamedTuple):
    """Every keyframe of the plan in order (K): q (K, dof), stop, dwell_s, labels; the nominal
    moves between them (K-1,) [s]."""

    q: np.ndarray
    nominal_s: np.ndarray
    stop: np.ndarray
    dwell_s: np.ndarray
    names: list[str]
    cycle_of: list[int]
    sources: list[str]


def _sequence(template: ExerciseTemplate, params: dict[str, float | int], cycles: list[np.ndarray],
              sources: list[str]) -> _Sequence:
    """The cycles one after the other, back to the first keyframe at the end."""
    keys, count = template.keyframes, len(cycles)
    shares = np.array([k.share for k in keys])
    moves = np.roll(shares, -1) / shares.sum() * params["duration_s"]    # move i: key i -> i+1
    hold = params.get("hold_s", 0.0)
    return _Sequence(
        q=np.concatenate([*cycles, cycles[-1][:1]]),
        nominal_s=np.tile(moves, count),
        stop=np.array([k.stop or k.dwell for k in keys] * count + [keys[0].stop]),
        dwell_s=np.array([hold if k.dwell else 0.0 for k in keys] * count + [0.0]),
        names=[k.name for k in keys] * count + [keys[0].name],
        cycle_of=[c for c in range(count) for _ in keys] + [count - 1],
        sources=sources * count + sources[:1])


def _from(start: np.ndarray, seq: _Sequence) -> _Sequence:
    """The sequence preceded by a rest-to-rest move from ``start`` (timed by the caps)."""
    return _Sequence(np.vstack([start, seq.q]), np.concatenate([[_MIN_APPROACH_S], seq.nominal_s]),
                     np.concatenate([[True], seq.stop]), np.concatenate([[0.0], seq.dwell_s]),
                     ["start"] + seq.names, [-1] + seq.cycle_of, ["measured"] + seq.sources)


def _parameters(template: ExerciseTemplate, **given: object) -> dict[str, float | int]:
    params = dict(template.defaults)
    for name, value in given.items():
        if value is None:
            continue
        if name not in template.defaults:
            raise InvalidInput(name, value, f"not a parameter of {template.id}; its parameters: "
                               + ", ".join(template.defaults))
        params[name] = PARAMETERS[name].check(value)
    return params


def _cycle(robot: Robot, rom: RomProfile, template: ExerciseTemplate, params: dict[str, float | int],
           adjustments: list[str]) -> tuple[np.ndarray, list[str]]:
    """One repetition's keyframes q (n, dof) for this patient, and where each came from."""
    if template.joint is not None:
        return _single_joint_cycle(robot, rom, template, params, adjustments)
    q_prev = None
    out, sources = [], []
    for key in template.keyframes:
        pose = solve_pose(robot, rom, key.name, key.posture_deg, hand=key.hand, q_ref=q_prev)
        if pose.note:
            adjustments.append("ik fallback: " + pose.note)
        out.append(pose.q)
        sources.append(pose.source)
        q_prev = pose.q
    return np.stack(out), sources


def _single_joint_cycle(robot: Robot, rom: RomProfile, template: ExerciseTemplate,
                        params: dict[str, float | int], adjustments: list[str]
                        ) -> tuple[np.ndarray, list[str]]:
    j = robot.joint_names.index(template.joint)
    held = np.radians([template.held_deg.get(name, 0.0) for name in robot.joint_names])
    clamped = np.clip(held, rom.lo, rom.hi)
    for i in np.nonzero(np.abs(clamped - held) > 1e-12)[0]:
        if i != j:
            adjustments.append(f"held: {robot.joint_names[i]} at {math.degrees(clamped[i]):.1f} "
                               f"deg, the nearest point of its range to the template's "
                               f"{math.degrees(held[i]):.1f} deg")
    centre = (rom.lo[j] + rom.hi[j]) / 2
    half = params["fraction"] * (rom.hi[j] - rom.lo[j]) / 2
    band = {"low": centre - half, "centre": centre, "high": centre + half}
    rows = []
    for key in template.keyframes:
        anatomical = clamped.copy()
        # every keyframe of a single-joint template names its band point (the library checks)
        anatomical[j] = band[str(key.exercised)]
        rows.append(robot.q_from_anatomical(anatomical))
    return np.stack(rows), ["band"] * len(rows)


def _start_pose(robot: Robot, start_q: ArrayLike) -> np.ndarray:
    q = np.asarray(start_q, dtype=float)
    if q.shape != (robot.dof,) or not np.all(np.isfinite(q)):
        raise InvalidInput("start_q", q.tolist() if q.ndim else start_q,
                           f"{robot.dof} finite joint angles [rad]")
    return q
