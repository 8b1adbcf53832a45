"""The last gate: a trajectory is checked sampled at the control rate before it is returned.

Every sample, and the position at every segment boundary, must be finite and inside the ROM
limits (the patient's ROM within the device limits, inclusive, with a few 1e-9 rad for
round-off), the humerus twist inside its range, every |qd| and |qdd| within the caps (one limit
checker, :class:`app.envelope.MotionEnvelope`, shared with the controller and the supervisor), the
motion must start and end at rest, and the segments must join with continuous q, qd and qdd. The
first failure, in time, is refused with an error naming the joint, the time, the value and what is
allowed. Only :func:`validate` makes a :class:`ValidatedTrajectory`, and resampling one checks the
new samples again: fail closed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.kinematics import Robot
from app.envelope import MotionEnvelope
from app.exceptions import TrajectoryRefused
from app.trajectory.extremes_check import check_by_extremes
from app.trajectory.piecewise import (PiecewiseQuintic, Samples, boundary_jumps, sample_count,
                                      sample_times, sample_window)
from app.trajectory.rom import RomProfile

CONTROL_RATE_HZ = 1000.0
_JUMP_TOL = 1e-9          # q [rad], qd [rad/s], qdd [rad/s²]: round-off only
_REST_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Peaks:
    """What the checked samples reached, per joint (dof,): anatomical min/max [rad], largest
    |qd| [rad/s] and |qdd| [rad/s²]; the humerus twist's min and max [rad]."""

    anatomical_min: np.ndarray
    anatomical_max: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    twist_min: float = 0.0         # the humerus twist reached [rad]
    twist_max: float = 0.0


@dataclass(frozen=True, eq=False)
class ValidatedTrajectory:
    """A trajectory proven inside ``rom`` at ``rate_hz``; made only by :func:`validate`."""

    trajectory: PiecewiseQuintic
    robot: Robot
    rom: RomProfile
    rate_hz: float
    samples_checked: int
    peaks: Peaks

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    def check_rate(self, rate_hz: float) -> None:
        """Check the samples :meth:`sample` would give at ``rate_hz`` without making them: by
        the segments' exact extremes, sampling only segments that reach past a limit."""
        check_by_extremes(self.trajectory, self.robot, self.rom, rate_hz)

    def sample(self, rate_hz: float) -> Samples:
        """Samples every 1/rate_hz s, themselves checked against the ROM profile."""
        t = sample_times(self.trajectory.duration_s, rate_hz)
        channels = self.trajectory.channels(t)
        check_channels(t, channels, self.robot, self.rom)
        return Samples(t, *(block.T for block in channels))


def validate(trajectory: PiecewiseQuintic, robot: Robot, rom: RomProfile, *,
             rate_hz: float = CONTROL_RATE_HZ, by_extremes: bool = False
             ) -> ValidatedTrajectory:
    """Check ``trajectory`` sampled at ``rate_hz``, and at every segment boundary (a planned
    motion's keyframes, where it reaches its extremes); raise :class:`TrajectoryRefused` (or its
    subclasses :class:`RomViolation`, :class:`RateLimitViolation`) at the first failure; the
    refusal carries the refused ``trajectory``. ``by_extremes``: the same answer from the
    segments' exact extremes, sampling only the segments that reach past a limit
    (:mod:`app.trajectory.extremes_check`; the peaks are then the exact extremes)."""
    try:
        return _validate(trajectory, robot, rom, rate_hz, by_extremes)
    except TrajectoryRefused as refusal:
        refusal.trajectory = trajectory          # the evidence, for display and review
        raise


def _validate(trajectory: PiecewiseQuintic, robot: Robot, rom: RomProfile, rate_hz: float,
              by_extremes: bool) -> ValidatedTrajectory:
    if rom.robot_id != robot.id or trajectory.dof != robot.dof:
        raise TrajectoryRefused(f"the ROM profile is for {rom.robot_id} and the trajectory has "
                                f"{trajectory.dof} joints; the robot is {robot.id} "
                                f"({robot.dof} joints)", field="rom.robot", value=rom.robot_id,
                                allowed=f"{robot.id!r} with {robot.dof} joints")
    jumps = boundary_jumps(trajectory)
    for name, jump in zip(("position", "velocity", "acceleration"), jumps):
        if jump.size and jump.max() > _JUMP_TOL:
            k, j = np.unravel_index(np.argmax(jump), jump.shape)
            raise TrajectoryRefused(f"{robot.joint_names[j]} {name} jumps by {jump[k, j]:.3g} at "
                                    f"t={trajectory.start_s[k + 1]:.3f} s; the motion must be "
                                    "continuous in position, velocity and acceleration",
                                    field=robot.joint_names[j], value=float(jump[k, j]),
                                    allowed=f"a {name} jump <= {_JUMP_TOL:g}",
                                    t_s=float(trajectory.start_s[k + 1]))
    n = sample_count(trajectory.duration_s, rate_hz)
    first_last = np.concatenate([sample_window(trajectory.duration_s, rate_hz, 0, 1),
                                 sample_window(trajectory.duration_s, rate_hz, n - 1, n)])
    ends = np.abs(trajectory.channels(first_last)[1:])
    if ends.max() > _REST_TOL:
        quantity, j = np.unravel_index(np.argmax(ends.max(axis=2)), ends.shape[:2])
        raise TrajectoryRefused(f"{robot.joint_names[j]} {('velocity', 'acceleration')[quantity]} "
                                "is not zero at the start or end; a motion must start and end "
                                "at rest", field=robot.joint_names[j],
                                value=float(ends[quantity, j].max()),
                                allowed=f"|{('velocity', 'acceleration')[quantity]}| <= "
                                        f"{_REST_TOL:g} at the start and end")
    if by_extremes:
        reached, checked = check_by_extremes(trajectory, robot, rom, rate_hz)
        peaks, checked = Peaks(*reached), checked + 2
    else:
        t = sample_times(trajectory.duration_s, rate_hz)
        peaks, checked = check_channels(t, trajectory.channels(t), robot, rom), t.size
    b = trajectory.coefficients                      # then what the samples step over
    at_breaks = np.vstack([b[:, 0], b[-1].sum(axis=0)])           # (S + 1, dof), exact
    _check_positions(trajectory.breaks_s, at_breaks.T, robot, rom)
    return ValidatedTrajectory(trajectory, robot, rom, float(rate_hz), checked, peaks)


def check_samples(samples: Samples, robot: Robot, rom: RomProfile) -> Peaks:
    """Raise at the first sample outside the ROM limits, the humerus twist range or the caps;
    else what was reached."""
    channels = np.stack([np.asarray(x, dtype=float).T for x in samples[1:]])
    return check_channels(np.asarray(samples.t_s, dtype=float), channels, robot, rom)


def check_channels(t: np.ndarray, channels: np.ndarray, robot: Robot, rom: RomProfile) -> Peaks:
    """The check of :func:`check_samples` on q, qd, qdd as one array (3, dof, n), by the one
    limit checker (:class:`app.envelope.MotionEnvelope`)."""
    MotionEnvelope.for_rom(robot, rom).check(t, channels[0].T, channels[1].T, channels[2].T)
    low, high = channels.min(axis=2), channels.max(axis=2)
    speed, acceleration = np.maximum(-low[1], high[1]), np.maximum(-low[2], high[2])
    anatomical = robot.anatomical_from_q(np.stack([low[0], high[0]]))
    twist = robot.humerus_twist(channels[0].T)
    return Peaks(anatomical.min(axis=0), anatomical.max(axis=0), speed, acceleration,
                 float(twist.min()), float(twist.max()))


def _check_positions(t: np.ndarray, q: np.ndarray, robot: Robot, rom: RomProfile) -> None:
    """Raise at the first of q (dof, n) at times t outside the ROM limits or the twist range."""
    MotionEnvelope.for_rom(robot, rom).check(t, q.T)
