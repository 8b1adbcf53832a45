"""What goes wrong with a simulated drive, and its watchdogs: the faults a test injects (a drive
fault, a lost enable, a stopped heartbeat, a dead drive, a blocked or weak joint), the consumer of
the console's heartbeat (0x1016) and the ramps its own clock runs when SYNC stops.

A mixin of :class:`app.drives.simulated_drive.SimulatedDrive` (its lock, state, axis, node).
"""

from __future__ import annotations

import math
import time

from app.drives import cia402
from app.drives.cia402 import State


class DriveFaults:
    """Fault injection and watchdogs for a SimulatedDrive."""

    # -- faults a test injects --------------------------------------------------------------------
    def inject_fault(self, code: int = 0x2310, *, persist: bool = False) -> None:
        """A drive fault and an EMCY with ``code``: fault reaction (the quick-stop ramp) when
        moving, then fault, power off. ``persist``: the cause stays (a reset does not clear the
        fault) until ``clear_cause``."""
        with self._lock:
            if persist:
                self.cause = code
            if self.state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
                return
            self._pending = None
            moving = self.state in (State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE)
            self.state = State.FAULT_REACTION_ACTIVE if moving else State.FAULT
            if not moving:
                self._power_off()
            self.error_register = cia402.error_register_from_emcy(code)
            if self.alive:
                self.node.emcy.send(code, self.error_register)
                self.emcy_sent.append(code)

    def clear_cause(self) -> None:
        """The fault's cause is gone: the next fault reset clears it."""
        with self._lock:
            self.cause = None

    def weaken(self, max_torque_per_mille: float | None = 2.0) -> None:
        """The power stage delivers at most this torque (a current limit, a failing motor
        phase; None: its configured 0x6072 again): the joint lags its targets."""
        with self._lock:
            self._weak = max_torque_per_mille

    def jam(self, jammed: bool = True) -> None:
        """The joint is blocked (or free again): it stops following its targets."""
        with self._lock:
            self.axis.jammed = jammed

    def lose_enable(self) -> None:
        """The drive's enable input (e.g. STO) opens: it drops to switch on disabled, no EMCY."""
        with self._lock:
            self.state, self._pending = State.SWITCH_ON_DISABLED, None
            self._power_off()

    def stop_heartbeat(self) -> None:
        """Only the heartbeat stops; SDO and PDOs go on."""
        self.node.nmt.stop_heartbeat()

    def kill(self) -> None:
        """The drive dies: nothing more from it, no heartbeat, no PDO, no SDO, no EMCY."""
        with self._lock:
            self.alive = False
            self.node.nmt.stop_heartbeat()
            if self.node_id in self.network:
                del self.network[self.node_id]

    # -- the master's heartbeat -------------------------------------------------------------------
    def _consume_master(self, entry: int) -> None:
        master, timeout_ms = (entry >> 16) & 0x7F, entry & 0xFFFF
        if self._master_cob is not None:
            self.network.unsubscribe(self._master_cob, self._on_master_heartbeat)
            self._master_cob = None
        self._master_seen = None
        self._master_timeout_s = timeout_ms * 1e-3
        if timeout_ms:
            self._master_cob = 0x700 + master
            self.network.subscribe(self._master_cob, self._on_master_heartbeat)

    def _on_master_heartbeat(self, can_id, data, timestamp) -> None:
        self._master_seen = timestamp

    def free_run(self) -> None:
        """Without SYNC a drive's own clock still runs its ramps: a quick stop or a fault
        reaction brakes to its end (called by the drives' clock)."""
        with self._lock:
            now = time.perf_counter()
            if not self.alive or now - self._last_step < 2 * self._period_s:
                return
            self._settle()
            dt, self._last_step = (min(now - self._last_step, 0.01)
                                   if math.isfinite(self._last_step) else self._period_s), now
            if self.state is State.QUICK_STOP_ACTIVE:
                if self.axis.brake(dt, self._quick_stop_decel):
                    self.state = State.SWITCH_ON_DISABLED
            elif self.state is State.FAULT_REACTION_ACTIVE:
                if self.axis.brake(dt, self._quick_stop_decel):
                    self.state = State.FAULT

    def check_master(self, now: float) -> None:
        """Heartbeat consumer: monitoring starts with the first heartbeat (CiA 301); a miss
        is a fault with EMCY 0x8130, and monitoring waits for the next heartbeat."""
        seen = self._master_seen
        if seen is not None and self.alive and now - seen > self._master_timeout_s:
            self._master_seen = None
            if self.state is not State.FAULT:
                self.inject_fault(0x8130)
