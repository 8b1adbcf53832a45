"""ISB segment frames from markers (Wu et al. 2005), and the arm in the robot's base frame.

Thorax: origin at the incisura jugularis (IJ); Y from the midpoint of PX and T8 to the midpoint
of IJ and C7 (up); Z normal to the plane of IJ, C7 and that lower midpoint, pointing right; X
forward. The robot's base frame is thorax-aligned (x lateral = Z, y anterior = X, z up = Y), with
the shoulder centre where the robot's is.

The glenohumeral centre (GH) is found functionally: the elbow centre (the epicondyles' midpoint)
moves on a sphere about GH in the thorax frame, so GH is the least-squares sphere centre (its
radius the upper-arm length). When the elbow's path does not span enough of a sphere to fix a
centre (a motion in one plane), GH is placed below the acromion by the usual offset instead, and
the import says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

_GH_BELOW_ACROMION_M = 0.05      # our estimate when the sphere fit is not determined
_SPHERE_MIN_SPREAD = 0.02        # smallest singular value / largest of the elbow's spread
_SPHERE_RADIUS_M = (0.15, 0.6)    # a plausible upper arm


@dataclass(frozen=True, eq=False)
class ArmPaths:
    """The arm in thorax coordinates per frame (n, 3) [m], base-frame axes (x lateral,
    y anterior, z up), origin at GH: elbow and wrist centres, epicondyle and styloid axes
    (unit, lateral and radial), hand marker (or None)."""

    elbow: NDArray[np.float64]
    wrist: NDArray[np.float64]
    elbow_axis: NDArray[np.float64]
    radial_axis: NDArray[np.float64]
    hand: NDArray[np.float64] | None
    gh_method: str
    gh_thorax_m: NDArray[np.float64]


def thorax_rotation(ij: NDArray[np.float64], px: NDArray[np.float64], c7: NDArray[np.float64],
                    t8: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(n, 3) markers -> R_lab_base (n, 3, 3) with base axes as columns, and the origin IJ."""
    up = 0.5 * (ij + c7) - 0.5 * (px + t8)
    y = _unit(up)
    z = _unit(np.cross(c7 - ij, 0.5 * (px + t8) - ij))     # right, for IJ in front of C7
    x = np.cross(y, z)
    z = np.cross(x, y)
    return np.stack([z, x, y], axis=-1), ij


def arm_in_thorax(markers: dict[str, NDArray[np.float64]]) -> ArmPaths:
    """Role -> (n, 3) lab paths -> the arm about GH in thorax-aligned base axes."""
    R, origin = thorax_rotation(markers["sternum"], markers["xiphoid"], markers["c7"],
                                markers["t8"])

    def local(p: NDArray[np.float64]) -> NDArray[np.float64]:
        in_base: NDArray[np.float64] = np.einsum("nji,nj->ni", R, p - origin)
        return in_base

    elbow = 0.5 * (local(markers["elbow_lateral"]) + local(markers["elbow_medial"]))
    wrist = 0.5 * (local(markers["wrist_radial"]) + local(markers["wrist_ulnar"]))
    acromion = local(markers["acromion"])
    gh, method = _sphere_centre(elbow)
    if gh is None:
        gh = np.median(acromion, axis=0) - np.array([0.0, 0.0, _GH_BELOW_ACROMION_M])
        method = (f"{_GH_BELOW_ACROMION_M * 100:g} cm below the acromion (the elbow's path did "
                  "not fix a centre of rotation)")
    hand = local(markers["hand"]) - gh if "hand" in markers else None
    return ArmPaths(elbow=elbow - gh, wrist=wrist - gh,
                    elbow_axis=_unit(local(markers["elbow_lateral"])
                                     - local(markers["elbow_medial"])),
                    radial_axis=_unit(local(markers["wrist_radial"])
                                      - local(markers["wrist_ulnar"])),
                    hand=hand, gh_method=method, gh_thorax_m=gh)


def _sphere_centre(points: NDArray[np.float64]) -> tuple[NDArray[np.float64] | None, str]:
    """Least-squares sphere through points (n, 3): |p|² = 2 p·c + (r² - |c|²)."""
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if not spread[-1] > _SPHERE_MIN_SPREAD * spread[0]:
        return None, ""
    A = np.column_stack([2 * points, np.ones(len(points))])
    b = np.einsum("ni,ni->n", points, points)
    solution, *_ = np.linalg.lstsq(A, b, rcond=None)
    radius2 = solution[3] + solution[:3] @ solution[:3]
    lo, hi = _SPHERE_RADIUS_M
    if not (np.all(np.isfinite(solution)) and lo**2 <= radius2 <= hi**2):
        return None, ""
    centre = _geometric_sphere(points, solution[:3], float(np.sqrt(radius2)))
    return centre, "functional: the centre of the elbow's sphere in the thorax frame"


def _geometric_sphere(points: NDArray[np.float64], centre: NDArray[np.float64], radius: float,
                      iterations: int = 20) -> NDArray[np.float64]:
    """Gauss-Newton on the distances |p - c| - r: the algebraic fit is biased toward a
    smaller sphere by noise on a partial sphere, the geometric one is not (to first order)."""
    x = np.append(centre, radius)
    for _ in range(iterations):
        d = points - x[:3]
        dist = np.linalg.norm(d, axis=1)
        residual = dist - x[3]
        J = np.column_stack([-d / dist[:, None], -np.ones(len(points))])
        step, *_ = np.linalg.lstsq(J, -residual, rcond=None)
        x = x + step
        if not np.all(np.isfinite(x)) or np.abs(step).max() < 1e-9:
            break
    return x[:3] if np.all(np.isfinite(x)) else centre


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    unit: NDArray[np.float64] = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return unit
