"""What a run records at the control rate.

A tick only keeps a reference to the measured state (drivers hand out fresh arrays) and the
set-point it sent; every ``_BLOCK`` ticks those are stacked into arrays in one vectorised step,
so recording costs well under a microsecond a tick and a long session stays compact. Each
stacked block is folded into the run's statistics as it is recorded (:class:`RunStats`), so the
summary at the end reads those instead of the whole recording.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from app.control.run_stats import RunStats
from app.motion.drivers import JointState, JointStates
from app.motion.samples import PHASES

if TYPE_CHECKING:                    # types only
    from app.kinematics import Robot

__all__ = ["PHASES", "Recording", "recording_csv"]

FloatArray = NDArray[np.float64]
# One tick kept as sent: t_s, phase, the measured state, q_cmd, qd_cmd.
_Tick = tuple[float, int, JointState, FloatArray, FloatArray]

_BLOCK = 1000
_FIELDS = ("q", "qd", "q_cmd", "qd_cmd", "tau_motor", "tau_interaction", "tau_patient")


class Recording:
    """Per tick: t_s, phase (index into PHASES), q, qd, q_cmd, qd_cmd, tau_motor,
    tau_interaction, tau_patient (NaN where the driver does not know it) (n, dof). ``power_off_t_s``: when a stop removed power (driver time; the
    sample recorded then is the last), None while power stayed on."""

    def __init__(self, capacity: int, dof: int):
        self.dof = dof
        self.power_off_t_s: float | None = None
        self._pending: list[_Tick] = []
        self._blocks: list[dict[str, np.ndarray]] = []
        self._cache: dict[str, np.ndarray] | None = None
        self._stats = RunStats(dof)
        self.n = 0

    def append(self, t_s: float, phase: int, state: JointState, q_cmd: FloatArray,
               qd_cmd: FloatArray) -> None:
        self._pending.append((t_s, phase, state, q_cmd, qd_cmd))
        self.n += 1
        self._cache = None
        if len(self._pending) >= _BLOCK:
            self._stack()

    def extend(self, phase: int, states: JointStates, q_cmd: FloatArray,
               qd_cmd: FloatArray) -> None:
        """Record a block of ticks at once: :class:`JointStates` and the set-points sent after
        each ((n, dof)); the arrays are kept as they are (the caller hands them over)."""
        if states.n == 0:
            return
        self._stack()
        self._add({
            "t_s": states.t_s, "phase": np.full(states.n, phase, dtype=np.int8),
            "q": states.q, "qd": states.qd, "q_cmd": q_cmd, "qd_cmd": qd_cmd,
            "tau_motor": states.tau_motor, "tau_interaction": states.tau_interaction,
            "tau_patient": (np.full_like(states.q, np.nan) if states.tau_patient is None
                            else states.tau_patient)})
        self.n += states.n
        self._cache = None

    def _add(self, block: dict[str, np.ndarray]) -> None:
        self._blocks.append(block)
        self._stats.add(block)

    def stats(self) -> RunStats:
        """The statistics of every sample recorded so far."""
        self._stack()
        return self._stats

    def _stack(self) -> None:
        rows = self._pending
        if not rows:
            return
        states = [r[2] for r in rows]
        self._add({
            "t_s": np.array([r[0] for r in rows]),
            "phase": np.array([r[1] for r in rows], dtype=np.int8),
            "q": np.array([s.q for s in states]), "qd": np.array([s.qd for s in states]),
            "q_cmd": np.array([r[3] for r in rows]), "qd_cmd": np.array([r[4] for r in rows]),
            "tau_motor": np.array([s.tau_motor for s in states]),
            "tau_interaction": np.array([s.tau_interaction for s in states]),
            "tau_patient": np.array([np.full(self.dof, np.nan) if s.tau_patient is None
                                     else s.tau_patient for s in states])})
        self._pending = []

    def _arrays(self) -> dict[str, np.ndarray]:
        if self._cache is None:
            self._stack()
            if self._blocks:
                self._cache = {k: np.concatenate([b[k] for b in self._blocks])
                               for k in self._blocks[0]}
                self._blocks = [self._cache]
            else:
                self._cache = {"t_s": np.zeros(0), "phase": np.zeros(0, dtype=np.int8),
                               **{k: np.zeros((0, self.dof)) for k in _FIELDS}}
        return self._cache

    @property
    def t_s(self) -> np.ndarray:
        return self._arrays()["t_s"]

    @property
    def phase(self) -> np.ndarray:
        return self._arrays()["phase"]

    def __getattr__(self, name: str) -> np.ndarray:
        if name in _FIELDS:
            return self._arrays()[name]
        raise AttributeError(name)

    def last_command(self) -> tuple[FloatArray, FloatArray] | None:
        """The latest (q_cmd, qd_cmd), without stacking."""
        if self._pending:
            return self._pending[-1][3], self._pending[-1][4]
        if self.n:
            arrays = self._arrays()
            return arrays["q_cmd"][-1], arrays["qd_cmd"][-1]
        return None

    def last_q(self) -> FloatArray | None:
        """The latest measured q (dof,), without stacking; None before the first sample."""
        if self._pending:
            return self._pending[-1][2].q
        if self._blocks:
            q: FloatArray = self._blocks[-1]["q"][-1]
            return q
        return None

    def tracking_error(self) -> FloatArray:
        """q_cmd - q (n, dof) [rad]."""
        error: FloatArray = self.q_cmd - self.q
        return error


def recording_csv(recording: Recording, robot: Robot) -> str:
    """One row per recorded sample: ``t_s``, ``phase``, then per joint ``q_deg.<joint>``,
    ``q_cmd_deg.<joint>``, ``anatomical_deg.<joint>`` (of the measured q) and
    ``tau_interaction_nm.<joint>`` (CONTRACT.md)."""
    blocks = {"q_deg": np.degrees(recording.q), "q_cmd_deg": np.degrees(recording.q_cmd),
              "anatomical_deg": np.degrees(robot.anatomical_from_q(recording.q)),
              "tau_interaction_nm": recording.tau_interaction}
    header = ["t_s", "phase"] + [f"{name}.{joint}" for name in blocks
                                 for joint in robot.joint_names]
    out = io.StringIO()
    out.write(",".join(header) + "\n")
    if recording.n:
        body = io.StringIO()
        np.savetxt(body, np.column_stack(list(blocks.values())), delimiter=",", fmt="%.10g")
        phases = np.array(PHASES)[recording.phase]
        for t, phase, line in zip(recording.t_s, phases, body.getvalue().splitlines()):
            out.write(f"{t:.6f},{phase},{line}\n")
    return out.getvalue()
