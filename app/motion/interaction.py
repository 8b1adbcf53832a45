"""The interaction command: impedance about a set-point, or torque directly, at the control rate.

An :class:`InteractionCommand` asks the robot for the joint torque on the patient's arm

    tau = stiffness (q - q_meas) + damping (qd - qd_meas) + tau_ff        (per joint, N·m)

(stiffness = damping = 0 is a torque command), on top of what the robot needs to carry itself:
the gravity of its own links (from the model) and the friction of its reducers (Coulomb, smoothed
by ``tanh(qd / friction_speed)``, plus viscous), and inside the ROM walls of an
:class:`InteractionLaw`: a damper in a zone ``damping_zone`` before each limit that acts only
while the arm moves toward the limit, ramping in linearly from nothing at the zone's start to
its full value at the limit, then from the limit a spring whose torque reaches the
drive's torque limit ``ramp`` past it (default 1.5°), inside the supervisor's measured margin
(2°) where its protective stop comes. A resting arm at its limit feels nothing; the wall never
pushes inside the range.

:func:`robot_torque` is the law, compiled (numba): the twin evaluates it every physics step in
its block loop and its tick path, the CANopen driver every control tick from the latest
measurement before it sends the torque (CiA 402 CST, 0x6071), so every driver applies the same
numbers.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba import types
from numpy.typing import ArrayLike, NDArray

from app.exceptions import InvalidInput

# Columns of the law table, one row per joint.
LAW_COLUMNS = ("friction_nm", "friction_speed_rad_s", "viscous_nm_s_rad", "wall_lo_rad",
               "wall_hi_rad", "damping_zone_rad", "wall_stiffness_nm_rad",
               "wall_damping_nm_s_rad")
DEFAULT_RAMP_DEG = 1.5
DAMPING_ZONE_DEG = 5.0
# The share of the modelled friction compensated: under-compensation keeps a little of the
# reducers' friction, so an error in the model never turns into a drift of the arm.
FRICTION_COMPENSATION = 0.8
_FRICTION_SPEED_RAD_S = math.radians(0.5)   # tanh scale of the Coulomb compensation


class InteractionCommand(NamedTuple):
    """One period's interaction set-point, each (dof,) (or (k, dof) for a block): q [rad],
    qd [rad/s], stiffness [N·m/rad], damping [N·m·s/rad], tau_ff [N·m]."""

    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    damping: NDArray[np.float64]
    tau_ff: NDArray[np.float64]

    def rows(self) -> NDArray[np.float64]:
        """The command as set-point rows (k, 5 dof): q, qd, stiffness, damping, tau_ff."""
        return np.ascontiguousarray(np.concatenate([np.atleast_2d(a) for a in self], axis=1),
                                    dtype=float)

    def part(self, start: int, stop: int) -> InteractionCommand:
        """Rows ``start``..``stop - 1`` of a block command."""
        return InteractionCommand(*(a[start:stop] for a in self))

    def row(self, k: int) -> InteractionCommand:
        """Row ``k`` of a block command, as a one-period command ((dof,) each)."""
        return InteractionCommand(*(a[k] for a in self))

    @classmethod
    def torque(cls, q: NDArray[np.float64], tau_nm: NDArray[np.float64]) -> InteractionCommand:
        """A pure torque command (no stiffness, no damping); ``q`` is only recorded."""
        zero = np.zeros_like(tau_nm, dtype=float)
        return cls(np.asarray(q, float), zero, zero, zero, np.asarray(tau_nm, float))


class InteractionLaw(NamedTuple):
    """What the robot adds to every interaction command, per joint (dof,): its reducers'
    friction and viscous damping (compensated) and the ROM walls [rad] with their damping zone
    inside, spring stiffness beyond and damping. ``table()`` is the compiled law's form."""

    friction_nm: NDArray[np.float64]
    viscous_nm_s_rad: NDArray[np.float64]
    wall_lo_rad: NDArray[np.float64]
    wall_hi_rad: NDArray[np.float64]
    damping_zone_rad: NDArray[np.float64]
    wall_stiffness_nm_rad: NDArray[np.float64]
    wall_damping_nm_s_rad: NDArray[np.float64]

    @classmethod
    def for_range(cls, q_lo: ArrayLike, q_hi: ArrayLike, *, torque_limit_nm: ArrayLike,
                  friction_nm: ArrayLike, viscous_nm_s_rad: ArrayLike,
                  ramp_deg: float = DEFAULT_RAMP_DEG, wall_damping_nm_s_rad: ArrayLike,
                  compensation: float = FRICTION_COMPENSATION) -> InteractionLaw:
        """The walls of the range q_lo..q_hi (dof,) [rad]: the spring reaches
        ``torque_limit_nm`` ``ramp_deg`` past each limit; the damping zone is the 5° inside
        (at most a third of the range)."""
        if not (isinstance(ramp_deg, (int, float)) and 0.25 <= ramp_deg <= 2.0):
            raise InvalidInput("wall_ramp_deg", ramp_deg, "a ramp from 0.25 to 2 degrees "
                               "(inside the supervisor's 2° measured margin)")
        q_lo, q_hi = np.asarray(q_lo, float), np.asarray(q_hi, float)
        zone = np.minimum(math.radians(DAMPING_ZONE_DEG), (q_hi - q_lo) / 3.0)
        stiffness = np.asarray(torque_limit_nm, float) / math.radians(ramp_deg)
        return cls(compensation * np.asarray(friction_nm, float),
                   compensation * np.asarray(viscous_nm_s_rad, float), q_lo,
                   q_hi, zone, stiffness,
                   np.broadcast_to(np.asarray(wall_damping_nm_s_rad, float), q_lo.shape).copy())

    def table(self) -> NDArray[np.float64]:
        """(dof, len(LAW_COLUMNS)) in :data:`LAW_COLUMNS` order."""
        friction_speed = np.full_like(self.friction_nm, _FRICTION_SPEED_RAD_S)
        return np.ascontiguousarray(np.column_stack(
            (self.friction_nm, friction_speed, self.viscous_nm_s_rad, self.wall_lo_rad,
             self.wall_hi_rad, self.damping_zone_rad, self.wall_stiffness_nm_rad,
             self.wall_damping_nm_s_rad)), dtype=float)


_vec, _mat = types.float64[::1], types.float64[:, ::1]


@numba.njit(types.void(_vec, _vec, _vec, _mat, _vec), cache=True)
def robot_torque(row: NDArray[np.float64], qpos: NDArray[np.float64],
                 qvel: NDArray[np.float64], law: NDArray[np.float64],
                 out: NDArray[np.float64]) -> None:  # pragma: no cover - compiled
    """The robot's joint torque for one command ``row`` (5 dof: q, qd, stiffness, damping,
    tau_ff) at the measured qpos, qvel (dof,), with the ``law`` table: into ``out`` (dof,)."""
    dof = out.shape[0]
    for j in range(dof):
        x, v = qpos[j], qvel[j]
        tau = (row[2 * dof + j] * (row[j] - x) + row[3 * dof + j] * (row[dof + j] - v)
               + row[4 * dof + j])
        tau += law[j, 0] * math.tanh(v / law[j, 1]) + law[j, 2] * v
        lo, hi, zone = law[j, 3], law[j, 4], law[j, 5]
        if x < lo + zone:                    # the damper ramps in over the zone
            if x < lo:
                tau += law[j, 6] * (lo - x)
            if v < 0.0:
                tau -= law[j, 7] * min(1.0, (lo + zone - x) / zone) * v
        elif x > hi - zone:
            if x > hi:
                tau -= law[j, 6] * (x - hi)
            if v > 0.0:
                tau -= law[j, 7] * min(1.0, (x - hi + zone) / zone) * v
        out[j] = tau
