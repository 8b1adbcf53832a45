"""Forward kinematics and the geometric Jacobian of a standard D-H chain.

One recurrence serves a single configuration (Python floats, the fast path for one call) and any
batch (numpy arrays of the batch shape, one array per component, so every step is a whole-array
operation). A frame is four column vectors ``(x, y, z, p)`` of the base frame, each a 3-tuple.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from app.kinematics.model import DHLink

_SNAP = 1e-12


def link_constants(links: Sequence[DHLink]) -> tuple[tuple[float, float, float, float], ...]:
    """Per link ``(d, a, cos alpha, sin alpha)``, with cos/sin snapped to exact 0/±1 near them."""
    def snap(v: float) -> float:
        for exact in (0.0, 1.0, -1.0):
            if abs(v - exact) < _SNAP:
                return exact
        return v
    return tuple((link.d, link.a, snap(math.cos(link.alpha)), snap(math.sin(link.alpha)))
                 for link in links)


def walk(constants, cos_q, sin_q, *, keep_all: bool = True) -> list:
    """Frames of the chain: base frame, then the frame after each joint.

    cos_q, sin_q: sequences of ``dof`` items, floats or arrays of one batch shape.
    Returns a list of ``(x, y, z, p)`` frames (only base and end when ``keep_all`` is false).
    """
    x0, x1, x2 = 1.0, 0.0, 0.0
    y0, y1, y2 = 0.0, 1.0, 0.0
    z0, z1, z2 = 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    frames = [((x0, x1, x2), (y0, y1, y2), (z0, z1, z2), (p0, p1, p2))]
    for (d, a, ca, sa), c, s in zip(constants, cos_q, sin_q):
        if d:
            p0, p1, p2 = p0 + d * z0, p1 + d * z1, p2 + d * z2
        # Rz(q): rotate x and y about z.
        x0, x1, x2, y0, y1, y2 = (c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2,
                                  c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2)
        if a:
            p0, p1, p2 = p0 + a * x0, p1 + a * x1, p2 + a * x2
        # Rx(alpha): rotate y and z about the new x; the common twists are exact swaps.
        if ca == 0.0 and sa == 1.0:
            y0, y1, y2, z0, z1, z2 = z0, z1, z2, -y0, -y1, -y2
        elif ca == 0.0 and sa == -1.0:
            y0, y1, y2, z0, z1, z2 = -z0, -z1, -z2, y0, y1, y2
        elif sa != 0.0 or ca != 1.0:
            y0, y1, y2, z0, z1, z2 = (ca * y0 + sa * z0, ca * y1 + sa * z1, ca * y2 + sa * z2,
                                      ca * z0 - sa * y0, ca * z1 - sa * y1, ca * z2 - sa * y2)
        if keep_all:
            frames.append(((x0, x1, x2), (y0, y1, y2), (z0, z1, z2), (p0, p1, p2)))
    if not keep_all:
        frames.append(((x0, x1, x2), (y0, y1, y2), (z0, z1, z2), (p0, p1, p2)))
    return frames


def cos_sin(q: np.ndarray) -> tuple[Sequence, Sequence, tuple[int, ...]]:
    """cos and sin of q (..., dof) as per-joint items; floats for one configuration."""
    if q.ndim == 1:
        values = q.tolist()
        return [math.cos(v) for v in values], [math.sin(v) for v in values], ()
    q_joint_first = np.moveaxis(q, -1, 0)
    return np.cos(q_joint_first), np.sin(q_joint_first), q.shape[:-1]


def origin(frame: tuple, batch: tuple[int, ...]) -> np.ndarray:
    """A frame's origin as an array (..., 3)."""
    return np.stack([np.broadcast_to(c, batch) for c in frame[3]], axis=-1)


def matrices(frames: list, batch: tuple[int, ...]) -> np.ndarray:
    """Stack frames into homogeneous matrices (..., len(frames), 4, 4)."""
    out = np.zeros(batch + (len(frames), 4, 4))
    for k, (x, y, z, p) in enumerate(frames):
        for row in range(3):
            out[..., k, row, 0] = x[row]
            out[..., k, row, 1] = y[row]
            out[..., k, row, 2] = z[row]
            out[..., k, row, 3] = p[row]
    out[..., 3, 3] = 1.0
    return out


def jacobian_from_frames(frames: list, batch: tuple[int, ...]) -> np.ndarray:
    """Geometric Jacobian (..., 6, dof) in the base frame, rows [v; w], from ``walk`` frames."""
    dof = len(frames) - 1
    end = frames[-1][3]
    out = np.empty(batch + (6, dof))
    for i, (_, _, z, p) in enumerate(frames[:-1]):
        r0, r1, r2 = end[0] - p[0], end[1] - p[1], end[2] - p[2]
        out[..., 0, i] = z[1] * r2 - z[2] * r1
        out[..., 1, i] = z[2] * r0 - z[0] * r2
        out[..., 2, i] = z[0] * r1 - z[1] * r0
        out[..., 3, i] = z[0]
        out[..., 4, i] = z[1]
        out[..., 5, i] = z[2]
    return out
