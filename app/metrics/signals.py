"""A session's recording as arrays: what every metric is computed from."""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Iterable

import numpy as np

from app.exceptions import InvalidInput
from app.motion.samples import CHANNEL, MODES, SampleBlock
from app.motion.samples import CHANNEL_NAMES as CHANNELS


@dataclass(frozen=True)
class SessionSignals:
    """Recorded samples in SI units, in ``k`` order: ``t_s`` (n,) [s]; ``phase`` (n,) str
    ('approach', 'motion', 'stop'); ``q``, ``q_cmd`` (n, dof) [rad]; ``qd``, ``qd_cmd``
    (n, dof) [rad/s]; ``tau_motor``, ``tau_interaction``, ``tau_cmd``, ``tau_patient`` (n, dof)
    [N·m]; ``assistance`` (n, dof) 0..1; ``mode`` (n,) str (passive, transparent, assist,
    resist). A value the recorder stored as null (non-finite) is NaN; a channel left out (a
    caller's arrays, an older recording) is at its fill (:data:`app.motion.samples.CHANNELS`),
    the mode passive."""

    t_s: np.ndarray
    phase: np.ndarray
    q: np.ndarray
    q_cmd: np.ndarray
    qd: np.ndarray
    qd_cmd: np.ndarray
    tau_motor: np.ndarray
    tau_interaction: np.ndarray
    tau_cmd: np.ndarray | None = None
    assistance: np.ndarray | None = None
    tau_patient: np.ndarray | None = None
    mode: np.ndarray | None = None

    def __post_init__(self):
        n, dof = self.q.shape[0], (self.q.shape[1] if self.q.ndim == 2 else 0)
        for name in CHANNELS:
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full((n, dof), CHANNEL[name].fill))
        if self.mode is None:
            object.__setattr__(self, "mode", np.full(n, MODES[0]))

    @classmethod
    def from_samples(cls, rows: Iterable[dict], *, dof: int) -> SessionSignals:
        """From :func:`app.storage.sessions.iter_samples` rows (an empty session: n = 0)."""
        rows = list(rows)
        arrays = {name: np.array([r[name] for r in rows], dtype=float).reshape(len(rows), dof)
                  for name in CHANNELS}
        return cls(t_s=np.array([r["t_s"] for r in rows], dtype=float),
                   phase=np.array([r["phase"] for r in rows], dtype=str),
                   mode=np.array([r.get("mode", MODES[0]) for r in rows], dtype=str), **arrays)

    @classmethod
    def from_block(cls, block: SampleBlock) -> SessionSignals:
        """From the stored samples (:func:`app.storage.samples.read_samples`)."""
        return cls(t_s=np.asarray(block.t_s, dtype=float),
                   phase=block.phase_names().astype(str), mode=block.mode_names().astype(str),
                   **{name: np.asarray(block.values[name], dtype=float) for name in CHANNELS})

    @classmethod
    def from_columns(cls, columns: dict[str, list], *, dof: int) -> SessionSignals:
        """From ``{"t_s": [...], "phase": [...], "q": [[...], ...], ...}`` (None -> NaN)."""
        n = len(columns["t_s"])
        return cls(t_s=np.array(columns["t_s"], dtype=float),
                   phase=np.array(columns["phase"], dtype=str),
                   mode=np.array(columns["mode"], dtype=str) if "mode" in columns else None,
                   **{name: np.array(columns[name], dtype=float).reshape(n, dof)
                      for name in CHANNELS if name in columns})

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
                                 for name in ("t_s", "phase", "mode", *CHANNELS)})

    def motion(self) -> SessionSignals:
        """The exercise itself: the 'motion' phase (without the approach to the start pose)."""
        return self.select(self.phase == "motion")
