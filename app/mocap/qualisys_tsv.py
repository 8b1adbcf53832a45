"""Qualisys TSV exports (QTM "3D data"): a key/value header, then frames of X Y Z per marker.

The header holds ``NO_OF_FRAMES``, ``FREQUENCY``, ``NO_OF_MARKERS``, ``MARKER_NAMES`` (tab
separated) and others we pass over; QTM 2.x and later then write a column row ``Frame Time
<marker> X <marker> Y …`` before the data, older exports go straight to the numbers. Coordinates
are millimetres; QTM writes a marker it did not see as 0.000 0.000 0.000 (or leaves it empty),
which becomes a gap (NaN).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from app.exceptions import InvalidInput
from app.mocap.recording import MarkerRecording

_MM = 1e-3


def read_qualisys_tsv(path: str | Path) -> MarkerRecording:
    """The recording of a Qualisys TSV file (m, NaN in gaps)."""
    path = Path(path)
    lines = path.read_text(encoding="utf-8-sig").splitlines()
    header: dict[str, list[str]] = {}
    row = 0
    while row < len(lines) and lines[row] and not _is_number(lines[row].split("\t")[0]) \
            and not lines[row].startswith("Frame\t"):
        key, *values = lines[row].split("\t")
        header[key.strip().upper()] = [v.strip() for v in values]
        row += 1
    labels = tuple(header.get("MARKER_NAMES", []))
    if not labels:
        raise InvalidInput(f"{path.name}: MARKER_NAMES", None,
                           "a Qualisys TSV header with the tab-separated marker names")
    rate = _header_number(header, "FREQUENCY", path)
    time_columns = 0
    if row < len(lines) and lines[row].startswith("Frame\t"):
        time_columns = sum(1 for c in lines[row].split("\t")[:2] if c in ("Frame", "Time"))
        row += 1
    data = [line.split("\t") for line in lines[row:] if line.strip()]
    width = time_columns + 3 * len(labels)
    for i, values in enumerate(data):
        if len(values) < width:
            values.extend([""] * (width - len(values)))
        elif len(values) > width and any(v.strip() for v in values[width:]):
            raise InvalidInput(f"{path.name}: frame {i + 1}", f"{len(values)} columns",
                               f"{width} ({time_columns} time columns + X Y Z per marker)")
    numbers = np.array([[_cell(v) for v in values[time_columns:width]] for values in data],
                       dtype=float).reshape(len(data), len(labels), 3) * _MM
    numbers[np.all(numbers == 0.0, axis=-1)] = np.nan       # QTM's unseen marker
    expected = header.get("NO_OF_FRAMES")
    if expected and _is_number(expected[0]) and int(float(expected[0])) != len(data):
        raise InvalidInput(f"{path.name}: NO_OF_FRAMES", expected[0],
                           f"the {len(data)} frames the file holds")
    return MarkerRecording(labels, numbers, rate, source=path.name, file_format="qualisys_tsv")


def write_qualisys_tsv(recording: MarkerRecording, path: str | Path) -> None:
    """Write ``recording`` as QTM does (mm, gaps as zeros, with the Frame/Time column row)."""
    mm = np.nan_to_num(recording.positions_m / _MM, nan=0.0)
    head = [("NO_OF_FRAMES", recording.frames), ("NO_OF_CAMERAS", 8),
            ("NO_OF_MARKERS", len(recording.labels)), ("FREQUENCY", f"{recording.rate_hz:g}"),
            ("NO_OF_ANALOG", 0), ("ANALOG_FREQUENCY", 0), ("DESCRIPTION", "--"),
            ("TIME_STAMP", "2026-01-01, 00:00:00.000"), ("DATA_INCLUDED", "3D")]
    out = [f"{k}\t{v}" for k, v in head]
    out.append("MARKER_NAMES\t" + "\t".join(recording.labels))
    out.append("Frame\tTime\t" + "\t".join(f"{label} {axis}" for label in recording.labels
                                          for axis in "XYZ"))
    for i, (t, frame) in enumerate(zip(recording.t_s, mm.reshape(recording.frames, -1))):
        out.append(f"{i + 1}\t{t:.5f}\t" + "\t".join(f"{v:.3f}" for v in frame))
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")


def _header_number(header: dict[str, list[str]], key: str, path: Path) -> float:
    values = header.get(key, [])
    if not values or not _is_number(values[0]) or not float(values[0]) > 0:
        raise InvalidInput(f"{path.name}: {key}", values[0] if values else None,
                           "a frame rate > 0 Hz in the TSV header")
    return float(values[0])


def _cell(text: str) -> float:
    text = text.strip()
    return float(text) if text else math.nan


def _is_number(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False
