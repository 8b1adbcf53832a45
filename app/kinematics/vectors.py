"""3-vectors as tuples of components, and one math namespace for floats, one for arrays.

The closed-form solvers are written once on component tuples; each component is a Python float
(one pose: no numpy call overhead) or an array of a batch shape (many poses at once).
"""

from __future__ import annotations

import math
from typing import Any, Protocol, TypeAlias

import numpy as np

# One component: a Python float (one pose) or an array of the batch shape (many poses). The
# solvers are written once over both; numpy's stubs cannot say "float in, float out; array in,
# array out" through a namespace chosen at run time, so a component's arithmetic is typed Any.
Component: TypeAlias = Any
Vec3: TypeAlias = tuple[Component, Component, Component]
Columns3: TypeAlias = tuple[Vec3, Vec3, Vec3]
"""A rotation as its three column vectors (x, y, z)."""


class MathNamespace(Protocol):
    """The math a solver runs on: the class :class:`ScalarMath` for one pose (Python floats),
    the class :class:`ArrayMath` for a batch (arrays, elementwise)."""

    def sqrt(self, x: Component, /) -> Component: ...
    def cos(self, x: Component, /) -> Component: ...
    def sin(self, x: Component, /) -> Component: ...
    def atan2(self, y: Component, x: Component, /) -> Component: ...
    def acos(self, x: Component, /) -> Component: ...
    def hypot(self, x: Component, y: Component, /) -> Component: ...
    def clip(self, x: Component, lo: Component, hi: Component, /) -> Component: ...
    def maximum(self, a: Component, b: Component, /) -> Component: ...
    def where(self, cond: Component, a: Component, b: Component, /) -> Component: ...
    def any(self, cond: Component, /) -> bool: ...


class ScalarMath:
    """Math on Python floats."""

    sqrt, cos, sin, atan2, acos, hypot = (math.sqrt, math.cos, math.sin, math.atan2, math.acos,
                                          math.hypot)

    @staticmethod
    def clip(x: float, lo: float, hi: float) -> float:
        return lo if x < lo else hi if x > hi else x

    @staticmethod
    def maximum(a: float, b: float) -> float:
        return a if a > b else b

    @staticmethod
    def where(cond: bool, a: float, b: float) -> float:
        return a if cond else b

    @staticmethod
    def any(cond: bool) -> bool:
        return bool(cond)


class ArrayMath:
    """Math on numpy arrays, elementwise."""

    sqrt, cos, sin, atan2, acos, hypot = (np.sqrt, np.cos, np.sin, np.arctan2, np.arccos,
                                          np.hypot)
    clip, maximum, where = staticmethod(np.clip), staticmethod(np.maximum), staticmethod(np.where)

    @staticmethod
    def any(cond: Component) -> bool:
        return bool(np.any(cond))



def dot(a: Vec3, b: Vec3) -> Component:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rotate_columns_x(R: Columns3, c: float, s: float) -> Columns3:
    """Columns of R · Rx(t) with cos t = c, sin t = s; exact swaps for the ±90° twists."""
    x, y, z = R
    if c == 0.0 and s in (1.0, -1.0):
        if s == 1.0:
            return x, z, tuple(-v for v in y)
        return x, tuple(-v for v in z), y
    if c == 1.0 and s == 0.0:
        return R
    return (x, tuple(c * a + s * b for a, b in zip(y, z)),
            tuple(c * b - s * a for a, b in zip(y, z)))
