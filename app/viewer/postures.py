"""Posture scenes: what the composer's sliders ask the 3D view to show.

The dashboard opens one (``POST /api/v1/viewer/postures``: patient, robot, first posture) and
sends each slider pose to it (``PUT …/postures/{id}``, checked against the patient's ROM by
the API); the viewer's render thread poses the views of that scene with the newest one. A
scene is transient view state, not a record: the registry keeps the last ``MAX_SCENES``.
"""

from __future__ import annotations

import itertools
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.storage.database import NotFound

MAX_SCENES = 64


@dataclass(frozen=True)
class PostureTarget:
    """The pose one posture scene shows: patient and robot ids, q (dof,) [rad]; ``seq`` grows
    with every new pose."""

    patient_id: int
    robot_id: str
    q: NDArray[np.float64]
    seq: int


class PostureScenes:
    """Thread-safe registry: ``open``, ``target``, ``show``."""

    def __init__(self) -> None:
        self._targets: OrderedDict[int, PostureTarget] = OrderedDict()
        self._ids = itertools.count(1)
        self._lock = threading.Lock()

    def open(self, patient_id: int, robot_id: str, q: NDArray[np.float64]) -> int:
        """A new scene showing q (dof,) [rad]; its id."""
        with self._lock:
            scene_id = next(self._ids)
            self._targets[scene_id] = PostureTarget(patient_id, robot_id,
                                                    np.array(q, dtype=float), 1)
            while len(self._targets) > MAX_SCENES:
                self._targets.popitem(last=False)
            return scene_id

    def target(self, scene_id: int) -> PostureTarget:
        """The scene's patient, robot and pose; NotFound (a LookupError) when unknown or
        dropped."""
        with self._lock:
            return self._open(scene_id)

    def show(self, scene_id: int, q: NDArray[np.float64]) -> PostureTarget:
        """Make q (dof,) [rad] the scene's pose (drawn at the render thread's next tick)."""
        with self._lock:
            old = self._open(scene_id)
            new = PostureTarget(old.patient_id, old.robot_id, np.array(q, dtype=float),
                                old.seq + 1)
            self._targets[scene_id] = new
            return new

    def _open(self, scene_id: int) -> PostureTarget:
        try:
            return self._targets[scene_id]
        except KeyError:
            raise NotFound("posture scene", scene_id) from None
