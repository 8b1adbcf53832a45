"""A session's recording as arrays: what every metric is computed from."""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Iterable

import numpy as np

from app.exceptions import InvalidInput
from app.motion.samples import CHANNEL_NAMES as CHANNELS
from app.motion.samples import SampleBlock


@dataclass(frozen=True)
class SessionSignals:
    """Recorded samples in SI units, in ``k`` order: ``t_s`` (n,) [s]; ``phase`` (n,) str
    ('approach', 'motion', 'stop'); ``q``, ``q_cmd`` (n, dof) [rad]; ``qd``, ``qd_cmd``
    (n, dof) [rad/s]; ``tau_motor``, ``tau_interaction`` (n, dof) [N·m]. A value the recorder
    stored as null (non-finite) is NaN."""

    t_s: np.ndarray
    phase: np.ndarray
    q: np.ndarray
    q_cmd: np.ndarray
    qd: np.ndarray
    qd_cmd: np.ndarray
    tau_motor: np.ndarray
    tau_interaction: np.ndarray

    @classmethod
    def from_samples(cls, rows: Iterable[dict], *, dof: int) -> SessionSignals:
        """From :func:`app.storage.sessions.iter_samples` rows (an empty session: n = 0)."""
        rows = list(rows)
        arrays = {name: np.array([r[name] for r in rows], dtype=float).reshape(len(rows), dof)
                  for name in CHANNELS}
        return cls(t_s=np.array([r["t_s"] for r in rows], dtype=float),
                   phase=np.array([r["phase"] for r in rows], dtype=str), **arrays)

    @classmethod
    def from_block(cls, block: SampleBlock) -> SessionSignals:
        """From the stored samples (:func:`app.storage.samples.read_samples`)."""
        return cls(t_s=np.asarray(block.t_s, dtype=float),
                   phase=block.phase_names().astype(str),
                   **{name: np.asarray(block.values[name], dtype=float) for name in CHANNELS})

    @classmethod
    def from_columns(cls, columns: dict[str, list], *, dof: int) -> SessionSignals:
        """From ``{"t_s": [...], "phase": [...], "q": [[...], ...], ...}`` (None -> NaN)."""
        n = len(columns["t_s"])
        return cls(t_s=np.array(columns["t_s"], dtype=float),
                   phase=np.array(columns["phase"], dtype=str),
                   **{name: np.array(columns[name], dtype=float).reshape(n, dof)
                      for name in CHANNELS})

    @property
    def n(self) -> int:
        return int(self.t_s.size)

    @property
    def rate_hz(self) -> float:
        """The recording rate: 1 / median sample interval (NaN with fewer than 2 samples)."""
        if self.n < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t_s)))

    def select(self, mask: np.ndarray) -> SessionSignals:
        """The samples where ``mask`` (n,) is true."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.n,):
            raise InvalidInput("mask", f"shape {mask.shape}", f"shape ({self.n},)")
        return SessionSignals(**{name: getattr(self, name)[mask]
                                 for name in ("t_s", "phase", *CHANNELS)})

    def motion(self) -> SessionSignals:
        """The exercise itself: the 'motion' phase (without the approach to the start pose)."""
        return self.select(self.phase == "motion")
