"""A marker recording as the importer sees it, whatever file it came from.

Positions are in metres in the lab frame, one row a frame; a missing marker (a gap) is NaN. The
readers turn their formats' gap conventions (Qualisys zeros, C3D negative residuals) into NaN, so
nothing downstream knows where a recording came from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.exceptions import InvalidInput


@dataclass(frozen=True, eq=False)
class MarkerRecording:
    """labels (m,) exactly as in the file; positions_m (n, m, 3) [m], NaN in gaps; rate_hz."""

    labels: tuple[str, ...]
    positions_m: NDArray[np.float64]
    rate_hz: float
    source: str = ""
    file_format: str = ""

    def __post_init__(self) -> None:
        p = np.asarray(self.positions_m, dtype=float)
        if p.ndim != 3 or p.shape[1:] != (len(self.labels), 3):
            raise InvalidInput("positions_m", f"shape {p.shape}",
                               f"(frames, {len(self.labels)} markers, 3)")
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InvalidInput("rate_hz", self.rate_hz, "a finite frame rate > 0 Hz")
        if len(set(self.labels)) != len(self.labels):
            twice = sorted({x for x in self.labels if self.labels.count(x) > 1})
            raise InvalidInput("labels", twice, "each marker label once in a recording")
        object.__setattr__(self, "positions_m", p)

    @property
    def frames(self) -> int:
        return int(self.positions_m.shape[0])

    @property
    def t_s(self) -> NDArray[np.float64]:
        """(n,) time of each frame from the first [s]."""
        return np.arange(self.frames) / self.rate_hz

    def marker(self, label: str) -> NDArray[np.float64]:
        """(n, 3) [m] of one marker, by its label exactly as in the file."""
        return self.positions_m[:, self.labels.index(label)]
