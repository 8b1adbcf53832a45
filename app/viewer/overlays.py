"""What the view draws beside the arms: the trunk, the floor grid, the ROM of the active joints
as sectors about their axes, and the prescribed trajectory's hand path as a curve."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, TypeAlias

import numpy as np
import viser
from numpy.typing import ArrayLike, NDArray

from app.kinematics import JointSpec, Robot

from app.viewer.geometry import arc_points, merge_meshes, tube_mesh, wxyz_about_z
from app.viewer.rig import node_names

ROM_RADIUS_M = 0.11
ACTIVE_JOINT_MIN_RAD = math.radians(1.0)
MAX_PATH_POINTS = 200
ROM_COLOUR = (40, 170, 90)
DEVICE_COLOUR = (150, 150, 150)
PATH_COLOUR = (220, 120, 0)
NEEDLE_COLOUR = (30, 30, 30)


def active_joints(q_path: NDArray[np.float64] | None, given: Sequence[str],
                  joint_names: Sequence[str]) -> list[int]:
    """Indices of the joints the trajectory moves (more than 1°), else those the clinician
    set a range for."""
    if q_path is not None and len(q_path):
        moving = np.ptp(q_path, axis=0) > ACTIVE_JOINT_MIN_RAD
        if moving.any():
            return [int(i) for i in np.flatnonzero(moving)]
    return [i for i, name in enumerate(joint_names) if name in given]


def q_range_rad(joint: JointSpec, min_deg: float, max_deg: float) -> tuple[float, float]:
    """An anatomical range [deg] of one joint (a ``JointSpec``) in joint coordinates [rad]."""
    ends = [math.radians(joint.anatomical_sign * (a - joint.anatomical_offset_deg))
            for a in (min_deg, max_deg)]
    return min(ends), max(ends)


RomDeg: TypeAlias = Mapping[str, Any]
"""A patient's ranges as stored: joint id -> {"min_deg": ..., "max_deg": ...} (anatomical)."""


class RomOverlay:
    """The patient's range (green arc) and the device's (grey arc) of each active joint, drawn
    in the frame the joint turns in, with a needle at the joint's current angle."""

    def __init__(self, scene: viser.SceneApi, robot: Robot, *, root: str,
                 rom_deg: RomDeg, joints: list[int]):
        self.robot, self.joints = robot, joints
        parents = [root, *node_names(robot, root)[:-1]]
        self.needles: list[viser.FrameHandle] = []
        for i in joints:
            spec = robot.model.joints[i]
            name = f"{parents[i]}/{spec.id}_rom"
            device = q_range_rad(spec, spec.min_deg, spec.max_deg)
            lo_deg, hi_deg = _range_of(rom_deg, spec)
            patient = q_range_rad(spec, lo_deg, hi_deg)
            _tube(scene, f"{name}/device", arc_points(*device, ROM_RADIUS_M * 1.1), 0.003,
                  DEVICE_COLOUR)
            _tube(scene, f"{name}/patient", arc_points(*patient, ROM_RADIUS_M), 0.007, ROM_COLOUR)
            needle = scene.add_frame(f"{name}/needle", show_axes=False)
            _tube(scene, f"{name}/needle/line", [[0.0, 0.0, 0.0], [ROM_RADIUS_M * 1.2, 0.0, 0.0]],
                  0.004, NEEDLE_COLOUR)
            self.needles.append(needle)

    def show(self, q: NDArray[np.float64]) -> None:
        for needle, i in zip(self.needles, self.joints):
            needle.wxyz = wxyz_about_z(float(q[i]))


def _range_of(rom_deg: RomDeg, spec: JointSpec) -> tuple[float, float]:
    bounds = rom_deg.get(spec.id)
    if not bounds:
        return spec.min_deg, spec.max_deg
    return float(bounds["min_deg"]), float(bounds["max_deg"])


def add_hand_path(scene: viser.SceneApi, robot: Robot, q_path: NDArray[np.float64], *,
                  root: str) -> None:
    """The hand's path over the trajectory q_path (n, dof) [rad], in the base frame."""
    step = max(1, math.ceil(len(q_path) / MAX_PATH_POINTS))
    points = robot.fk(q_path[::step])[:, :3, 3]
    if len(points) >= 2 and np.ptp(points, axis=0).max() > 1e-6:
        _tube(scene, f"{root}/hand_path", points, 0.004, PATH_COLOUR)


def _tube(scene: viser.SceneApi, name: str, points: ArrayLike, radius: float,
          colour: tuple[int, int, int]) -> None:
    vertices, faces = tube_mesh(points, radius, sides=6)
    scene.add_mesh_simple(name, vertices, faces, color=colour, cast_shadow=False,
                          receive_shadow=False)


def add_surroundings(scene: viser.SceneApi, robot: Robot, *, root: str) -> None:
    """The trunk and head beside the shoulder (medial is -x for the model's right arm): one
    opaque mesh."""
    shoulder = robot.frames(np.mean(robot.q_limits, axis=0))[1][:3, 3]
    trunk_x = shoulder + np.array([-0.19, 0.0, 0.0])
    trunk = tube_mesh([trunk_x + [0, 0, 0.04], trunk_x + [0, 0, -0.5]], 0.13, sides=16)
    head = tube_mesh([trunk_x + [0, 0, 0.12], trunk_x + [0, 0, 0.3]], 0.085, sides=16)
    scene.add_mesh_simple(f"{root}/trunk", *merge_meshes([trunk, head]), color=(215, 218, 224),
                          cast_shadow=False, receive_shadow=False)
