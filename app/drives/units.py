"""Drive units <-> joint units, per joint.

A drive counts encoder increments at the motor: position in counts (INTEGER32), velocity in
counts/s, torque in per mille of the motor's rated torque (0x6077 of 0x6076). The joint is
``gear_ratio`` motor revolutions per joint revolution away, turned by ``direction`` (+1 / -1:
the sign of counts per positive q) and shifted by ``zero_offset_counts`` (the count at q = 0):

    counts = zero_offset_counts + direction * q * counts_per_rad
    counts_per_rad = counts_per_rev * gear_ratio / (2 pi)
    tau_joint = direction * per_mille / 1000 * rated_torque_nm * gear_ratio

The reducer is taken as ideal (no efficiency or friction term): the joint torque is what the
motor delivers times the ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from app.exceptions import InvalidInput

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
INT16_MIN, INT16_MAX = -(2**15), 2**15 - 1


@dataclass(frozen=True)
class JointUnits:
    """One joint's drive units: counts_per_rev (encoder counts per motor revolution, after
    quadrature), gear_ratio (motor revolutions per joint revolution), direction (+1 or -1),
    zero_offset_counts (the count at q = 0), rated_torque_nm (the motor's rated torque)."""

    counts_per_rev: int
    gear_ratio: float
    direction: int
    zero_offset_counts: int
    rated_torque_nm: float

    def __post_init__(self):
        checks = (("counts_per_rev", isinstance(self.counts_per_rev, int)
                   and self.counts_per_rev > 0, "a positive integer"),
                  ("gear_ratio", _positive(self.gear_ratio), "a finite number > 0"),
                  ("direction", self.direction in (1, -1), "1 or -1"),
                  ("zero_offset_counts", isinstance(self.zero_offset_counts, int)
                   and INT32_MIN <= self.zero_offset_counts <= INT32_MAX, "an INTEGER32"),
                  ("rated_torque_nm", _positive(self.rated_torque_nm), "a finite number > 0"))
        for name, ok, allowed in checks:
            if not ok:
                raise InvalidInput(name, getattr(self, name), allowed)

    @property
    def counts_per_rad(self) -> float:
        """Encoder counts per radian of the joint."""
        return self.counts_per_rev * self.gear_ratio / (2.0 * math.pi)

    @property
    def nm_per_per_mille(self) -> float:
        """Joint torque [N·m] of one per mille of the motor's rated torque (unsigned)."""
        return self.rated_torque_nm * self.gear_ratio / 1000.0


def _positive(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


class DriveUnits:
    """The conversions for all joints at once; arrays (dof,) in, arrays (dof,) out."""

    def __init__(self, joints: Sequence[JointUnits], *,
                 counts_s_per_velocity_word: Sequence[float] | None = None):
        """``counts_s_per_velocity_word``: encoder counts/s of one unit of each drive's
        velocity words (0x606C; a drive profile's unit; default 1: counts/s)."""
        self.joints = tuple(joints)
        self._velocity_word = (np.ones(len(self.joints)) if counts_s_per_velocity_word is None
                               else np.asarray(counts_s_per_velocity_word, dtype=float))
        self._offset = np.array([j.zero_offset_counts for j in self.joints], dtype=float)
        self._counts_per_rad = np.array([j.direction * j.counts_per_rad for j in self.joints])
        self._nm_per_per_mille = np.array([j.direction * j.nm_per_per_mille
                                           for j in self.joints])

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def counts_per_rad(self) -> np.ndarray:
        """Encoder counts per radian of each joint (unsigned), (dof,)."""
        return np.abs(self._counts_per_rad)

    def counts_from_q(self, q) -> np.ndarray:
        """Joint angles [rad] -> position counts (int64, each within INTEGER32)."""
        counts = np.rint(self._offset + np.asarray(q, dtype=float) * self._counts_per_rad)
        _check_range("q", q, counts, INT32_MIN, INT32_MAX, "angles whose counts fit INTEGER32")
        return counts.astype(np.int64)

    def q_from_counts(self, counts) -> np.ndarray:
        """Position counts -> joint angles [rad]."""
        return (np.asarray(counts, dtype=float) - self._offset) / self._counts_per_rad

    def counts_s_from_qd(self, qd) -> np.ndarray:
        """Joint velocities [rad/s] -> counts/s (int64, each within INTEGER32)."""
        counts_s = np.rint(np.asarray(qd, dtype=float) * self._counts_per_rad)
        _check_range("qd", qd, counts_s, INT32_MIN, INT32_MAX,
                     "velocities whose counts/s fit INTEGER32")
        return counts_s.astype(np.int64)

    def qd_from_counts_s(self, counts_s) -> np.ndarray:
        """Velocity [counts/s] -> joint velocities [rad/s]."""
        return np.asarray(counts_s, dtype=float) / self._counts_per_rad

    def qd_from_velocity_words(self, words) -> np.ndarray:
        """Velocity words as the drives report them (0x606C) -> joint velocities [rad/s]."""
        return self.qd_from_counts_s(np.asarray(words, dtype=float) * self._velocity_word)

    def per_mille_from_tau(self, tau) -> np.ndarray:
        """Joint torques [N·m] -> per mille of rated motor torque (int64, within INTEGER16)."""
        per_mille = np.rint(np.asarray(tau, dtype=float) / self._nm_per_per_mille)
        _check_range("tau", tau, per_mille, INT16_MIN, INT16_MAX,
                     "torques whose per mille fit INTEGER16")
        return per_mille.astype(np.int64)

    def tau_from_per_mille(self, per_mille) -> np.ndarray:
        """Torque [per mille of rated] -> joint torques [N·m]."""
        return np.asarray(per_mille, dtype=float) * self._nm_per_per_mille


def _check_range(field, given, values, lo, hi, allowed) -> None:
    if not np.all((values >= lo) & (values <= hi)):          # NaN fails too
        raise InvalidInput(field, np.asarray(given).tolist(), allowed)
