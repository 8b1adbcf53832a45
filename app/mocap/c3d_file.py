"""C3D files through ezc3d: POINT labels, rate and units, residuals marking gaps.

A C3D point whose residual is negative was not reconstructed in that frame (the C3D
convention); ezc3d also gives NaN there. Both become gaps. ``POINT:UNITS`` says mm or m.
"""

from __future__ import annotations

from pathlib import Path

import ezc3d
import numpy as np

from app.exceptions import InvalidInput
from app.mocap.recording import MarkerRecording

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


def read_c3d(path: str | Path) -> MarkerRecording:
    """The recording of a C3D file (m, NaN in gaps)."""
    path = Path(path)
    try:
        c3d = ezc3d.c3d(str(path))
    except (RuntimeError, ValueError, IndexError) as exc:
        raise InvalidInput("file", path.name, f"a readable C3D file ({exc})") from None
    point = c3d["parameters"]["POINT"]
    labels = tuple(str(x).strip() for x in point["LABELS"]["value"])
    units = str((point.get("UNITS", {}).get("value") or ["mm"])[0]).strip().lower()
    if units not in _UNITS:
        raise InvalidInput(f"{path.name}: POINT:UNITS", units, "mm, cm or m")
    rate = float(point["RATE"]["value"][0])
    points = np.asarray(c3d["data"]["points"], dtype=float)[:3]        # (3, m, n)
    positions = np.transpose(points, (2, 1, 0)) * _UNITS[units]
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=float)
    if residuals.size:
        positions[np.transpose(residuals[0] < 0)] = np.nan
    positions[np.all(positions == 0.0, axis=-1)] = np.nan
    return MarkerRecording(labels[:positions.shape[1]], positions, rate, source=path.name,
                           file_format="c3d")


def write_c3d(recording: MarkerRecording, path: str | Path) -> None:
    """Write ``recording`` as a C3D file in mm, gaps with residual -1."""
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(recording.rate_hz)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(recording.labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    mm = np.transpose(recording.positions_m, (2, 1, 0)) * 1e3            # (3, m, n)
    gaps = np.isnan(mm).any(axis=0)
    points = np.ones((4, *mm.shape[1:]))
    points[:3] = np.nan_to_num(mm, nan=0.0)
    c3d["data"]["points"] = points
    residuals = np.where(gaps, -1.0, 0.0)[None]
    c3d["data"]["meta_points"]["residuals"] = residuals
    c3d["data"]["meta_points"]["camera_masks"] = np.zeros((7, *mm.shape[1:]), dtype=bool)
    c3d.write(str(path))
