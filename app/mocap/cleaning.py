"""Gaps filled and marker paths low-pass filtered, with what was done reported.

A gap (a run of frames without the marker) of at most ``max_gap_s`` is filled by a cubic
Hermite spline between the frames either side, matching their positions and velocities (a local
spline: a gap never changes the seen frames). Longer gaps, and gaps at the start or end of a
marker's path, are refused naming the marker and the time: filling them would invent motion. The
paths are then filtered by a 4th-order zero-lag Butterworth low-pass (a 2nd-order section run
forward and back), the usual filter for marker data (Winter 2009), at 6 Hz by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.exceptions import InvalidInput
from app.mocap.recording import MarkerRecording

DEFAULT_MAX_GAP_S = 0.3
DEFAULT_CUTOFF_HZ = 6.0


@dataclass(frozen=True)
class GapReport:
    """One marker's filled gaps: how many, frames filled, the longest [s]."""

    label: str
    gaps: int
    frames_filled: int
    longest_s: float


def fill_gaps(recording: MarkerRecording, labels: list[str], *,
              max_gap_s: float = DEFAULT_MAX_GAP_S) -> tuple[dict[str, NDArray[np.float64]],
                                                              list[GapReport]]:
    """{label: (n, 3) path without gaps} for ``labels``, and what was filled."""
    paths, reports = {}, []
    t = recording.t_s
    for label in labels:
        path = recording.marker(label).copy()
        missing = ~np.all(np.isfinite(path), axis=1)
        runs = _runs(missing)
        longest = 0.0
        for start, stop in runs:           # frames start..stop-1 are missing
            length_s = (stop - start) / recording.rate_hz
            if start == 0 or stop == len(path):
                raise InvalidInput(f"marker {label}", f"missing from t={t[start]:.2f} s "
                                   f"to {t[stop - 1]:.2f} s", "a marker seen at the start and "
                                   "end of the recording (trim the file)")
            if not length_s <= max_gap_s:
                raise InvalidInput(f"marker {label}", f"a gap of {length_s:.2f} s at "
                                   f"t={t[start]:.2f} s", f"gaps of at most {max_gap_s:g} s")
            path[start:stop] = _hermite(path, start, stop)
            longest = max(longest, length_s)
        paths[label] = path
        reports.append(GapReport(label, len(runs), int(missing.sum()), longest))
    return paths, reports


def lowpass(paths: NDArray[np.float64], rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ
            ) -> NDArray[np.float64]:
    """Zero-lag 4th-order Butterworth low-pass of (n, ...) along axis 0."""
    if not (math.isfinite(cutoff_hz) and 0 < cutoff_hz < rate_hz / 2):
        raise InvalidInput("cutoff_hz", cutoff_hz, f"> 0 and below half the frame rate "
                           f"({rate_hz / 2:g} Hz)")
    # The cut-off of the forward-backward pair is corrected so the pair is -3 dB there.
    corrected = cutoff_hz / (math.sqrt(2.0) - 1.0) ** 0.25
    corrected = min(corrected, 0.45 * rate_hz)
    b, a = _butter2(corrected, rate_hz)
    pad = min(len(paths) - 1, int(3 * rate_hz / cutoff_hz))
    x = np.asarray(paths, dtype=float)
    # Odd reflection about the end points keeps the ends' positions and slopes.
    padded = np.concatenate([2 * x[:1] - x[pad:0:-1], x, 2 * x[-1:] - x[-2:-pad - 2:-1]])
    y = _biquad(_biquad(padded, b, a)[::-1], b, a)[::-1]
    return y[pad:pad + len(x)]


def _butter2(cutoff_hz: float, rate_hz: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A 2nd-order Butterworth low-pass by the bilinear transform (prewarped)."""
    k = math.tan(math.pi * cutoff_hz / rate_hz)
    norm = 1.0 + math.sqrt(2.0) * k + k * k
    b = np.array([k * k, 2 * k * k, k * k]) / norm
    a = np.array([1.0, 2 * (k * k - 1) / norm, (1 - math.sqrt(2.0) * k + k * k) / norm])
    return b, a


def _biquad(x: NDArray[np.float64], b: NDArray[np.float64],
            a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Direct form II transposed along axis 0, started at rest on the first value."""
    y = np.empty_like(x)
    gain = b.sum() / a.sum()
    z1 = x[0] * (b[1] + b[2] - gain * (a[1] + a[2]))
    z2 = x[0] * (b[2] - gain * a[2])
    b0, b1, b2, a1, a2 = b[0], b[1], b[2], a[1], a[2]
    for i in range(len(x)):
        xi = x[i]
        yi = b0 * xi + z1
        z1 = b1 * xi - a1 * yi + z2
        z2 = b2 * xi - a2 * yi
        y[i] = yi
    return y


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """[(start, stop)) of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0].tolist(), np.nonzero(edges == -1)[0].tolist()))


def _hermite(path: NDArray[np.float64], start: int, stop: int) -> NDArray[np.float64]:
    """Cubic Hermite through frames start-1 and stop, slopes from their seen neighbours."""
    i0, i1 = start - 1, stop
    p0, p1 = path[i0], path[i1]
    v0 = p0 - path[i0 - 1] if i0 >= 1 and np.all(np.isfinite(path[i0 - 1])) else p1 - p0
    v1 = path[i1 + 1] - p1 if i1 + 1 < len(path) and np.all(np.isfinite(path[i1 + 1])) \
        else p1 - p0
    h = i1 - i0                         # frames across the gap; slopes are per frame
    s = (np.arange(start, stop) - i0)[:, None] / h
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    filled: NDArray[np.float64] = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
    return filled
