"""Closed-form inverse kinematics of shoulder-elbow-wrist exoskeleton arms.

Both robots share one structure: a spherical shoulder (joints 1-3, twists ±90°), the upper arm
along z2 (d3), the elbow (joint 4), the forearm along z4 (d5) and a wrist of two (exo6) or three
(exo7) intersecting axes, then the hand offset. The solution is geometric:

1. the wrist centre W follows from the hand pose and the hand offset;
2. |SW| fixes the elbow angle (law of cosines, two signs) and a circle of possible elbows E;
3. the elbow's place on that circle is the swivel angle (exo7, a free parameter) or is where the
   circle meets the constraint that the forearm be perpendicular to the wrist-flexion axis (exo6,
   up to two points);
4. S, E, W give the frame after joint 3, from which the shoulder angles follow (two branches);
5. the wrist angles follow from the remaining rotation (two branches for exo7, one for exo6).

One implementation serves one pose (Python floats, fast for a single call) and a batch (numpy
arrays of shape (N,), every branch a whole-array operation): the arithmetic is the same and only
the math namespace differs. Branches outside the device limits, or of a pose beyond reach, are
dropped (batch: marked invalid).

Singular poses: with the upper arm on axis 1 (shoulder axes 1 and 3 aligned) or the outer wrist
axes aligned, only the sum of the aligned angles is fixed and the first is taken from ``q_ref``
(else 0); within 1e-7 rad of a straight (or folded) elbow the bend is snapped to exactly 0 and the
elbow plane comes from the swivel angle (exo7) or from ``q_ref``'s swivel (exo6). exo6 is also
singular wherever its wrist-flexion axis lies in the plane of the arm, as at neutral forearm
rotation: the two elbow points merge (Jacobian rank 5) and the merged point is taken exactly.

Swivel angle: the elbow's angle on its circle about S->W, 0 where the elbow is lowest (nearest
-z), positive about S->W; for an arm pointing straight up or down, 0 is where the elbow lies
furthest along +x. It is read from the elbow axis, so it is defined with the elbow straight too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.exceptions import ModelFileError
from app.kinematics.chain import cos_sin, link_constants, origin, walk
from app.kinematics.model import RobotModel
from app.kinematics.vectors import (ArrayMath, Columns3, Component, MathNamespace, ScalarMath,
                                    Vec3, cross, dot, rotate_columns_x)

_EPS_SINGULAR = 1e-9
_EPS_REACH = 1e-10
_EPS_STRAIGHT = 1e-7
_EPS_FOLD = 1e-12
_TAU = 2.0 * math.pi
_LIMIT_TOL = 1e-9

Branch: TypeAlias = tuple[tuple[Component, ...], Component]
"""One IK branch: its joint angles (one component per joint) and whether it is valid."""


class IKBatch(NamedTuple):
    """Every branch for a batch of poses: q (N, B, dof) [rad], valid (N, B)."""

    q: NDArray[np.float64]
    valid: NDArray[np.bool_]


class ClosedFormIK:
    """The closed-form solver for one robot model (see the module docstring)."""

    def __init__(self, model: RobotModel, q_limits: NDArray[np.float64]):
        _check_structure(model)
        self.constants = link_constants(model.links)
        self.dof = len(model.links)
        self.d1, self.d3, self.d5 = model.links[0].d, model.links[2].d, model.links[4].d
        self.sigma = [sa for (_, _, _, sa) in self.constants]
        d_n, a_n, ca_n, sa_n = self.constants[-1]
        self.hand_offset = (a_n, d_n * sa_n, d_n * ca_n)
        self.wrist_axis = (0.0, sa_n, ca_n)           # z_{n-1} in the hand frame
        self.untwist_last = (ca_n, -sa_n)              # Rx(-alpha_n)
        self.untwist_3 = (self.constants[2][2], -self.constants[2][3])
        self.twist_4 = self.constants[3][2:]
        self.lo, self.hi = (row.tolist() for row in q_limits)

    # -- public entry points ------------------------------------------------------------------
    def solve_one(self, T: NDArray[np.float64], *, swivel: float | None,
                  q_ref: NDArray[np.float64] | None) -> NDArray[np.float64]:
        """T (4, 4) -> every valid solution (k, dof)."""
        rows = T.tolist()
        R = _rotation_columns(rows)
        p = (rows[0][3], rows[1][3], rows[2][3])
        ref = [0.0] * self.dof if q_ref is None else q_ref.tolist()
        found = [q for q, ok in self._branches(ScalarMath, R, p, swivel, ref) if ok]
        return np.array(found, dtype=float).reshape(-1, self.dof)

    def solve(self, T: NDArray[np.float64], *, swivel: NDArray[np.float64] | None,
              q_ref: NDArray[np.float64] | None) -> IKBatch:
        """T (N, 4, 4); swivel (N,) [rad] (7-DOF); q_ref (N, dof) or None -> IKBatch."""
        Tc = np.ascontiguousarray(np.moveaxis(T, 0, -1))           # (4, 4, N)
        R = _rotation_columns(Tc)
        p = (Tc[0, 3], Tc[1, 3], Tc[2, 3])
        n = T.shape[0]
        ref = [np.zeros(n)] * self.dof if q_ref is None else list(np.moveaxis(q_ref, -1, 0))
        branches = self._branches(ArrayMath, R, p, swivel, ref)
        q = np.stack([np.stack(np.broadcast_arrays(*qs), axis=-1) for qs, _ in branches],
                     axis=1)
        valid = np.stack([np.broadcast_to(ok, (n,)) for _, ok in branches], axis=1)
        return IKBatch(q=q, valid=valid)

    # -- the solution ---------------------------------------------------------------------------
    def _branches(self, xp: MathNamespace, R: Columns3, p: Vec3, swivel: Component,
                  ref: Sequence[Component]) -> list[Branch]:
        """Every branch as (q tuple, valid) for poses given as column tuples R, point p."""
        d3, d5 = self.d3, self.d5
        s1, s2, s3, s4 = self.sigma[:4]
        hx, hy, hz = self.hand_offset
        wrist = tuple(p[i] - (hx * R[0][i] + hy * R[1][i] + hz * R[2][i]) for i in range(3))
        sw = (wrist[0], wrist[1], wrist[2] - self.d1)
        dist2 = dot(sw, sw)
        dist = xp.sqrt(dist2)
        reach_ok = dist > 1e-12
        safe = xp.where(reach_ok, dist, 1.0)
        c4 = (d3 * d3 + d5 * d5 - dist2) / (2.0 * d3 * d5 * s3 * s4)
        reach_ok = reach_ok & (abs(c4) <= 1.0 + _EPS_REACH)
        c4 = xp.clip(c4, -1.0, 1.0)
        # Within 1e-7 rad of straight (or folded) the bend is below round-off: snap it to 0,
        # so the elbow sits on S->W and its plane comes from the swivel angle.
        sin4 = xp.sqrt(1.0 - c4 * c4)
        bent = sin4 >= _EPS_STRAIGHT
        theta4_abs = xp.atan2(xp.where(bent, sin4, 0.0), c4)
        along = (d3 * d3 - d5 * d5 + dist2) / (2.0 * safe)
        rho = xp.where(bent, xp.sqrt(xp.maximum(d3 * d3 - along * along, 0.0)), 0.0)
        n = (sw[0] / safe, sw[1] / safe, sw[2] / safe)
        centre = (along * n[0], along * n[1], self.d1 + along * n[2])
        u, v = circle_basis(xp, n)

        if self.dof == 7:
            elbow_angles = [(swivel, True)]
        else:
            elbow_angles = self._elbow_angles_exo6(xp, R, wrist, centre, rho, u, v, ref)
        hand = rotate_columns_x(R, *self.untwist_last)
        t4_abs_w, t4_abs_ok = self._wrap(xp, theta4_abs, 3)
        t4_neg_w, t4_neg_ok = self._wrap(xp, -theta4_abs, 3)

        out = []
        for phi, phi_ok in elbow_angles:
            if xp is ScalarMath and not (reach_ok and phi_ok):
                continue
            cphi, sphi = xp.cos(phi), xp.sin(phi)
            e = tuple(cphi * u[i] + sphi * v[i] for i in range(3))
            y3 = tuple(s3 * (along * n[i] + rho * e[i]) / d3 for i in range(3))   # s3 * z2
            m = cross(n, e)
            for b4, t4, t4_ok in ((1.0, t4_abs_w, t4_abs_ok), (-1.0, t4_neg_w, t4_neg_ok)):
                k = b4 * s3 * s4
                z3 = (k * m[0], k * m[1], k * m[2])
                x3 = cross(y3, z3)
                M3 = rotate_columns_x((x3, y3, z3), *self.untwist_3)
                arm_sol = self._euler3(xp, M3, s1, s2, ref[0])
                c, s = xp.cos(t4), xp.sin(t4)
                r4 = rotate_columns_x(
                    (tuple(c * x3[i] + s * y3[i] for i in range(3)),
                     tuple(c * y3[i] - s * x3[i] for i in range(3)), z3), *self.twist_4)
                # Mw = R4^T · hand, as columns; entry (1,0) and (1,1) are never used.
                Mw = ((dot(r4[0], hand[0]), dot(r4[1], hand[0]), dot(r4[2], hand[0])),
                      (None, None, dot(r4[2], hand[1])),
                      (dot(r4[0], hand[2]), dot(r4[1], hand[2]), dot(r4[2], hand[2])))
                if self.dof == 7:
                    wrist_sol: Sequence[tuple[Component, ...]] = self._euler3(
                        xp, Mw, self.sigma[4], self.sigma[5], ref[4])
                    wrist_ok = True
                else:
                    wrist_sol = [_euler2(xp, Mw, self.sigma[4])]
                    wrist_ok = abs(Mw[2][2]) < 1e-9
                base_ok = reach_ok & phi_ok & wrist_ok & t4_ok
                arms = [self._wrap_all(xp, angles, 0) for angles in arm_sol]
                hands = [self._wrap_all(xp, angles, 4) for angles in wrist_sol]
                for arm, arm_ok in arms:
                    for wr, wr_ok in hands:
                        out.append((arm + (t4,) + wr, base_ok & arm_ok & wr_ok))
        return out

    def _elbow_angles_exo6(self, xp: MathNamespace, R: Columns3, wrist: Vec3, centre: Vec3,
                           rho: Component, u: Vec3, v: Vec3,
                           ref: Sequence[Component]) -> list[tuple[Component, Component]]:
        """Where the elbow circle meets 'forearm perpendicular to the wrist axis' (<= 2)."""
        ax = self.wrist_axis
        w = tuple(ax[0] * R[0][i] + ax[1] * R[1][i] + ax[2] * R[2][i] for i in range(3))
        A, B = rho * dot(u, w), rho * dot(v, w)
        D = dot((wrist[0] - centre[0], wrist[1] - centre[1], wrist[2] - centre[2]), w)
        K = xp.hypot(A, B)
        degenerate = K < 1e-12
        ratio = D / xp.where(degenerate, 1.0, K)
        ok = abs(ratio) <= 1.0 + _EPS_REACH
        # At the fold (the two elbows merge: the wrist-flexion axis lies in the arm's plane, as
        # at neutral forearm rotation) acos loses half the digits; the merged root is exact.
        fold = abs(ratio) > 1.0 - _EPS_FOLD
        half = xp.where(fold, xp.where(ratio > 0.0, 0.0, math.pi),
                        xp.acos(xp.clip(ratio, -1.0, 1.0)))
        base = xp.atan2(B, A)
        angles = [base + half, base - half]
        if xp.any(degenerate):
            ref_swivel = self.swivel_of(np.stack(np.broadcast_arrays(*ref), axis=-1))
            ok = xp.where(degenerate, abs(D) < 1e-10, ok)
            angles = [xp.where(degenerate, ref_swivel, a) for a in angles]
        return [(a, ok) for a in angles]

    def _euler3(self, xp: MathNamespace, M: Columns3, sa: float, sb: float,
                ref: Component) -> list[Vec3]:
        """Solve M = Rz(a) Rx(sa·90°) Rz(b) Rx(sb·90°) Rz(c) (M as columns) -> 2 x (a, b, c).

        Branches: sin b >= 0 and sin b <= 0. Where sin b = 0 only a ± c is fixed; a = ref.
        """
        m02, m12, m22, m20, m21 = M[2][0], M[2][1], M[2][2], M[0][2], M[1][2]
        sb_abs = xp.hypot(m02, m12)
        cb = -sa * sb * m22
        sols = [(xp.atan2(sb * m12, sb * m02), xp.atan2(sb_abs, cb),
                 xp.atan2(-sa * m21, sa * m20)),
                (xp.atan2(-sb * m12, -sb * m02), xp.atan2(-sb_abs, cb),
                 xp.atan2(sa * m21, -sa * m20))]
        singular = sb_abs < _EPS_SINGULAR
        if xp.any(singular):
            a = xp.where(singular, ref, 0.0)
            b = xp.atan2(0.0 * cb, cb)
            # With sin b = 0: M = Rz(a) G Rz(c), G = Rx(sa·90°) Rz(b) Rx(sb·90°) is diagonal,
            # diag(cos b, -sa·sb, ·); so Rz(a)^T M has (0,0) = cos b · cos c, (1,0) = g1 · sin c.
            ca, sa_ = xp.cos(a), xp.sin(a)
            n00 = ca * M[0][0] + sa_ * M[0][1]
            n10 = -sa_ * M[0][0] + ca * M[0][1]
            c = xp.atan2(-sa * sb * n10, xp.where(cb >= 0.0, 1.0, -1.0) * n00)
            fixed = (a, b, c)
            sols = [tuple(xp.where(singular, f, s) for f, s in zip(fixed, sol)) for sol in sols]
        return sols

    def _wrap(self, xp: MathNamespace, q: Component, joint: int) -> tuple[Component, Component]:
        """Shift q by whole turns into joint's limits; (wrapped, within)."""
        (wrapped,), within = self._wrap_all(xp, (q,), joint)
        return wrapped, within

    def _wrap_all(self, xp: MathNamespace, angles: tuple[Component, ...],
                  first: int) -> tuple[tuple[Component, ...], Component]:
        """Shift angles of joints first, first+1, ... into their limits; (wrapped, all within)."""
        ok: Component = True
        out: list[Component] = []
        for q, lo, hi in zip(angles, self.lo[first:], self.hi[first:]):
            w = lo + (q - lo + _LIMIT_TOL) % _TAU - _LIMIT_TOL
            ok = ok & (w <= hi + _LIMIT_TOL)
            out.append(xp.clip(w, lo, hi))
        return tuple(out), ok

    def swivel_of(self, q: ArrayLike) -> NDArray[np.float64] | float:
        """Swivel angle [rad] of configurations q (..., dof) (or a per-joint list).

        Taken from the elbow axis z3, which defines the elbow plane even with the elbow straight:
        the elbow lies from the circle's centre along e = k (z3 x n), k = σ3 σ4 sign(sin q4)
        (sign(0) = +1), n the unit vector shoulder -> wrist.
        """
        q = np.asarray(q, dtype=float)
        c, s, batch = cos_sin(q)
        frames = walk(self.constants, c, s)
        shoulder, wrist = origin(frames[1], batch), origin(frames[5], batch)
        z3x, z3y, z3z = (np.broadcast_to(v, batch) for v in frames[3][2])
        z3 = (z3x, z3y, z3z)
        sw = tuple(np.moveaxis(wrist - shoulder, -1, 0))
        norm = np.sqrt(dot(sw, sw))
        n = tuple(v / norm for v in sw)
        k = self.sigma[2] * self.sigma[3] * np.where(np.sin(q[..., 3]) < 0.0, -1.0, 1.0)
        e = tuple(k * v for v in cross(z3, n))
        u, v = circle_basis(ArrayMath, n)
        out = np.arctan2(dot(e, v), dot(e, u))
        return float(out) if not batch else out


def _rotation_columns(T: Sequence[Sequence[Component]] | NDArray[np.float64]) -> Columns3:
    """The rotation block of T (4, 4) (nested lists, or an array (4, 4, N)) as its 3 columns."""
    x, y, z = (tuple(T[i][j] for i in range(3)) for j in range(3))
    return x, y, z


def _euler2(xp: MathNamespace, M: Columns3, sa: float) -> tuple[Component, Component]:
    """Solve M = Rz(a) Rx(sa·90°) Rz(b) (M as columns) -> (a, b); needs M[2][2] = 0."""
    return (xp.atan2(sa * M[2][0], -sa * M[2][1]), xp.atan2(sa * M[0][2], sa * M[1][2]))


def circle_basis(xp: MathNamespace, n: Vec3) -> tuple[Vec3, Vec3]:
    """Unit vectors u, v normal to the unit vector n: u toward -z (else +x), v = n x u."""
    u = (n[2] * n[0], n[2] * n[1], n[2] * n[2] - 1.0)        # -z minus its part along n
    norm = xp.sqrt(xp.maximum(1.0 - n[2] * n[2], 0.0))
    vertical = norm < 1e-6
    if xp.any(vertical):
        alt = (1.0 - n[0] * n[0], -n[0] * n[1], -n[0] * n[2])  # +x minus its part along n
        u = tuple(xp.where(vertical, a, b) for a, b in zip(alt, u))
        norm = xp.sqrt(dot(u, u))
    u = (u[0] / norm, u[1] / norm, u[2] / norm)
    return u, cross(n, u)


def _check_structure(model: RobotModel) -> None:
    """Refuse, naming the field, a D-H table outside the closed-form family."""
    links, n = model.links, len(model.links)
    zero = {(0, "a"), (1, "d"), (1, "a"), (2, "a"), (3, "d"), (3, "a"), (4, "a")}
    if n == 7:
        zero |= {(5, "d"), (5, "a")}
    for i, attr in sorted(zero):
        if abs(getattr(links[i], attr)) > 1e-12:
            raise ModelFileError(model.source, f"joints[{i}].{attr}",
                                 "must be 0 for the closed-form shoulder-elbow-wrist IK")
    for i in range(n - 1):
        if abs(abs(math.sin(links[i].alpha)) - 1.0) > 1e-12:
            raise ModelFileError(model.source, f"joints[{i}].alpha_deg",
                                 "must be ±90 for the closed-form shoulder-elbow-wrist IK")
    for i in (2, 4):
        if links[i].d <= 0:
            raise ModelFileError(model.source, f"joints[{i}].d",
                                 "must be a positive segment length")
