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

import numpy as np

from app.motion.drivers import BlockDriver, Driver, JointState, JointStates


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

    def __post_init__(self):
        if self.kind not in ("frozen_encoder", "stale_data", "torque_spike", "driver_fault"):
            raise ValueError(f"unknown fault kind {self.kind!r}")


class FaultInjection:
    """``driver`` with ``fault`` injected; every other call passes through. Wrapping a fast
    block driver (the twin's dry run), it is one too, and breaks the blocks the same way."""

    def __new__(cls, driver: Driver, fault: Fault):
        if cls is FaultInjection and isinstance(driver, BlockDriver) and not driver.realtime:
            cls = _BlockFaultInjection
        return super().__new__(cls)

    def __init__(self, driver: Driver, fault: Fault):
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
        fields = {name: value.copy() for name, value in zip(JointStates._fields[:6], states)}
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

    def __getattr__(self, name: str):
        # only for what this class does not define: the inner driver's own extras
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def configure_interaction(self, law, *, weight_support: float = 0.0,
                              inertia_kg_m2=None) -> None:
        self.inner.configure_interaction(law, weight_support=weight_support,
                                         inertia_kg_m2=inertia_kg_m2)

    def compensation(self):
        return self.inner.compensation()

    def command_interaction(self, command) -> None:
        self.inner.command_interaction(command)

    def reset_fault(self) -> None:
        self.fault = replace(self.fault, at_s=np.inf)
        self._held = None
        self.inner.reset_fault()

    def enable(self):
        self.inner.enable()
        return self.read()

    def command(self, q, qd):
        self.inner.command(q, qd)

    def sync(self):
        self.inner.sync()

    def hold(self):
        self.inner.hold()

    def disable(self):
        self.inner.disable()

    def close(self):
        self.inner.close()


class _BlockFaultInjection(FaultInjection):
    """:class:`FaultInjection` of a fast block driver."""

    def run_block(self, q: np.ndarray, qd: np.ndarray) -> JointStates:
        return self._broken(self.inner.run_block(q, qd))

    def run_block_interaction(self, command) -> JointStates:
        return self._broken(self.inner.run_block_interaction(command))

    def rewind(self, k: int) -> JointState:
        state = self.inner.rewind(k)
        if self._held is not None and self._held.t_s > state.t_s:
            self._held = None               # the fault is not yet on at the rewound sample
        return self.read()
