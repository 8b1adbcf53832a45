"""The motions an error analysis runs over: the paper's law, or a caller's samples of q."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.accuracy.inputs import check_count
from app.exceptions import InvalidInput

DEFAULT_SAMPLES = 2001


def paper_motion(samples: int = DEFAULT_SAMPLES, *,
                 dof: int = 7) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The exo7 paper's joint motion law (BRIEF §4) sampled over t in [0, 2 pi].

    theta_i = (pi/2) cos t (i = 1, 4, 5, 7); theta_2 = -pi/4 + (3 pi/4) sin 2t;
    theta_i = -pi/18 + (5 pi/9) cos 2t (i = 3, 6). For a 6-joint robot the law of joints 1-6.
    The law is the paper's analysis sweep, not an exercise: it leaves exo7's device limits.
    Returns t (samples,) [rad of the cycle] and q (samples, dof) [rad].
    """
    check_samples(samples)
    if dof not in (6, 7):
        raise InvalidInput("dof", dof, "6 or 7: the paper's law covers joints 1-7")
    t = np.linspace(0.0, 2.0 * math.pi, samples)
    swing = (math.pi / 2) * np.cos(t)
    lift = -math.pi / 4 + (3 * math.pi / 4) * np.sin(2 * t)
    twist = -math.pi / 18 + (5 * math.pi / 9) * np.cos(2 * t)
    q = np.stack([swing, lift, twist, swing, swing, twist, swing], axis=-1)
    return t, q[:, :dof]


def check_samples(samples: object) -> int:
    return check_count("samples", samples, minimum=1)


def motion_array(q: ArrayLike, dof: int) -> NDArray[np.float64]:
    """A caller's motion, checked: q (n, dof) or (dof,) [rad] -> (n, dof) finite, n >= 1."""
    try:
        motion = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput("q", q, f"an array (n, {dof}) of joint angles in rad") from None
    if motion.ndim == 1:
        motion = motion[None]
    if motion.ndim != 2 or motion.shape[1] != dof or motion.shape[0] < 1:
        raise InvalidInput("q", f"shape {motion.shape}",
                           f"(n, {dof}) joint angles in rad, n >= 1")
    if not np.all(np.isfinite(motion)):
        raise InvalidInput("q", "non-finite values", "finite joint angles in rad")
    return motion
