"""The arm's drawing as plain arrays: node poses from the D-H chain, link and segment ends, tube
meshes, ROM arcs. Pure numpy; lengths [m], angles [rad]; quaternions (w, x, y, z), as Viser
and MuJoCo order them.

The scene is a tree named after the chain: node i (joint i's id) carries frame i, and its pose
relative to its parent (frame i-1) is ``T_{i-1,i}(q_i) = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``,
so composing the local poses from the root gives ``robot.frames(q)`` exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.kinematics import DHLink


Mesh: TypeAlias = tuple[NDArray[np.float32], NDArray[np.uint32]]
"""A triangle mesh: vertices (v, 3) float32 [m], faces (f, 3) uint32 (indices of vertices)."""


class LinkShape(NamedTuple):
    """Link i drawn in frame i: the polyline from frame i-1's origin to frame i's (``points``,
    (k, 3), zero-length pieces dropped) and the patient segment it carries, if any."""

    points: NDArray[np.float64]
    segment: str | None


def wxyz_from_matrix(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) (w, x, y, z), w >= 0."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # Each of the four candidates is accurate where its magnitude is largest (Shepperd).
    cand = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                     1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=-1)
    best = np.argmax(cand, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(cand, best[..., None], -1)[..., 0], 1e-300)) * 2
    d21, d02, d10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], \
        R[..., 1, 0] - R[..., 0, 1]
    s21, s02, s10 = R[..., 2, 1] + R[..., 1, 2], R[..., 0, 2] + R[..., 2, 0], \
        R[..., 1, 0] + R[..., 0, 1]
    q = np.choose(best[..., None], [
        np.stack([s / 4, d21 / s, d02 / s, d10 / s], -1),
        np.stack([d21 / s, s / 4, s10 / s, s02 / s], -1),
        np.stack([d02 / s, s10 / s, s / 4, s21 / s], -1),
        np.stack([d10 / s, s02 / s, s21 / s, s / 4], -1)])
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    wxyz: NDArray[np.float64] = np.where(q[..., :1] < 0, -q, q)
    return wxyz


def matrix_from_wxyz(wxyz: ArrayLike) -> NDArray[np.float64]:
    """Quaternions (..., 4) (w, x, y, z) -> rotation matrices (..., 3, 3)."""
    w, x, y, z = np.moveaxis(np.asarray(wxyz, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def pose_matrix(wxyz: ArrayLike, position: ArrayLike) -> NDArray[np.float64]:
    """(4,) quaternion and (3,) position -> the 4x4 homogeneous transform."""
    T = np.eye(4)
    T[:3, :3] = matrix_from_wxyz(wxyz)
    T[:3, 3] = position
    return T


def local_poses(T_base_frames: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``robot.frames(q)`` (..., n + 1, 4, 4) -> each frame relative to the one before it, as
    (wxyz (..., n, 4), position (..., n, 3)): the poses of the scene's joint nodes."""
    T = np.asarray(T_base_frames, dtype=float)
    R_prev, p_prev = T[..., :-1, :3, :3], T[..., :-1, :3, 3]
    R_rel = np.swapaxes(R_prev, -1, -2) @ T[..., 1:, :3, :3]
    p_rel = np.einsum("...ji,...j->...i", R_prev, T[..., 1:, :3, 3] - p_prev)
    return wxyz_from_matrix(R_rel), p_rel


def link_shapes(links: Sequence[DHLink]) -> list[LinkShape]:
    """Each D-H link (``robot.model.links``) drawn in its own frame i: frame i-1's origin is at
    ``-Rx(alpha)^T (a, 0, d)``, the point after ``Tz(d)`` at ``(-a, 0, 0)``, frame i's at 0."""
    shapes = []
    for link in links:
        ca, sa = np.cos(link.alpha), np.sin(link.alpha)
        start = -np.array([link.a, sa * link.d, ca * link.d])
        corner = np.array([-link.a, 0.0, 0.0])
        points = [start]
        for p in (corner, np.zeros(3)):
            if np.linalg.norm(p - points[-1]) > 1e-9:
                points.append(p)
        shapes.append(LinkShape(np.array(points), link.d_segment or link.a_segment))
    return shapes


def tube_mesh(points: ArrayLike, radius: float, *, sides: int = 10) -> Mesh:
    """A closed tube along the polyline ``points`` (k >= 2, 3) -> (vertices (v, 3) float32,
    faces (f, 3) uint32): one capped cylinder per piece. Every line of the scene is one: opaque
    meshes are what software-rendered WebGL draws cheapest."""
    path = np.asarray(points, dtype=float)
    path = path[np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])]
    vertices: list[NDArray[np.float64]] = []
    faces: list[NDArray[np.intp]] = []
    angle = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    for p0, p1 in zip(path[:-1], path[1:]):
        axis = (p1 - p0) / np.linalg.norm(p1 - p0)
        helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
        u = np.cross(axis, helper)
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        ring = radius * (np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * v)
        base = sum(len(x) for x in vertices)
        vertices.append(np.vstack([p0 + ring, p1 + ring, p0, p1]))
        i = np.arange(sides)
        j = (i + 1) % sides
        c0, c1 = base + 2 * sides, base + 2 * sides + 1
        faces.append(np.concatenate([
            np.stack([base + i, base + j, base + sides + i], -1),
            np.stack([base + j, base + sides + j, base + sides + i], -1),
            np.stack([np.full(sides, c0), base + j, base + i], -1),
            np.stack([np.full(sides, c1), base + sides + i, base + sides + j], -1)]))
    return np.vstack(vertices).astype(np.float32), np.vstack(faces).astype(np.uint32)


def merge_meshes(meshes: Sequence[Mesh]) -> Mesh:
    """[(vertices, faces), ...] -> one (vertices, faces): one draw call instead of several."""
    vertices: list[NDArray[np.float32]] = []
    faces: list[NDArray[np.uint32]] = []
    offset = 0
    for v, f in meshes:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.vstack(vertices).astype(np.float32), np.vstack(faces).astype(np.uint32)


def arc_points(lo: float, hi: float, radius: float, *, steps: int = 24) -> NDArray[np.float64]:
    """Points (steps, 3) of the xy-plane arc from angle ``lo`` to ``hi`` [rad]: a joint's range
    about its axis z, drawn in the frame the joint turns in."""
    theta = np.linspace(lo, hi, max(2, steps))
    points: NDArray[np.float64] = radius * np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], -1)
    return points


def wxyz_about_z(angle: float) -> NDArray[np.float64]:
    """The rotation by ``angle`` [rad] about z as (w, x, y, z)."""
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])
