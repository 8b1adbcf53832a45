"""One drawn arm: the exoskeleton's links and the patient's segments, as a scene subtree named
after the kinematic chain (``/exo7/shoulder_abduction/shoulder_flexion/...``).

Node i carries frame i of ``robot.frames(q)``; its pose relative to its parent is the D-H
transform of joint i, so moving the arm is one ``wxyz``/``position`` write per joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser
from numpy.typing import ArrayLike, NDArray

from app.kinematics import Robot

from app.viewer.geometry import (Mesh, link_shapes, local_poses, merge_meshes, pose_matrix,
                                  tube_mesh, wxyz_from_matrix)

LINK_RADIUS_M = 0.014
HOUSING_RADIUS_M = 0.028
HOUSING_LENGTH_M = 0.05
SEGMENT_RADIUS_M = {"upper_arm": 0.045, "forearm": 0.035, "hand": 0.025}
SAME_ANGLE_RAD = 1e-6             # a joint that moved less is not sent again


@dataclass(frozen=True)
class RigStyle:
    """Colours (RGB 0-255) and opacity (None: opaque) of one drawn arm; skin_opacity None draws
    no patient segments."""

    link: tuple[int, int, int] = (60, 100, 150)
    skin: tuple[int, int, int] = (226, 180, 150)
    opacity: float | None = None
    skin_opacity: float | None = 0.5
    hand_marker: tuple[int, int, int] = (220, 120, 0)


MEASURED = RigStyle()
COMMANDED = RigStyle(link=(90, 190, 90), opacity=0.4, skin_opacity=None,
                     hand_marker=(60, 170, 60))      # the ghost: links only


def node_names(robot: Robot, root: str) -> list[str]:
    """The scene names of the joint nodes, in chain order: ``root/j1``, ``root/j1/j2``, ..."""
    names: list[str] = []
    name = root
    for joint in robot.joint_names:
        name = f"{name}/{joint}"
        names.append(name)
    return names


class ArmRig:
    """An arm drawn in ``scene`` (a Viser SceneApi) under ``root``; ``show(q)`` poses it."""

    def __init__(self, scene: viser.SceneApi, robot: Robot, *, root: str,
                 style: RigStyle = MEASURED):
        self.robot, self.root, self.style = robot, root, style
        self.names = node_names(robot, root)
        frames = robot.frames(np.mean(robot.q_limits, axis=0))      # drawn there until shown
        self.base = scene.add_frame(root, show_axes=False, wxyz=wxyz_from_matrix(frames[0][:3, :3]),
                                    position=frames[0][:3, 3])
        wxyz, position = local_poses(frames)
        self.nodes = [scene.add_frame(name, show_axes=False, wxyz=wxyz[i], position=position[i])
                      for i, name in enumerate(self.names)]
        self._q = np.mean(robot.q_limits, axis=0)
        self._draw(scene)

    def _draw(self, scene: viser.SceneApi) -> None:
        """One opaque mesh per node (its link, and the housing of the joint turning about its
        z), one per patient segment: few draw calls, which software-rendered WebGL needs."""
        style = self.style
        housing = tube_mesh([[0, 0, -HOUSING_LENGTH_M / 2], [0, 0, HOUSING_LENGTH_M / 2]],
                            HOUSING_RADIUS_M)
        shapes = link_shapes(self.robot.model.links)
        parts: dict[str, list[Mesh]] = {self.root: [housing]}
        for name, shape in zip(self.names, shapes):
            parts[name] = [tube_mesh(shape.points, LINK_RADIUS_M)] if len(shape.points) > 1 else []
            if name != self.names[-1]:
                parts[name].append(housing)
        for name, meshes in parts.items():
            if meshes:
                scene.add_mesh_simple(f"{name}/link", *merge_meshes(meshes), color=style.link,
                                      opacity=style.opacity, cast_shadow=False,
                                      receive_shadow=False)
        for name, shape in zip(self.names, shapes):
            if shape.segment is not None and style.skin_opacity is not None:
                vertices, faces = tube_mesh(shape.points, SEGMENT_RADIUS_M[shape.segment])
                scene.add_mesh_simple(f"{name}/{shape.segment}", vertices, faces,
                                      color=style.skin, opacity=style.skin_opacity,
                                      cast_shadow=False, receive_shadow=False)
        scene.add_icosphere(f"{self.names[-1]}/hand_point", radius=0.018, subdivisions=2,
                            color=style.hand_marker, opacity=style.opacity,
                            cast_shadow=False, receive_shadow=False)

    def show(self, q: ArrayLike) -> None:
        """Pose the arm at q (dof,) [rad]; call inside ``server.atomic()`` to draw it at once.
        Only the joints that moved are sent (a single-joint exercise sends one node)."""
        q_now = np.asarray(q, dtype=float)
        moved = np.abs(q_now - self._q) > SAME_ANGLE_RAD
        if not moved.any():
            return
        wxyz, position = local_poses(self.robot.frames(q_now))
        for i in np.flatnonzero(moved):
            self.nodes[i].wxyz = wxyz[i]
            self.nodes[i].position = position[i]
        self._q = np.where(moved, q_now, self._q)

    def node_poses(self) -> NDArray[np.float64]:
        """The joint nodes' poses composed from the root: (dof + 1, 4, 4), comparable with
        ``robot.frames(q)``."""
        T = pose_matrix(self.base.wxyz, self.base.position)
        poses = [T]
        for node in self.nodes:
            T = T @ pose_matrix(node.wxyz, node.position)
            poses.append(T)
        return np.array(poses)
