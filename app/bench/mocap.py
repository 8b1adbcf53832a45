"""Motion-capture import: a 60 s, 100 Hz recording (exo7, 12 markers, noise and a 0.3 s gap)
from the file to the planned exercise (read, gap fill, filter, frames, IK per frame, keyframes,
plan and 1 kHz validation; issue 17 target 1 s), for C3D and Qualisys TSV."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from app.bench import Timing, best_of
from app.kinematics import load_robot
from app.mocap import (import_motion, synthetic_recording, touch_abdomen_back_q, write_c3d,
                       write_qualisys_tsv)

_TARGET_S = 1.0
_RATE_HZ = 100.0


def run(*, quick: bool) -> list[Timing]:
    robot = load_robot("exo7")
    cycle = touch_abdomen_back_q(robot, _RATE_HZ)[:-1]            # 20 s
    q = np.concatenate([cycle] * 3)                               # 60 s, 6000 frames
    synthetic = synthetic_recording(robot, q, _RATE_HZ, prefix="Subject:", noise_m=0.0005,
                                    gaps=(("elbow_lateral", 30.0, 0.3),))
    rows = []
    repeat = 2 if quick else 5
    with tempfile.TemporaryDirectory() as directory:
        for fmt, write in (("c3d", write_c3d), ("tsv", write_qualisys_tsv)):
            path = Path(directory) / f"capture.{fmt}"
            write(synthetic.recording, path)
            seconds = best_of(lambda path=path: import_motion(path, robot, synthetic.marker_map),
                              repeat=repeat)
            rows.append(Timing("mocap", f"import 60 s @ 100 Hz ({fmt}) to a planned exercise",
                               1, "recording", seconds, _TARGET_S))
    return rows
