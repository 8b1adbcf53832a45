"""The ``Driver`` protocol and the measured joint state: what the controller needs of a robot.

The MuJoCo twin, the CANopen driver and the unit-test fake implement it. The planner, the
supervisor and the API never know which one runs. Angles rad, velocities rad/s, torques N·m at
the joint (after the reducer), time s on the driver's own clock.

A control period is: ``read()`` the state, decide, ``command(q, qd)``, ``sync()``. ``sync()``
starts the next period: a real-time driver waits for it (wall clock or bus SYNC); the twin in
fast mode simply advances its physics by one period.

A fast simulated driver may also be a :class:`BlockDriver`: it runs a block of periods on the
set-points it is given and hands back every state it measured (:class:`JointStates`); the
controller checks the block with the supervisor exactly as it would tick by tick and, when a
check trips at some tick, rewinds the driver to that tick. Set-points never depend on the
measurements until something trips, so the outcome is the tick-by-tick one, sample for sample.

An :class:`InteractionDriver` also takes interaction commands (impedance about a set-point, or
torque, :mod:`app.motion.interaction`); an :class:`InteractionBlockDriver` runs blocks of them
(the law that reads the measurement runs inside the driver, every physics step).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:                    # the interaction law imports numba: only its types here
    from app.motion.interaction import InteractionCommand, InteractionLaw


class JointState(NamedTuple):
    """One sample of what the robot measures.

    t_s: driver clock [s]; seq: sample counter, +1 for every new measurement (a counter that
    stops while time goes on is stale data); q, qd: joint angles [rad] and velocities [rad/s]
    (dof,); tau_motor: motor torque at the joint [N·m] (dof,); tau_interaction: torque the robot
    exerts on the patient's arm through the cuffs [N·m] (dof,); fault: the driver's fault, if any;
    tau_patient: the torque the patient's own arm produces at each joint [N·m] (dof,), where the
    driver knows it (the twin's simulated patient), else None.
    A NamedTuple: one is made every control tick, and a tuple is the cheapest immutable record;
    change fields with ``state._replace(...)``.
    """

    t_s: float
    seq: int
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    tau_motor: NDArray[np.float64]
    tau_interaction: NDArray[np.float64]
    fault: str | None = None
    tau_patient: NDArray[np.float64] | None = None


class JointStates(NamedTuple):
    """Consecutive samples of one driver, stacked: the fields of :class:`JointState` with a
    leading axis of ``n`` samples (t_s, seq (n,); q, qd, tau_motor, tau_interaction (n, dof)).
    ``fault`` is the last sample's: a block ends at the driver's first fault; ``tau_patient``
    (n, dof) or None."""

    t_s: NDArray[np.float64]
    seq: NDArray[np.int64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    tau_motor: NDArray[np.float64]
    tau_interaction: NDArray[np.float64]
    fault: str | None = None
    tau_patient: NDArray[np.float64] | None = None

    @classmethod
    def of(cls, state: JointState) -> JointStates:
        """One sample as a block of one (views of its arrays)."""
        return cls(np.array((state.t_s,)), np.array((state.seq,)), state.q[None],
                   state.qd[None], state.tau_motor[None], state.tau_interaction[None],
                   state.fault, None if state.tau_patient is None else state.tau_patient[None])

    @property
    def n(self) -> int:
        return len(self.t_s)

    def head(self, n: int) -> JointStates:
        """The first ``n`` samples (the fault only if the last sample is among them)."""
        fault = self.fault if n >= self.n else None
        patient = None if self.tau_patient is None else self.tau_patient[:n]
        return JointStates(self.t_s[:n], self.seq[:n], self.q[:n], self.qd[:n],
                           self.tau_motor[:n], self.tau_interaction[:n], fault, patient)

    def row(self, k: int) -> JointState:
        """Sample ``k`` as a :class:`JointState` (array fields are views)."""
        return JointState(float(self.t_s[k]), int(self.seq[k]), self.q[k], self.qd[k],
                          self.tau_motor[k], self.tau_interaction[k],
                          self.fault if k == self.n - 1 else None,
                          None if self.tau_patient is None else self.tau_patient[k])


class DriverFault(Exception):
    """A driver cannot carry out a request (not enabled, faulted, bus lost)."""


@runtime_checkable
class Driver(Protocol):
    """A robot the controller can run. ``dof`` joints, one command per ``period_s``."""

    dof: int
    period_s: float
    realtime: bool

    def enable(self) -> JointState:
        """Power the joints and hold the measured pose; returns the first state."""

    def read(self) -> JointState:
        """The latest measured state (never blocks)."""

    def command(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> None:
        """Set-points for the coming period: q [rad], qd [rad/s], each (dof,)."""

    def sync(self) -> None:
        """Start the next control period (wait for it when real-time)."""

    def hold(self) -> None:
        """Hold the measured pose with power on (after a protective stop)."""

    def disable(self) -> None:
        """Remove power from the joints (brakes on where fitted). Safe to call at any time."""

    def reset_fault(self) -> None:
        """Clear a latched driver fault; only the explicit resume path calls this."""

    def close(self) -> None:
        """Release the robot (disable, free the bus or the simulation)."""


@runtime_checkable
class BlockDriver(Driver, Protocol):
    """A fast simulated driver that runs many control periods in one call."""

    def run_block(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> JointStates:
        """One period per row of the set-points q, qd ((k, dof)): sample k is the state
        measured before set-point k is applied. Ends early only at a driver fault (its sample
        is the last, and its set-point is not applied)."""

    def rewind(self, k: int) -> JointState:
        """Put the driver back exactly where it was at sample ``k`` of the last block."""


@runtime_checkable
class InteractionDriver(Driver, Protocol):
    """A driver that takes interaction commands (:mod:`app.motion.interaction`): impedance about
    a set-point, or torque, under a law of walls and compensation. The twin and the CANopen
    driver implement it (the CANopen driver as CST torques, 0x6071)."""

    def configure_interaction(self, law: InteractionLaw, *, weight_support: float = 0.0,
                              inertia_kg_m2: ArrayLike | None = None) -> None:
        """The ROM walls and friction compensation (an ``InteractionLaw``) for the commands;
        ``weight_support`` 0..1 of the arm's weight carried; ``inertia_kg_m2`` (dof,) sizes a
        driver's own loops where it needs it."""

    def compensation(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The friction the law compensates, from the robot's model: Coulomb [N·m] and viscous
        [N·m·s/rad], each (dof,)."""

    def command_interaction(self, command: InteractionCommand) -> None:
        """An ``InteractionCommand`` for the coming period (each field (dof,)). A position
        ``command`` afterwards returns to position control (a stop brakes on it)."""


@runtime_checkable
class InteractionBlockDriver(InteractionDriver, BlockDriver, Protocol):
    """A fast simulated driver that also runs a block of interaction commands."""

    def run_block_interaction(self, command: InteractionCommand) -> JointStates:
        """:meth:`BlockDriver.run_block` for an ``InteractionCommand`` whose fields are (k, dof)."""
