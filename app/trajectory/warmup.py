"""Warm-up (BRIEF §5): the first cycles stop short of the limits and widen to the full range.

Each warm-up cycle moves every joint's keyframes toward the cycle's first keyframe (where every
cycle starts and ends, so the motion stays continuous) until the joint's largest excursion from it
is ``margin`` degrees smaller, or nothing. The margin starts at ``start_deg`` and shrinks by
start_deg / cycles per cycle: ARTROMOT's 10 deg inside, widening 2 deg a cycle, full range after
5 cycles, is ``start_deg=10, cycles=5``.
"""

from __future__ import annotations

import math

import numpy as np

from app.exceptions import InvalidInput

MAX_CYCLES = 20
MAX_START_DEG = 45.0


def check_warm_up(cycles: object, start_deg: object) -> tuple[int, float]:
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 0 <= cycles <= MAX_CYCLES:
        raise InvalidInput("warm_up_cycles", cycles, f"a whole number 0..{MAX_CYCLES}")
    if isinstance(start_deg, bool) or not isinstance(start_deg, (int, float)) \
            or not math.isfinite(start_deg) or not 0 < start_deg <= MAX_START_DEG:
        raise InvalidInput("warm_up_start_deg", start_deg, f"> 0 and <= {MAX_START_DEG:g} deg")
    return cycles, float(start_deg)


def warm_up_margins_deg(cycles: int, start_deg: float) -> list[float]:
    """The margin of each warm-up cycle [deg]: start_deg, ..., start_deg / cycles."""
    return [start_deg * (cycles - k) / cycles for k in range(cycles)]


def warm_up_cycle(q_cycle: np.ndarray, margin_deg: float) -> np.ndarray:
    """One cycle's keyframes q (n, dof) [rad], home first -> the same cycle ``margin_deg``
    short of each joint's largest excursion from home."""
    home = q_cycle[0]
    deviation = q_cycle - home
    excursion = np.abs(deviation).max(axis=0)
    margin = math.radians(margin_deg)
    scale = np.divide(np.maximum(excursion - margin, 0.0), excursion,
                      out=np.ones_like(excursion), where=excursion > 0)
    cycle: np.ndarray = home + deviation * scale
    return cycle
