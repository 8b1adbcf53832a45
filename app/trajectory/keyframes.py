"""Keyframes joined by quintic segments, continuous in position, velocity and acceleration.

At a through keyframe the velocity is the weighted harmonic mean of the two neighbouring
segments' mean slopes when they agree in sign (the Fritsch-Butland choice that keeps monotone data
monotone) and zero where the motion reverses; the acceleration is the curvature of the parabola
through the keyframe and its two neighbours, bounded by 2|Δ|/T² of each neighbouring move (zero
where the joint rests on either side). A stop
keyframe (and a dwell, which stops and waits) has zero velocity and acceleration, as do the first
and last keyframes. Both neighbouring segments share these values, so the joined motion is C2 by
construction. A segment whose end values would carry a joint beyond its two keyframes (a spline
overshoot) has those values halved, and after a few halvings zeroed, until it stays between
them: the motion never leaves the range spanned by consecutive keyframes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from app.exceptions import InvalidInput
from app.trajectory.extrema import quintic_extremes
from app.trajectory.piecewise import PiecewiseQuintic
from app.trajectory.quintic import quintic_coefficients

_OVERSHOOT_TOL_RAD = 1e-10
_HALVINGS = 8
_ACCELERATION_BOUND = 2.0


@dataclass(frozen=True, eq=False)
class Keyframe:
    """A pose to pass through: q (dof,) [rad]. ``stop``: come to rest here; ``dwell_s``: rest
    here this long (implies a stop). ``name`` labels it in reports."""

    q: np.ndarray
    stop: bool = False
    dwell_s: float = 0.0
    name: str = ""
    note: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        q = np.asarray(self.q, dtype=float)
        if q.ndim != 1 or not np.all(np.isfinite(q)):
            raise InvalidInput(f"keyframe {self.name or ''}.q".strip(), q.tolist(),
                               "a finite vector (dof,) [rad]")
        if not (np.isfinite(self.dwell_s) and self.dwell_s >= 0):
            raise InvalidInput(f"keyframe {self.name}.dwell_s", self.dwell_s,
                               "a finite time >= 0 s")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "stop", bool(self.stop or self.dwell_s > 0))


@dataclass(frozen=True, eq=False)
class KeyframeMotion:
    """Keyframes joined into a trajectory: arrival_s (K,) when each keyframe is reached,
    moving_s (K-1,) the duration of each move between them (dwells excluded)."""

    trajectory: PiecewiseQuintic
    keyframes: tuple[Keyframe, ...]
    arrival_s: np.ndarray
    moving_s: np.ndarray


def through_values(q: np.ndarray, moving_s: np.ndarray, stop: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (K, dof) at keyframes q (K, dof), moves moving_s (K-1,)."""
    v = np.zeros_like(q)
    a = np.zeros_like(q)
    if len(q) > 2:
        slope = np.diff(q, axis=0) / moving_s[:, None]
        s_in, s_out = slope[:-1], slope[1:]
        h_in, h_out = moving_s[:-1, None], moving_s[1:, None]
        w_in, w_out = 2.0 * h_out + h_in, h_out + 2.0 * h_in
        same_sign = s_in * s_out > 0.0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            harmonic = (w_in + w_out) / (w_in / s_in + w_out / s_out)
        v[1:-1] = np.where(same_sign, harmonic, 0.0)
        # Bounded by each neighbouring move's own scale |Δ|/T², so that a joint that barely
        # moves on one side (or rests) gets next to no acceleration there.
        bound = _ACCELERATION_BOUND * np.minimum(np.abs(s_in) / h_in, np.abs(s_out) / h_out)
        a[1:-1] = np.clip(2.0 * (s_out - s_in) / (h_in + h_out), -bound, bound)
        v[stop], a[stop] = 0.0, 0.0
        v[[0, -1]], a[[0, -1]] = 0.0, 0.0
    return v, a


def segment_coefficients(q: np.ndarray, moving_s: np.ndarray, v: np.ndarray, a: np.ndarray
                         ) -> np.ndarray:
    """(S, 6, dof) coefficients of the moves between consecutive keyframes."""
    return quintic_coefficients(q[:-1], q[1:], moving_s[:, None], v[:-1], v[1:], a[:-1], a[1:])


def remove_overshoot(q: np.ndarray, moving_s: np.ndarray, v: np.ndarray, a: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Shrink keyframe velocities/accelerations until no move leaves its two keyframes' range.

    Returns v, a and the moves' largest |qd| and |qdd| (S, dof) with them.
    """
    v, a = v.copy(), a.copy()
    lower = np.minimum(q[:-1], q[1:]) - _OVERSHOOT_TOL_RAD
    upper = np.maximum(q[:-1], q[1:]) + _OVERSHOOT_TOL_RAD
    for halving in range(_HALVINGS + 1):
        q_min, q_max, speed, acceleration = quintic_extremes(
            segment_coefficients(q, moving_s, v, a), moving_s)
        over = (q_min < lower) | (q_max > upper)
        if not over.any() or halving == _HALVINGS:
            break
        shrink = np.zeros_like(v, dtype=bool)
        shrink[:-1] |= over
        shrink[1:] |= over
        factor = 0.5 if halving < _HALVINGS - 1 else 0.0
        v[shrink] *= factor
        a[shrink] *= factor
    return v, a, (speed, acceleration)


def join(q: np.ndarray, moving_s: np.ndarray, stop: np.ndarray, dwell_s: np.ndarray, *,
         v: np.ndarray | None = None, a: np.ndarray | None = None
         ) -> tuple[PiecewiseQuintic, np.ndarray]:
    """Join keyframes q (K, dof) by moves moving_s (K-1,), dwelling dwell_s (K,) at inner stops.

    With v and a (K, dof) given they are used as they are (no overshoot removal: the caller
    owns them). Returns the trajectory and each keyframe's arrival time (K,) [s].
    """
    if v is None or a is None:
        v, a, _ = remove_overshoot(q, moving_s, *through_values(q, moving_s, stop))
    moves = segment_coefficients(q, moving_s, v, a)
    dwell = dwell_s.copy()
    dwell[[0, -1]] = 0.0                   # the motion starts and ends at rest anyway
    inner = np.nonzero(dwell[1:-1] > 0)[0] + 1
    if inner.size == 0:
        durations, coefficients = moving_s, moves
    else:
        held = np.zeros((inner.size, 6, q.shape[1]))
        held[:, 0] = q[inner]
        # A dwell at keyframe k follows the move that arrives there (move k - 1).
        durations = np.insert(moving_s, inner, dwell[inner])
        coefficients = np.insert(moves, inner, held, axis=0)
    arrival = np.concatenate([[0.0], np.cumsum(moving_s + dwell[:-1])])
    return PiecewiseQuintic(durations, coefficients), arrival


def keyframe_motion(keyframes: list[Keyframe] | tuple[Keyframe, ...], moving_s: ArrayLike, *,
                    velocities: ArrayLike | None = None, accelerations: ArrayLike | None = None
                    ) -> KeyframeMotion:
    """Join keyframes by moves of the given durations (K-1,) [s], C2 throughout.

    ``velocities``/``accelerations`` (K, dof) override the planner's through values (for
    studying a spline; a validated plan never needs them).
    """
    keyframes = tuple(keyframes)
    if len(keyframes) < 2:
        raise InvalidInput("keyframes", len(keyframes), "at least 2 keyframes")
    q = np.stack([k.q for k in keyframes])
    moving_s = np.asarray(moving_s, dtype=float)
    if moving_s.shape != (len(keyframes) - 1,) or not np.all(np.isfinite(moving_s)) \
            or np.any(moving_s <= 0):
        raise InvalidInput("moving_s", moving_s.tolist(),
                           f"{len(keyframes) - 1} finite durations > 0 s")
    stop = np.array([k.stop for k in keyframes])
    dwell = np.array([k.dwell_s for k in keyframes])
    given = [None if x is None else np.asarray(x, dtype=float).reshape(q.shape)
             for x in (velocities, accelerations)]
    if (given[0] is None) != (given[1] is None):
        raise InvalidInput("velocities, accelerations", "only one given", "both or neither")
    trajectory, arrival = join(q, moving_s, stop, dwell, v=given[0], a=given[1])
    return KeyframeMotion(trajectory, keyframes, arrival, moving_s)
