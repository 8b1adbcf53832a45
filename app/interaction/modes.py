"""Interaction modes and their parameters, per prescription: passive, transparent, assist, resist.

- ``passive``: the planned path, position-controlled (the console's original behaviour).
- ``transparent``: the robot carries itself (its links' gravity and its reducers' friction, from
  the model) and lets the arm move freely inside the ROM walls; ``weight_support`` 0..1 of the
  arm's own weight may be carried too (default 0).
- ``assist``: assist-as-needed, an impedance about the planned path whose stiffness per joint is
  ``assistance`` x the joint's full stiffness (the drive's torque limit at 10° of error); the
  assistance adapts from repetition to repetition from the tracking error with a forgetting
  factor (Emken, Benitez, Sideris, Bobrow & Reinkensmeyer 2007, IEEE Trans Robot 23:1221:
  a_{i+1} = f a_i + g e_i), bounded by the clinician's ``assist_max``.
- ``resist``: viscous (``resist_damping_nm_s_rad``) and elastic (``resist_stiffness_nm_rad``
  about the motion's start pose) resistance, inside the ROM walls; at the velocity cap and
  across the range it must stay within the supervisor's resistance limit.

In every mode but passive the supervisor bounds the interaction power (``power_max_w``) in place
of the tracking error; the ROM walls (``wall_ramp_deg``) stand before its protective stop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.exceptions import InvalidInput
from app.motion.samples import MODES

if TYPE_CHECKING:                    # types only
    from app.safety import SafetyLimits, Supervisor

FULL_ASSIST_ERROR_RAD = math.radians(10.0)   # full stiffness: the torque limit at this error
_DAMPING_RATIO = 0.7


@dataclass(frozen=True)
class ModeSettings:
    """One prescription's interaction mode and its parameters (validated on construction)."""

    mode: str = "passive"
    assist_max: float = 1.0
    assist_initial: float = 1.0
    forgetting_factor: float = 0.8
    learning_gain_per_deg: float = 0.07
    wait_max_s: float = 5.0
    wait_band_deg: float = 5.0
    resist_damping_nm_s_rad: float = 2.0
    resist_stiffness_nm_rad: float = 0.0
    weight_support: float = 0.0
    wall_ramp_deg: float = 1.5
    power_max_w: float = 15.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidInput("mode", self.mode, "one of " + ", ".join(MODES))
        ranges = {"assist_max": (0.0, 1.0), "assist_initial": (0.0, 1.0),
                  "forgetting_factor": (0.0, 1.0), "learning_gain_per_deg": (0.0, 1.0),
                  "wait_max_s": (0.0, 120.0), "wait_band_deg": (0.5, 30.0),
                  "resist_damping_nm_s_rad": (0.0, 50.0), "resist_stiffness_nm_rad": (0.0, 100.0),
                  "weight_support": (0.0, 1.0), "wall_ramp_deg": (0.25, 2.0),
                  "power_max_w": (0.1, 200.0)}
        for name, (lo, hi) in ranges.items():
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or not lo <= value <= hi):
                raise InvalidInput(name, value, f"a number from {lo:g} to {hi:g}")
        if self.assist_initial > self.assist_max:
            raise InvalidInput("assist_initial", self.assist_initial,
                               f"at most assist_max ({self.assist_max:g})")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> ModeSettings:
        """From a stored or posted mapping; an unknown key is refused naming it."""
        data = dict(data or {})
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise InvalidInput(f"interaction.{key}", data[key],
                                   "one of " + ", ".join(sorted(known)))
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def interactive(self) -> bool:
        return self.mode != "passive"

    def supervise(self, supervisor: Supervisor) -> None:
        """Set ``supervisor`` (an :class:`app.safety.Supervisor`) to this mode: in assist the
        robot may carry the arm's whole weight, in transparent and resist ``weight_support``
        of it."""
        supervisor.set_mode(self.mode, power_max_w=self.power_max_w,
                            weight_share=1.0 if self.mode == "assist" else self.weight_support)

    def check_resistance(self, limits: SafetyLimits, joint_names: Sequence[str]) -> None:
        """Resist mode: the viscous resistance at the velocity cap, plus the elastic one across
        the range, within the supervisor's resistance limit at every joint."""
        if self.mode != "resist":
            return
        worst = (self.resist_damping_nm_s_rad * limits.qd_max
                 + self.resist_stiffness_nm_rad * (limits.q_hi - limits.q_lo))
        over = np.flatnonzero(worst > limits.interaction_max)
        if len(over):
            j = int(over[0])
            raise InvalidInput("resist_damping_nm_s_rad", self.resist_damping_nm_s_rad,
                               f"a resistance whose torque at the velocity cap and across the "
                               f"range stays within {joint_names[j]}'s resistance limit "
                               f"{limits.interaction_max[j]:.2f} N·m (reaches "
                               f"{worst[j]:.2f} N·m)")


def full_stiffness(torque_limit_nm: ArrayLike) -> NDArray[np.float64]:
    """Each joint's stiffness at full assistance [N·m/rad]: its torque limit at 10° of error."""
    stiffness: NDArray[np.float64] = np.asarray(torque_limit_nm, float) / FULL_ASSIST_ERROR_RAD
    return stiffness


def damping_for(stiffness: ArrayLike, inertia_kg_m2: ArrayLike) -> NDArray[np.float64]:
    """A damping [N·m·s/rad] of ratio 0.7 for the stiffness on the joint's inertia."""
    damping: NDArray[np.float64] = 2.0 * _DAMPING_RATIO * np.sqrt(
        np.asarray(stiffness) * np.asarray(inertia_kg_m2))
    return damping
