"""Recordings made from the robot's arm: known joint trajectories, markers placed by the
landmark model, then what a lab adds (a lab frame, noise, gaps, a subject prefix).

These are the test data of the importer (tests/test_mocap_*.py) and the benchmark's input; the
truth they were made from is kept beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.kinematics import Robot

from app.mocap.landmarks import landmarks_base
from app.mocap.marker_map import ROLES
from app.mocap.recording import MarkerRecording

# Our names for the synthetic subject's markers: ISB-style labels as a lab would use them.
LABELS = {"sternum": "IJ", "xiphoid": "PX", "c7": "C7", "t8": "T8", "acromion": "AC",
          "elbow_lateral": "EL", "elbow_medial": "EM", "wrist_radial": "RS",
          "wrist_ulnar": "US", "hand": "MCP3"}


@dataclass(frozen=True, eq=False)
class SyntheticRecording:
    """The recording and its truth: q (n, dof) [rad] per frame, and the marker map."""

    recording: MarkerRecording
    q: NDArray[np.float64]
    marker_map: dict[str, str]


def synthetic_recording(robot: Robot, q: NDArray[np.float64], rate_hz: float, *, prefix: str = "",
                        noise_m: float = 0.0, gaps: tuple[tuple[str, float, float], ...] = (),
                        lab_yaw_deg: float = 30.0,
                        lab_offset_m: tuple[float, float, float] = (1.2, -0.4, 1.1),
                        seed: int = 0, with_hand: bool = True,
                        extra_markers: int = 2) -> SyntheticRecording:
    """Markers for the trajectory q (n, dof) sampled at ``rate_hz``.

    ``gaps``: (role, start_s, length_s) cut out of that marker (NaN); ``noise_m``: the standard
    deviation of white noise on every coordinate; the subject stands turned ``lab_yaw_deg``
    about the lab's vertical, at ``lab_offset_m``; ``extra_markers`` unmapped markers (a lab
    always has some) are added too.
    """
    rng = np.random.default_rng(seed)
    base = landmarks_base(robot, q)
    yaw = math.radians(lab_yaw_deg)
    R_lab = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0],
                      [0.0, 0.0, 1.0]])
    roles = [r for r in ROLES if with_hand or r != "hand"]
    labels = [prefix + LABELS[r] for r in roles]
    paths = [base[r] @ R_lab.T + np.asarray(lab_offset_m) for r in roles]
    for k in range(extra_markers):
        paths.append(base["acromion"] @ R_lab.T + np.asarray(lab_offset_m) + 0.05 * (k + 1))
        labels.append(f"{prefix}EXTRA{k + 1}")
    positions = np.stack(paths, axis=1) + rng.normal(0.0, noise_m, (len(q), len(labels), 3))
    for role, start_s, length_s in gaps:
        j = labels.index(prefix + LABELS[role])
        first = int(round(start_s * rate_hz))
        positions[first:first + int(round(length_s * rate_hz)), j] = np.nan
    recording = MarkerRecording(tuple(labels), positions, rate_hz, source="synthetic")
    return SyntheticRecording(recording, np.asarray(q, dtype=float),
                              {r: prefix + LABELS[r] for r in roles})


def touch_abdomen_back_q(robot: Robot, rate_hz: float = 100.0) -> NDArray[np.float64]:
    """The touch abdomen and back motion, three times in 20 s, as the robot's planner makes it
    from the template (the paper's captured motion): q (n, dof) at ``rate_hz``."""
    from app.trajectory import RomProfile, plan_exercise
    from app.trajectory.rom import CEILING_ACCELERATION_DEG_S2, CEILING_VELOCITY_DEG_S
    # A person is not held to the device's comfort caps: the subject's own pace, 20 s.
    rom = RomProfile.for_robot(robot, max_velocity_deg_s=CEILING_VELOCITY_DEG_S,
                               max_acceleration_deg_s2=CEILING_ACCELERATION_DEG_S2)
    plan = plan_exercise(robot, "touch_abdomen_back", rom=rom, duration_s=20.0 / 3,
                         repetitions=3)
    return plan.sample(rate_hz).q
