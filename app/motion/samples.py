"""The one shape of recorded motion: its channels, named once, and blocks of samples.

A sample is what the controller publishes at the record rate: its index ``k`` in the session,
driver time ``t_s``, the ``phase`` and one (dof,) vector per channel of :data:`CHANNELS`, in SI
units (rad, rad/s, N·m), and the interaction ``mode`` in effect (an index into :data:`MODES`:
``passive`` wherever the robot is position-controlled, the approach and every stop included).
The worker's messages, storage, metrics, reports and every export derive their fields from
:data:`CHANNELS`; degrees appear only at the edges, through :func:`edge_values` (the one
converter). Add a channel here and in :func:`channel_values`, and it is recorded, stored and
exported; its ``fill`` is what a sample stored before the channel existed reads as.

The interaction channels: ``tau_cmd`` is the interaction command's torque at the measured state,
stiffness·(q_ref − q) + damping·(qd_ref − qd) + tau_ff (the robot's own compensation and the ROM
walls come on top, inside the driver; NaN under position control); ``assistance`` the robot's
assistance level per joint, 0..1: 1 under position control (passive, the approach, stops), the
assist-as-needed level in ``assist``, 0 in ``transparent`` and ``resist``; ``tau_patient`` the
patient's own joint torque where the driver knows it (the twin's simulated patient), else NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:                    # the interaction law imports numba: only its types here
    from app.motion.drivers import JointState
    from app.motion.interaction import InteractionCommand

# "stop": every tick of a stop (braking, the settling to rest, the power-off's sample);
# "back_off": the spasm response's move after a resistance stop (app.control.braking).
PHASES = ("approach", "motion", "stop", "back_off")
# The interaction modes (app.interaction.modes takes its names from here).
MODES = ("passive", "transparent", "assist", "resist")


class Channel(NamedTuple):
    """One recorded vector: ``name`` (SI, as stored), its SI ``unit``, the ``edge`` name with
    the unit served at the edges, whether it is an angle (rad -> deg at the edges), and
    ``fill``: the value of a sample stored before the channel existed (every such session ran
    passive, position-controlled)."""

    name: str
    unit: str
    edge: str
    angle: bool
    fill: float = math.nan


CHANNELS = (Channel("q", "rad", "q_deg", True), Channel("q_cmd", "rad", "q_cmd_deg", True),
            Channel("qd", "rad/s", "qd_deg_s", True),
            Channel("qd_cmd", "rad/s", "qd_cmd_deg_s", True),
            Channel("tau_motor", "N·m", "tau_motor_nm", False),
            Channel("tau_interaction", "N·m", "tau_interaction_nm", False),
            Channel("tau_cmd", "N·m", "tau_cmd_nm", False),
            Channel("assistance", "1", "assistance", False, 1.0),
            Channel("tau_patient", "N·m", "tau_patient_nm", False))
CHANNEL_NAMES = tuple(c.name for c in CHANNELS)
CHANNEL = {c.name: c for c in CHANNELS}


def channel_values(state: JointState, q_cmd: ArrayLike, qd_cmd: ArrayLike, *,
                   command: InteractionCommand | None = None,
                   assistance: ArrayLike | None = None) -> dict[str, NDArray[np.float64]]:
    """The channels of one tick: the measured :class:`JointState` and the set-points sent
    (copies: the caller's arrays may be reused); ``command``: the interaction command sent
    (an ``InteractionCommand`` of (dof,) fields; None under position control) and its
    ``assistance`` (dof,) (None: 1 under position control, 0 in an interaction mode)."""
    q, qd = np.array(state.q, dtype=float), np.array(state.qd, dtype=float)
    if command is None:
        tau_cmd = np.full_like(q, np.nan)
        level = np.ones_like(q) if assistance is None else np.array(assistance, dtype=float)
    else:
        tau_cmd = (command.stiffness * (command.q - q) + command.damping * (command.qd - qd)
                   + command.tau_ff).astype(float)
        level = np.zeros_like(q) if assistance is None else np.array(assistance, dtype=float)
    patient = state.tau_patient
    return {"q": q, "q_cmd": np.array(q_cmd, dtype=float), "qd": qd,
            "qd_cmd": np.array(qd_cmd, dtype=float),
            "tau_motor": np.array(state.tau_motor, dtype=float),
            "tau_interaction": np.array(state.tau_interaction, dtype=float),
            "tau_cmd": tau_cmd, "assistance": level,
            "tau_patient": np.full_like(q, np.nan) if patient is None
            else np.array(patient, dtype=float)}


def filled(values: dict[str, NDArray[np.float64]], n: int,
           dof: int) -> dict[str, NDArray[np.float64]]:
    """``values`` with every channel of :data:`CHANNELS` it lacks at its ``fill`` ((n, dof)):
    a block stored before the channel existed."""
    out = dict(values)
    for channel in CHANNELS:
        if channel.name not in out:
            out[channel.name] = np.full((n, dof), channel.fill)
    return out


def edge_values(channel: Channel, values: NDArray[np.float64]) -> NDArray[np.float64]:
    """A channel's SI values in the unit of its edge name (angles in degrees)."""
    return np.degrees(values) if channel.angle else values


@dataclass(frozen=True)
class Sample:
    """One published sample and the run's status at it (``stop_reason`` once it ended)."""

    k: int
    t_s: float
    phase: int                       # index into PHASES
    values: dict[str, NDArray[np.float64]]    # channel name -> (dof,) SI
    status: str = "running"
    stop_reason: str | None = None
    mode: int = 0                    # index into MODES: the control in effect

    def __getitem__(self, name: str) -> NDArray[np.float64] | int | float | str | None:
        """``sample["q"]``, and the scalar fields by name (``tick`` is ``k``)."""
        if name in self.values:
            return self.values[name]
        value: int | float | str | None = getattr(self, "k" if name == "tick" else name)
        return value


@dataclass(frozen=True)
class SampleBlock:
    """Consecutive samples ``k0 .. k0 + n - 1`` of one session: ``t_s`` (n,) [s], ``phase``
    (n,) uint8 codes into ``phases`` (names), ``values`` channel -> (n, dof) float64, SI,
    ``mode`` (n,) uint8 codes into :data:`MODES` (None given: every sample passive)."""

    k0: int
    t_s: NDArray[np.float64]
    phase: NDArray[np.uint8]
    values: dict[str, NDArray[np.float64]]
    phases: tuple[str, ...] = PHASES
    mode: NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        if self.mode is None:
            object.__setattr__(self, "mode", np.zeros(self.t_s.shape[0], dtype=np.uint8))

    @property
    def modes(self) -> NDArray[np.uint8]:
        """``mode``, typed as never None (``__post_init__`` fills it)."""
        assert self.mode is not None, "SampleBlock.__post_init__ fills mode"
        return self.mode

    @property
    def n(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def dof(self) -> int:
        return int(next(iter(self.values.values())).shape[1])

    @property
    def k(self) -> NDArray[np.int64]:
        return np.arange(self.k0, self.k0 + self.n)

    def phase_names(self) -> NDArray[np.object_]:
        return np.array(self.phases, dtype=object)[self.phase]

    def mode_names(self) -> NDArray[np.object_]:
        return np.array(MODES, dtype=object)[self.modes]

    def last(self) -> Sample:
        return Sample(self.k0 + self.n - 1, float(self.t_s[-1]), int(self.phase[-1]),
                      {name: v[-1] for name, v in self.values.items()},
                      mode=int(self.modes[-1]))

    def head(self, n: int) -> SampleBlock:
        """The first ``n`` samples."""
        return SampleBlock(self.k0, self.t_s[:n], self.phase[:n],
                           {name: v[:n] for name, v in self.values.items()}, self.phases,
                           self.modes[:n])

    @classmethod
    def of(cls, samples: list[Sample]) -> SampleBlock:
        """Consecutive samples (k contiguous) stacked into one block."""
        return cls(samples[0].k, np.array([s.t_s for s in samples], dtype=float),
                   np.array([s.phase for s in samples], dtype=np.uint8),
                   {name: np.array([s.values[name] for s in samples], dtype=float)
                    for name in CHANNEL_NAMES}, PHASES,
                   np.array([s.mode for s in samples], dtype=np.uint8))

    @classmethod
    def empty(cls, dof: int) -> SampleBlock:
        return cls(0, np.zeros(0), np.zeros(0, dtype=np.uint8),
                   {name: np.zeros((0, dof)) for name in CHANNEL_NAMES})

    @classmethod
    def concatenate(cls, blocks: list[SampleBlock], dof: int) -> SampleBlock:
        """Blocks in k order as one (their phase codes mapped onto one name list)."""
        if not blocks:
            return cls.empty(dof)
        phases = list(PHASES)
        codes = []
        for block in blocks:
            for name in block.phases:
                if name not in phases:
                    phases.append(name)
            remap = np.array([phases.index(name) for name in block.phases], dtype=np.uint8)
            codes.append(remap[block.phase])
        return cls(blocks[0].k0, np.concatenate([b.t_s for b in blocks]),
                   np.concatenate(codes).astype(np.uint8),
                   {name: np.concatenate([b.values[name] for b in blocks])
                    for name in blocks[0].values}, tuple(phases),
                   np.concatenate([b.modes for b in blocks]).astype(np.uint8))

    def select(self, mask: NDArray[np.bool_]) -> tuple[NDArray[np.int64], SampleBlock]:
        """(k, the samples where ``mask``): k no longer contiguous, so returned beside."""
        return self.k[mask], SampleBlock(self.k0, self.t_s[mask], self.phase[mask],
                                         {n: v[mask] for n, v in self.values.items()},
                                         self.phases, self.modes[mask])
