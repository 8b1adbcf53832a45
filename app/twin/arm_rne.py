"""The patient arm's recursive Newton-Euler, compiled: the twin's interaction-torque sensor.

MuJoCo's own route (``mj_kinematics``, ``mj_comPos``, ``mj_comVel``, ``mj_rne`` on the arm-only
model) computes what a general model needs: every frame, geom and site, composite inertias, the
motion subspaces. A bare chain of hinges needs far less: per body its rotation and origin, its
angular velocity and acceleration, the acceleration of its centre of mass, the resulting force
and moment, summed down the tree and projected on each joint axis. :func:`chain_table` reads the
arm model's bodies once (MuJoCo's compiled body frames, inertial frames, masses and gravity, so
the numbers are the model's); :func:`rne_rows` evaluates ``M(q) qdd + c(q, qd) + g(q)`` for rows
of samples at about a quarter of MuJoCo's cost. It equals ``mj_rne`` to rounding (1e-12, tested
against ``mj_inverse``); every path that measures the interaction torque (the tick-by-tick read
and the compiled block) calls this one function, so they agree bit for bit.
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np
from numba import types

# One row per body: parent, joint's qpos index (-1: none), body position in the parent (3),
# body rotation in the parent (3x3 row-major), centre of mass in the body (3), principal inertia
# frame in the body (3x3), mass, principal inertia (3). Row 0 (the world) holds the gravity.
_PARENT, _JOINT, _POS, _ROT, _IPOS, _IROT, _MASS, _INERTIA = 0, 1, 2, 5, 14, 17, 26, 27
COLUMNS = 30


def chain_table(model) -> np.ndarray:
    """The (nbody, :data:`COLUMNS`) table of a compiled MuJoCo chain whose joints are hinges
    about their body's z axis at its origin (qpos = the angle), at most one a body, no
    armature: :class:`ValueError` otherwise."""
    if model.nq != model.nv or model.dof_armature.any():
        raise ValueError("the arm model must be a chain of hinges without armature")
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    table = np.zeros((model.nbody, COLUMNS))
    table[0, _POS:_POS + 3] = model.opt.gravity
    table[:, _JOINT] = -1
    for b in range(1, model.nbody):
        row = table[b]
        row[_PARENT] = model.body_parentid[b]
        if model.body_jntnum[b] > 1:
            raise ValueError(f"body {b} has {model.body_jntnum[b]} joints; one at most")
        if model.body_jntnum[b] == 1:
            j = model.body_jntadr[b]
            if (model.jnt_type[j] != hinge or not np.array_equal(model.jnt_axis[j], (0, 0, 1))
                    or np.any(model.jnt_pos[j]) or model.qpos0[model.jnt_qposadr[j]] != 0):
                raise ValueError(f"joint {j} must be a hinge about z at its body's origin")
            row[_JOINT] = model.jnt_qposadr[j]
        row[_POS:_POS + 3] = model.body_pos[b]
        row[_ROT:_ROT + 9] = _rotation(model.body_quat[b])
        row[_IPOS:_IPOS + 3] = model.body_ipos[b]
        row[_IROT:_IROT + 9] = _rotation(model.body_iquat[b])
        row[_MASS] = model.body_mass[b]
        row[_INERTIA:_INERTIA + 3] = model.body_inertia[b]
    return table


def _rotation(quat) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out


_mat = types.float64[:, ::1]


@numba.njit(cache=True)
def _motion_acc(a0, al, w, rx, ry, rz, out):          # pragma: no cover - compiled
    # a0 + al x r + w x (w x r): the acceleration of a point r off a moving frame's origin
    wrx = w[1] * rz - w[2] * ry
    wry = w[2] * rx - w[0] * rz
    wrz = w[0] * ry - w[1] * rx
    out[0] = a0[0] + (al[1] * rz - al[2] * ry) + (w[1] * wrz - w[2] * wry)
    out[1] = a0[1] + (al[2] * rx - al[0] * rz) + (w[2] * wrx - w[0] * wrz)
    out[2] = a0[2] + (al[0] * ry - al[1] * rx) + (w[0] * wry - w[1] * wrx)


@numba.njit(cache=True)
def _inertia_times(ri, inertia, vx, vy, vz):          # pragma: no cover - compiled
    # ri diag(inertia) ri^T v: the body's inertia about its centre of mass, in world axes,
    # times v (ri: the principal axes in the world)
    s0 = (ri[0, 0] * vx + ri[1, 0] * vy + ri[2, 0] * vz) * inertia[0]
    s1 = (ri[0, 1] * vx + ri[1, 1] * vy + ri[2, 1] * vz) * inertia[1]
    s2 = (ri[0, 2] * vx + ri[1, 2] * vy + ri[2, 2] * vz) * inertia[2]
    return (ri[0, 0] * s0 + ri[0, 1] * s1 + ri[0, 2] * s2,
            ri[1, 0] * s0 + ri[1, 1] * s1 + ri[1, 2] * s2,
            ri[2, 0] * s0 + ri[2, 1] * s1 + ri[2, 2] * s2)



@numba.njit(cache=True, inline="always")
def _bodies(chain):                                   # pragma: no cover - compiled
    # per body: its parent, its joint's qpos index (-1: none), whether it has mass or inertia
    # (a body without either adds nothing, exactly: its dynamics are skipped)
    nb = chain.shape[0]
    parent = np.empty(nb, np.int64)
    joint = np.empty(nb, np.int64)
    massive = np.empty(nb, np.bool_)
    for b in range(nb):
        parent[b], joint[b] = int(chain[b, _PARENT]), int(chain[b, _JOINT])
        massive[b] = (chain[b, _MASS] != 0.0 or chain[b, _INERTIA] != 0.0
                      or chain[b, _INERTIA + 1] != 0.0 or chain[b, _INERTIA + 2] != 0.0)
    return parent, joint, massive


@numba.njit(cache=True)
def _base(rot, x, f, mo):                             # pragma: no cover - compiled
    # the world body: at the origin, unrotated, carrying nothing yet
    for a in range(3):
        for c in range(3):
            rot[0, a, c] = 1.0 if a == c else 0.0
        x[0, a] = 0.0
        f[0, a] = 0.0
        mo[0, a] = 0.0


@numba.njit(cache=True)
def _keep_frame(r0, rot, b):                          # pragma: no cover - compiled
    # a body without a joint: its frame is the one before the (absent) turn
    for a in range(3):
        for c in range(3):
            rot[b, a, c] = r0[a, c]


@numba.njit(cache=True)
def _no_load(f, mo, b):                               # pragma: no cover - compiled
    # a body without mass or inertia carries nothing
    for a in range(3):
        f[b, a] = 0.0
        mo[b, a] = 0.0


@numba.njit(cache=True, inline="always")
def _place(chain, b, p, rot, x, r0):                  # pragma: no cover - compiled
    # body b's frame before its joint turns, r0 = rot[p] R_b, and its origin x[b]
    for a in range(3):
        for c in range(3):
            r0[a, c] = (rot[p, a, 0] * chain[b, _ROT + c]
                        + rot[p, a, 1] * chain[b, _ROT + 3 + c]
                        + rot[p, a, 2] * chain[b, _ROT + 6 + c])
        x[b, a] = x[p, a] + (rot[p, a, 0] * chain[b, _POS] + rot[p, a, 1]
                             * chain[b, _POS + 1] + rot[p, a, 2] * chain[b, _POS + 2])


@numba.njit(cache=True, inline="always")
def _turn(r0, angle, rot, b):                         # pragma: no cover - compiled
    # rot[b] = r0 Rz(angle): the hinge about the body's z axis
    cj, sj = np.cos(angle), np.sin(angle)
    for a in range(3):
        rot[b, a, 0] = cj * r0[a, 0] + sj * r0[a, 1]
        rot[b, a, 1] = cj * r0[a, 1] - sj * r0[a, 0]
        rot[b, a, 2] = r0[a, 2]


@numba.njit(cache=True, inline="always")
def _com_offset(chain, b, rot):                       # pragma: no cover - compiled
    # the centre of mass from the body's origin, in world axes
    return ((rot[b, 0, 0] * chain[b, _IPOS] + rot[b, 0, 1] * chain[b, _IPOS + 1]
             + rot[b, 0, 2] * chain[b, _IPOS + 2]),
            (rot[b, 1, 0] * chain[b, _IPOS] + rot[b, 1, 1] * chain[b, _IPOS + 1]
             + rot[b, 1, 2] * chain[b, _IPOS + 2]),
            (rot[b, 2, 0] * chain[b, _IPOS] + rot[b, 2, 1] * chain[b, _IPOS + 1]
             + rot[b, 2, 2] * chain[b, _IPOS + 2]))


@numba.njit(cache=True, inline="always")
def _down_the_tree(parent, joint, rot, x, f, mo, out, i):   # pragma: no cover - compiled
    # each joint carries its subtree's force and moment, projected on its axis, into out[i]
    for b in range(parent.shape[0] - 1, 0, -1):
        j = joint[b]
        if j >= 0:
            zx, zy, zz = rot[b, 0, 2], rot[b, 1, 2], rot[b, 2, 2]
            xb0, xb1, xb2 = x[b, 0], x[b, 1], x[b, 2]
            m0 = mo[b, 0] - (xb1 * f[b, 2] - xb2 * f[b, 1])
            m1 = mo[b, 1] - (xb2 * f[b, 0] - xb0 * f[b, 2])
            m2 = mo[b, 2] - (xb0 * f[b, 1] - xb1 * f[b, 0])
            out[i, j] = zx * m0 + zy * m1 + zz * m2
        p = parent[b]
        for a in range(3):
            f[p, a] += f[b, a]
            mo[p, a] += mo[b, a]



@numba.njit(types.void(_mat, _mat, _mat, _mat, _mat), cache=True)
def rne_rows(chain, q, qd, qdd, out):                 # pragma: no cover - compiled
    """Per row i of q, qd, qdd ((n, dof) [rad, rad/s, rad/s²]): ``M(q) qdd + c(q, qd) + g(q)``
    of the ``chain`` (:func:`chain_table`) into ``out[i]`` (dof,) [N·m]."""
    nb = chain.shape[0]
    rot = np.empty((nb, 3, 3))
    x = np.empty((nb, 3))
    w = np.empty((nb, 3))
    al = np.empty((nb, 3))
    acc = np.empty((nb, 3))
    f = np.empty((nb, 3))
    mo = np.empty((nb, 3))
    r0 = np.empty((3, 3))
    ri = np.empty((3, 3))
    v = np.empty(3)
    parent, joint, massive = _bodies(chain)
    for i in range(q.shape[0]):
        _base(rot, x, f, mo)
        for a in range(3):
            w[0, a] = 0.0
            al[0, a] = 0.0
            acc[0, a] = -chain[0, _POS + a]        # gravity as the base's acceleration
        for b in range(1, nb):
            p, j = parent[b], joint[b]
            _place(chain, b, p, rot, x, r0)
            # the origin's acceleration, carried by the parent's motion
            rx, ry, rz = x[b, 0] - x[p, 0], x[b, 1] - x[p, 1], x[b, 2] - x[p, 2]
            _motion_acc(acc[p], al[p], w[p], rx, ry, rz, acc[b])
            if j >= 0:
                zx, zy, zz = r0[0, 2], r0[1, 2], r0[2, 2]
                _turn(r0, q[i, j], rot, b)
                u = qd[i, j]
                wx, wy, wz = w[p, 0], w[p, 1], w[p, 2]
                w[b, 0], w[b, 1], w[b, 2] = wx + u * zx, wy + u * zy, wz + u * zz
                # d/dt (u z) = udot z + u (w_parent x z)
                ud = qdd[i, j]
                al[b, 0] = al[p, 0] + ud * zx + u * (wy * zz - wz * zy)
                al[b, 1] = al[p, 1] + ud * zy + u * (wz * zx - wx * zz)
                al[b, 2] = al[p, 2] + ud * zz + u * (wx * zy - wy * zx)
            else:
                _keep_frame(r0, rot, b)
                for a in range(3):
                    w[b, a] = w[p, a]
                    al[b, a] = al[p, a]
            if not massive[b]:
                _no_load(f, mo, b)
                continue
            # the centre of mass: its acceleration, the force and the moment about the world
            # origin that move it
            dx, dy, dz = _com_offset(chain, b, rot)
            _motion_acc(acc[b], al[b], w[b], dx, dy, dz, v)
            m = chain[b, _MASS]
            fx, fy, fz = m * v[0], m * v[1], m * v[2]
            for a in range(3):
                for c in range(3):
                    ri[a, c] = (rot[b, a, 0] * chain[b, _IROT + c]
                                + rot[b, a, 1] * chain[b, _IROT + 3 + c]
                                + rot[b, a, 2] * chain[b, _IROT + 6 + c])
            inertia = chain[b, _INERTIA:_INERTIA + 3]
            iw = _inertia_times(ri, inertia, w[b, 0], w[b, 1], w[b, 2])
            ia = _inertia_times(ri, inertia, al[b, 0], al[b, 1], al[b, 2])
            cx, cy, cz = x[b, 0] + dx, x[b, 1] + dy, x[b, 2] + dz
            wb0, wb1, wb2 = w[b, 0], w[b, 1], w[b, 2]
            f[b, 0], f[b, 1], f[b, 2] = fx, fy, fz
            mo[b, 0] = ia[0] + (wb1 * iw[2] - wb2 * iw[1]) + (cy * fz - cz * fy)
            mo[b, 1] = ia[1] + (wb2 * iw[0] - wb0 * iw[2]) + (cz * fx - cx * fz)
            mo[b, 2] = ia[2] + (wb0 * iw[1] - wb1 * iw[0]) + (cx * fy - cy * fx)
        _down_the_tree(parent, joint, rot, x, f, mo, out, i)


@numba.njit(types.void(_mat, _mat, _mat), cache=True)
def gravity_rows(chain, q, out):                      # pragma: no cover - compiled
    """Per row i of q ((n, dof) [rad]): ``g(q)`` of the ``chain``, the arm held still, into
    ``out[i]`` (dof,) [N·m]. :func:`rne_rows` with zero velocity and acceleration, the same
    operations less those that add exact zeros (no motion: every body accelerates as minus
    gravity), so the same numbers (tested) at a fraction of the cost: the supervisor's arm
    weight."""
    nb = chain.shape[0]
    rot = np.empty((nb, 3, 3))
    x = np.empty((nb, 3))
    f = np.empty((nb, 3))
    mo = np.empty((nb, 3))
    r0 = np.empty((3, 3))
    parent, joint, massive = _bodies(chain)
    g0, g1, g2 = -chain[0, _POS], -chain[0, _POS + 1], -chain[0, _POS + 2]
    for i in range(q.shape[0]):
        _base(rot, x, f, mo)
        for b in range(1, nb):
            p, j = parent[b], joint[b]
            _place(chain, b, p, rot, x, r0)
            if j >= 0:
                _turn(r0, q[i, j], rot, b)
            else:
                _keep_frame(r0, rot, b)
            if not massive[b]:
                _no_load(f, mo, b)
                continue
            dx, dy, dz = _com_offset(chain, b, rot)
            m = chain[b, _MASS]
            fx, fy, fz = m * g0, m * g1, m * g2
            cx, cy, cz = x[b, 0] + dx, x[b, 1] + dy, x[b, 2] + dz
            f[b, 0], f[b, 1], f[b, 2] = fx, fy, fz
            mo[b, 0] = cy * fz - cz * fy
            mo[b, 1] = cz * fx - cx * fz
            mo[b, 2] = cx * fy - cy * fx
        _down_the_tree(parent, joint, rot, x, f, mo, out, i)
