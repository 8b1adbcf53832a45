"""Fitting an exercise into the patient's range, on request only, and always reported.

With a fit fraction f, each joint's band is the central f of its ROM limits. A joint whose
keyframes all lie in its band is left alone; otherwise its keyframes are moved as one block:
shifted by the least amount that brings them into the band, and scaled down about their lowest
value first when their span is wider than the band. Each change is reported with the joint's
range before and after.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from app.kinematics import Robot
from app.exceptions import InvalidInput
from app.trajectory.rom import RomProfile

_TOL_RAD = 1e-12


class FitChange(NamedTuple):
    """One joint moved into its band: ranges [anatomical deg] before and after, the scale."""

    joint: str
    before_deg: tuple[float, float]
    after_deg: tuple[float, float]
    scale: float

    def describe(self) -> str:
        return (f"fit: {self.joint} keyframes {self.before_deg[0]:.1f}..{self.before_deg[1]:.1f}"
                f" deg -> {self.after_deg[0]:.1f}..{self.after_deg[1]:.1f} deg"
                + (f" (scaled x{self.scale:.3f})" if self.scale < 1 else " (shifted)"))


def check_fraction(fraction: object, field: str = "fit_fraction") -> float:
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) \
            or not math.isfinite(fraction) or not 0 < fraction <= 1:
        raise InvalidInput(field, fraction, "a fraction > 0 and <= 1 of the patient's range")
    return float(fraction)


def fit_keyframes(robot: Robot, rom: RomProfile, q: np.ndarray, fraction: float
                  ) -> tuple[np.ndarray, list[FitChange]]:
    """Keyframes q (K, dof) [rad] -> fitted keyframes (K, dof) and the changes made."""
    fraction = check_fraction(fraction)
    anatomical = robot.anatomical_from_q(q)
    centre, half = (rom.lo + rom.hi) / 2, fraction * (rom.hi - rom.lo) / 2
    band_lo, band_hi = centre - half, centre + half
    k_lo, k_hi = anatomical.min(axis=0), anatomical.max(axis=0)
    changes = []
    for j in np.nonzero((k_lo < band_lo - _TOL_RAD) | (k_hi > band_hi + _TOL_RAD))[0]:
        span, width = k_hi[j] - k_lo[j], band_hi[j] - band_lo[j]
        scale = 1.0 if span <= width else width / span
        column = k_lo[j] + (anatomical[:, j] - k_lo[j]) * scale
        new_lo, new_hi = k_lo[j], k_lo[j] + span * scale
        shift = max(band_lo[j] - new_lo, 0.0) + min(band_hi[j] - new_hi, 0.0)
        anatomical[:, j] = column + shift
        changes.append(FitChange(robot.joint_names[j],
                                 (math.degrees(k_lo[j]), math.degrees(k_hi[j])),
                                 (math.degrees(new_lo + shift), math.degrees(new_hi + shift)),
                                 float(scale)))
    return robot.q_from_anatomical(anatomical), changes
