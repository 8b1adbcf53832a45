"""Where the markers sit on the robot's arm model: the one landmark model that the synthetic
recordings are made from and the marker-to-joint-angle solver is calibrated by.

At the anatomical neutral (arm hanging, elbow straight, forearm mid-prone, wrist straight) the
epicondyles lie either side of the elbow centre along the base x axis (lateral +x for the right
arm), the styloids either side of the wrist centre along y (radial forward: the thumb is forward
at mid-prone), the hand marker at the robot's hand point. Each rides on its segment's D-H frame:
the epicondyles on the humerus (frame 3), the styloids on the forearm after its rotation
(frame 5), the hand marker on the hand (the last frame). The thorax markers and the acromion are
fixed in the base frame, about the shoulder centre.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.kinematics import Robot

EPICONDYLE_HALF_WIDTH_M = 0.035
STYLOID_HALF_WIDTH_M = 0.028
# Thorax and acromion about the right shoulder centre (base axes), our adult figures.
THORAX_ABOUT_SHOULDER_M = {
    "sternum": (-0.17, 0.05, 0.03),
    "xiphoid": (-0.17, 0.07, -0.15),
    "c7": (-0.17, -0.09, 0.08),
    "t8": (-0.17, -0.11, -0.10),
    "acromion": (0.0, 0.0, 0.05),        # above GH: the fallback estimate (segment_frames) is exact here
}
ELBOW_FRAME, FOREARM_FRAME = 3, 5


def shoulder_centre_m(robot: Robot) -> NDArray[np.float64]:
    """(3,) the shoulder centre in the base frame (where axes 1-3 meet: frame 1's origin)."""
    centre: NDArray[np.float64] = robot.frames(neutral_q(robot))[1, :3, 3]
    return centre


def neutral_q(robot: Robot) -> NDArray[np.float64]:
    return robot.q_from_anatomical(np.zeros(robot.dof))


def landmarks_base(robot: Robot, q: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """q (n, dof) [rad] -> role -> (n, 3) marker positions in the base frame [m]."""
    q = np.atleast_2d(q)
    frames = robot.frames(q)                                   # (n, dof + 1, 4, 4)
    rest = robot.frames(neutral_q(robot))

    def riding(frame: int, offset_base: NDArray[np.float64],
               at: int | None = None) -> NDArray[np.float64]:
        at = frame if at is None else at
        point0 = rest[at, :3, 3] + offset_base
        local = rest[frame, :3, :3].T @ (point0 - rest[frame, :3, 3])
        path: NDArray[np.float64] = (np.einsum("nij,j->ni", frames[:, frame, :3, :3], local)
                                     + frames[:, frame, :3, 3])
        return path

    ex, ey = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    out = {
        "elbow_lateral": riding(ELBOW_FRAME, EPICONDYLE_HALF_WIDTH_M * ex),
        "elbow_medial": riding(ELBOW_FRAME, -EPICONDYLE_HALF_WIDTH_M * ex),
        "wrist_radial": riding(FOREARM_FRAME, STYLOID_HALF_WIDTH_M * ey),
        "wrist_ulnar": riding(FOREARM_FRAME, -STYLOID_HALF_WIDTH_M * ey),
        "hand": frames[:, -1, :3, 3],
    }
    centre = shoulder_centre_m(robot)
    for role, offset in THORAX_ABOUT_SHOULDER_M.items():
        out[role] = np.broadcast_to(centre + np.array(offset), (len(q), 3)).copy()
    return out
