"""Fault injection: a ``Driver`` wrapper that breaks the state it passes on, at a set time.

For the supervisor's tests, the benchmark and demonstrations; it wraps any driver (the twin, the
CANopen driver) so the real controller and supervisor meet the fault exactly as they would. It
wraps the interaction protocols too (:class:`app.motion.InteractionDriver`, and
:class:`~app.motion.InteractionBlockDriver` for a fast twin): interaction commands pass through
and the states they return are broken the same way, so a fault can be injected in every mode.
What a driver offers beyond the protocols (the twin's arm model, its simulated patient) is
reached through the wrapper.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.motion.drivers import (BlockDriver, Driver, InteractionBlockDriver, InteractionDriver,
                                JointState, JointStates)

if TYPE_CHECKING:                    # the interaction law imports numba: only its types here
    from app.motion.interaction import InteractionCommand, InteractionLaw

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Fault:
    """One fault from ``at_s`` on (driver clock): kind 'frozen_encoder' (q and qd repeat),
    'stale_data' (the same sample, seq included, repeats), 'torque_spike' (``torque_nm`` added to
    joint ``joint``'s interaction torque for ``duration_s``) or 'driver_fault' (``reason``)."""

    kind: str
    at_s: float
    joint: int = 0
    torque_nm: float = 0.0
    duration_s: float = 0.02
    reason: str = "injected drive fault"

    def __post_init__(self) -> None:
        if self.kind not in ("frozen_encoder", "stale_data", "torque_spike", "driver_fault"):
            raise ValueError(f"unknown fault kind {self.kind!r}")


class FaultInjection:
    """``driver`` with ``fault`` injected; every other call passes through. Wrapping a fast
    block driver (the twin's dry run), it is one too, and breaks the blocks the same way."""

    def __new__(cls, driver: Driver, fault: Fault) -> FaultInjection:
        if cls is FaultInjection and isinstance(driver, BlockDriver) and not driver.realtime:
            cls = _BlockFaultInjection
        return super().__new__(cls)

    def __init__(self, driver: Driver, fault: Fault) -> None:
        self.inner, self.fault = driver, fault
        self.dof, self.period_s, self.realtime = driver.dof, driver.period_s, driver.realtime
        self._held: JointState | None = None

    def read(self) -> JointState:
        return self._broken(JointStates.of(self.inner.read())).row(0)

    def _broken(self, states: JointStates) -> JointStates:
        """``states`` as the fault makes them look from ``at_s`` on."""
        f, t = self.fault, states.t_s
        on = t >= f.at_s - 1e-12
        if not on.any():
            return states
        first = int(on.argmax())
        if f.kind == "driver_fault":        # the drive reports it; the block ends there
            return states.head(first + 1)._replace(fault=states.fault or f.reason)
        fields: dict[str, np.ndarray] = {name: getattr(states, name).copy()
                                         for name in JointStates._fields[:6]}
        if f.kind in ("frozen_encoder", "stale_data"):
            if self._held is None:
                self._held = states.row(first)
            held = self._held
            names = ("q", "qd") if f.kind == "frozen_encoder" else JointStates._fields[:6]
            for name in names:
                fields[name][first:] = getattr(held, name)
        else:
            spike = on & (t < f.at_s + f.duration_s)
            fields["tau_interaction"][spike, f.joint] += f.torque_nm
        return JointStates(**fields, fault=states.fault)

    def __getattr__(self, name: str) -> Any:    # whatever the inner driver has: Any
        # only for what this class does not define: the inner driver's own extras
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    # The interaction calls reach an inner interaction driver (a run in an interaction mode is
    # given one): casts for the type checker, nothing checked at run time.
    def configure_interaction(self, law: InteractionLaw, *, weight_support: float = 0.0,
                              inertia_kg_m2: ArrayLike | None = None) -> None:
        cast(InteractionDriver, self.inner).configure_interaction(
            law, weight_support=weight_support, inertia_kg_m2=inertia_kg_m2)

    def compensation(self) -> tuple[FloatArray, FloatArray]:
        return cast(InteractionDriver, self.inner).compensation()

    def command_interaction(self, command: InteractionCommand) -> None:
        cast(InteractionDriver, self.inner).command_interaction(command)

    def reset_fault(self) -> None:
        self.fault = replace(self.fault, at_s=np.inf)
        self._held = None
        self.inner.reset_fault()

    def enable(self) -> JointState:
        self.inner.enable()
        return self.read()

    def command(self, q: FloatArray, qd: FloatArray) -> None:
        self.inner.command(q, qd)

    def sync(self) -> None:
        self.inner.sync()

    def hold(self) -> None:
        self.inner.hold()

    def disable(self) -> None:
        self.inner.disable()

    def close(self) -> None:
        self.inner.close()


class _BlockFaultInjection(FaultInjection):
    """:class:`FaultInjection` of a fast block driver (``inner`` is a :class:`BlockDriver`:
    ``__new__`` chose this class for one; the interaction block call reaches an inner
    interaction block driver; casts for the type checker)."""

    def run_block(self, q: FloatArray, qd: FloatArray) -> JointStates:
        return self._broken(cast(BlockDriver, self.inner).run_block(q, qd))

    def run_block_interaction(self, command: InteractionCommand) -> JointStates:
        inner = cast(InteractionBlockDriver, self.inner)
        return self._broken(inner.run_block_interaction(command))

    def rewind(self, k: int) -> JointState:
        state = cast(BlockDriver, self.inner).rewind(k)
        if self._held is not None and self._held.t_s > state.t_s:
            self._held = None               # the fault is not yet on at the rewound sample
        return self.read()
