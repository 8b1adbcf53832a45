"""The general quintic: position, velocity and acceleration set at both ends of [0, T].

Derivation (ours; the paper's eq. 2.5 has typos). With s = t/T and the polynomial in s,
q(s) = b0 + b1 s + b2 s² + b3 s³ + b4 s⁴ + b5 s⁵, the start conditions give b0 = q0, b1 = v0 T,
b2 = a0 T²/2. The end conditions leave three linear equations in b3, b4, b5,

    b3 +  b4 +  b5 = h,           h  = q1 - q0 - v0 T - a0 T²/2
    3b3 + 4b4 + 5b5 = g,          g  = (v1 - v0 - a0 T) T
    6b3 + 12b4 + 20b5 = k,        k  = (a1 - a0) T²

whose solution is b3 = 10h - 4g + k/2, b4 = -15h + 7g - k, b5 = 6h - 3g + k/2 (in t:
m3 = b3/T³, ...). Rest to rest (v = a = 0) gives b = Δ·(0, 0, 0, 10, -15, 6): the textbook
θ0 + Δ(10s³ - 15s⁴ + 6s⁵). Working in s keeps the coefficients of one size whatever T is.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from app.exceptions import InvalidInput

# d/ds of sum b_i s^i: row i of these hold the factors that map b to the derivative's coefficients.
_D1 = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
_D2 = np.array([2.0, 6.0, 12.0, 20.0])


def quintic_coefficients(q0: ArrayLike, q1: ArrayLike, duration: ArrayLike, v0: ArrayLike = 0.0,
                         v1: ArrayLike = 0.0, a0: ArrayLike = 0.0, a1: ArrayLike = 0.0
                         ) -> np.ndarray:
    """Coefficients in normalised time s = t/T: arrays broadcast to (..., dof) -> (..., 6, dof).

    ``duration`` broadcasts against the leading axes (a scalar, or (..., 1)) and must be > 0.
    """
    T = np.asarray(duration, dtype=float)
    q0, q1, v0, v1, a0, a1 = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                                   for x in (q0, q1, v0, v1, a0, a1)))
    b1 = v0 * T
    b2 = 0.5 * a0 * T * T
    h = q1 - q0 - b1 - b2
    g = (v1 - v0 - a0 * T) * T
    k = (a1 - a0) * T * T
    b3 = 10.0 * h - 4.0 * g + 0.5 * k
    b4 = -15.0 * h + 7.0 * g - k
    b5 = 6.0 * h - 3.0 * g + 0.5 * k
    return np.stack([q0, b1, b2, b3, b4, b5], axis=-2)


def evaluate_normalised(b: np.ndarray, s: np.ndarray, duration: float
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One segment's (q, qd, qdd), each (n, dof), at normalised times s (n,), b (6, dof)."""
    powers = s[:, None] ** np.arange(6.0)                       # (n, 6)
    q = powers @ b
    qd = (powers[:, :5] @ (b[1:] * _D1[:, None])) / duration
    qdd = (powers[:, :4] @ (b[2:] * _D2[:, None])) / (duration * duration)
    return q, qd, qdd


class Quintic:
    """A quintic in joint space on [0, duration]; q0, q1, v0, v1, a0, a1 arrays (dof,) or scalars.

    ``at(t)`` -> (q, qd, qdd), each (n, dof), for t a scalar or (n,) in [0, duration] [s]
    (t outside is refused: the polynomial is not the motion there).
    """

    def __init__(self, q0: ArrayLike, q1: ArrayLike, duration: float, v0: ArrayLike = 0.0,
                 v1: ArrayLike = 0.0, a0: ArrayLike = 0.0, a1: ArrayLike = 0.0) -> None:
        values = {name: np.atleast_1d(np.asarray(x, dtype=float))
                  for name, x in (("q0", q0), ("q1", q1), ("v0", v0), ("v1", v1), ("a0", a0),
                                  ("a1", a1))}
        try:
            shape = np.broadcast_shapes(*(v.shape for v in values.values()))
        except ValueError:
            raise InvalidInput("q0, q1, v0, v1, a0, a1",
                               {k: v.shape for k, v in values.items()},
                               "scalars or arrays of one shape (dof,)") from None
        if len(shape) != 1:
            raise InvalidInput("q0", f"shape {shape}", "a scalar or a vector (dof,)")
        for name, value in values.items():
            if not np.all(np.isfinite(value)):
                raise InvalidInput(name, value.tolist(), "finite numbers")
        if not (np.isscalar(duration) or np.ndim(duration) == 0) or not np.isfinite(duration) \
                or float(duration) <= 0:
            raise InvalidInput("duration", duration, "a finite number of seconds > 0")
        self.duration = float(duration)
        self.dof = shape[0]
        q0_, q1_, v0_, v1_, a0_, a1_ = (np.broadcast_to(values[k], shape) for k in
                                        ("q0", "q1", "v0", "v1", "a0", "a1"))
        self.coefficients = quintic_coefficients(q0_, q1_, self.duration, v0_, v1_, a0_, a1_)

    def __repr__(self) -> str:
        return f"Quintic(dof={self.dof}, duration={self.duration})"

    def at(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise InvalidInput("t", f"shape {t.shape}", "a finite scalar or vector (n,) [s]")
        if t.size and (t.min() < 0.0 or t.max() > self.duration):
            raise InvalidInput("t", [float(t.min()), float(t.max())],
                               f"times within [0, {self.duration}] s")
        return evaluate_normalised(self.coefficients, t / self.duration, self.duration)
