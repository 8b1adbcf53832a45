"""The D-H parameters a mechanism error can perturb, and the error budget over them.

Every link ``i`` of a standard D-H chain has four parameters, in the order of ``KINDS``:
``theta`` (the joint angle q_i) [rad], ``d`` [m], ``a`` [m] and ``alpha`` (the twist) [rad].
A budget is an array ``(4, dof)``, one non-negative magnitude per parameter: the error itself in the
signed and exact modes, a standard deviation in the statistical ones. Flat parameter index
``k = kind * dof + i`` (kind-major) is used wherever the 4 x dof grid is flattened.
"""

from __future__ import annotations

from typing import NamedTuple
from collections.abc import Mapping

import numpy as np

from app.accuracy.inputs import check_magnitude
from app.exceptions import InvalidInput

KINDS = ("theta", "d", "a", "alpha")
ANGLE_KINDS = ("theta", "alpha")
LENGTH_KINDS = ("d", "a")


class Parameter(NamedTuple):
    """One D-H parameter: ``joint`` id, ``link`` index (1-based, as the D-H table), ``kind``."""

    joint: str
    link: int
    kind: str

    @property
    def unit(self) -> str:
        return "rad" if self.kind in ANGLE_KINDS else "m"


def parameters_of(joint_names: tuple[str, ...]) -> tuple[Parameter, ...]:
    """Every parameter of a chain in flat (kind-major) order: 4 * dof items."""
    return tuple(Parameter(name, i + 1, kind)
                 for kind in KINDS for i, name in enumerate(joint_names))


def budget_from(dof: int, *, length_error_m: float = 0.0, angle_error_rad: float = 0.0,
                per_parameter: np.ndarray | Mapping[str, object] | None = None) -> np.ndarray:
    """The error budget ``(4, dof)``: ``length_error_m`` on every d and a, ``angle_error_rad`` on
    every theta and alpha (the paper's uniform budget), replaced by ``per_parameter`` where given.

    ``per_parameter`` is either a full ``(4, dof)`` array (rows in ``KINDS`` order; rad and m), or
    a mapping from kind to a scalar or a ``(dof,)`` array; kinds it leaves out keep the uniform
    value. Every magnitude must be finite and >= 0.
    """
    check_magnitude("length_error_m", length_error_m)
    check_magnitude("angle_error_rad", angle_error_rad)
    budget = np.empty((len(KINDS), dof))
    for row, kind in enumerate(KINDS):
        budget[row] = angle_error_rad if kind in ANGLE_KINDS else length_error_m
    if per_parameter is None:
        return budget
    if isinstance(per_parameter, Mapping):
        for kind, value in per_parameter.items():
            if kind not in KINDS:
                raise InvalidInput("budget", kind, "a parameter kind: " + ", ".join(KINDS))
            budget[KINDS.index(kind)] = _magnitudes(f"budget.{kind}", value, (dof,))
        return budget
    return _magnitudes("budget", per_parameter, (len(KINDS), dof))


def _magnitudes(field: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    try:
        array = np.broadcast_to(np.asarray(value, dtype=float), shape).copy()
    except (TypeError, ValueError):
        raise InvalidInput(field, value, f"numbers broadcastable to shape {shape}") from None
    if not np.all(np.isfinite(array)) or np.any(array < 0):
        raise InvalidInput(field, value, "finite magnitudes >= 0 (rad for theta/alpha, m for d/a)")
    return array
