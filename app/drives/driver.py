"""``CanopenDriver``: the ``Driver`` protocol over CiA 402 servo drives, one CANopen node per joint.

Start-up (on the first ``enable``): every drive NMT pre-operational, checked (CiA 402 device,
CSP supported, rated torque as in the site file), heartbeat producer and consumer, software
position limits from the robot's device limits, quick-stop ramp, CSP mode and interpolation
period, the PDO map (``app.drives.startup``); then NMT operational and the bus cycle
(``app.drives.cycle``): SYNC at the control rate, produced here. ``enable`` then steps every drive
through the CiA 402 state machine to *operation enabled* with its target set to where it stands.

``read`` never blocks: the latest complete sample. ``sync`` waits for the next one. Faults latch
in ``JointState.fault`` and quick-stop the drives; only ``reset_fault`` sends the fault reset.

A joint with an incremental encoder (site file ``encoder``) reads an arbitrary count at power-up:
``enable`` refuses it until ``reference`` has been given the clinician-confirmed pose the arm
stands in, or ``restore_references`` has found a stored reference the drive proves still valid
(``app.drives.referencing``; both before the first ``enable``: the software limits are written
in referenced counts).
"""

from __future__ import annotations

import dataclasses
import gc
import time

import can
import numpy as np

from app.motion.interaction import InteractionCommand, robot_torque
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from app.motion.drivers import DriverFault, JointState
from app.drives import cia402
from app.drives.bus import (open_network, reader_threads, socketcan_problems,
                            use_realtime_priority)
from app.drives.cycle import BusCycle
from app.drives.recovery import recovery_problem, referenced_offsets, statuswords_now
from app.drives.referencing import (AxisReference, confirmed_references, restored_references,
                                    unreferenced_message)
from app.drives.site import DriveSite, load_site
from app.drives.startup import configure_drive
from app.exceptions import InvalidInput

_STATE_TIMEOUT_S = 1.0
_REST_RAD_S = np.radians(0.5)          # a joint this slow is at rest (as the stop's REST_SPEED)


# The console's position loop through CST torques after interaction commands [Hz]: slow
# beside the SYNC period (the torque lands one period late), so it stays damped at 4 ms.
_POSITION_LOOP_HZ = 5.0


class CanopenDriver:
    """``robot`` on the drives of ``site`` over the canopen ``network`` (connected)."""

    realtime = True

    def __init__(self, robot, site: DriveSite, network, *, owns_network: bool = True,
                 priority: int | None = None, missed_syncs_tolerated: int = 0):
        if site.robot != robot.id or len(site.joints) != robot.dof:
            raise InvalidInput("site", site.source, f"a site file for {robot.id}")
        self.robot, self.site, self.network = robot, site, network
        self.dof, self.period_s = robot.dof, site.period_s
        self.nodes = [network.add_node(j.node_id, str(site.eds_path)) for j in site.joints]
        self._cycle = BusCycle(network, self.nodes, site, priority=priority,
                               missed_syncs_tolerated=missed_syncs_tolerated)
        self._joint_units = [j.units for j in site.joints]
        self._set_units()
        # An incremental encoder's count means nothing until the joint is referenced.
        self.referenced = [j.encoder == "absolute" for j in site.joints]
        self.reference_offsets_counts: dict[str, int] = {}
        self.references: dict[str, AxisReference] = {}     # incremental axes: made or lost
        self.reference_events: list[AxisReference] = []    # every one, in order (to store)
        use_realtime_priority(priority, reader_threads(network))
        self._owns_network = owns_network
        self.owned: list = []                      # closed after the driver (simulated drives)
        self._started = self._closed = self._frozen = False
        self._read_seq = self._synced_seq = 0

    @classmethod
    def connect(cls, robot, *, interface: str = "socketcan", channel="can0",
                site: DriveSite | None = None, tx_queue_frames: int | None = None,
                **options) -> CanopenDriver:
        """The driver of ``robot`` on a new bus: ``interface`` 'socketcan' (``channel`` can0,
        vcan0, ...) or 'virtual'; ``site`` defaults to models/drives/<robot>.toml. Options:
        ``priority``, the SCHED_FIFO priority of the SYNC and bus-reading threads (None:
        ordinary); ``missed_syncs_tolerated``, SYNCs in a row a drive may leave unanswered
        before it is silent (0: the first one, a fault within two periods);
        ``tx_queue_frames``: the simulated transmit queue on 'virtual' (SocketCAN: the
        interface's txqueuelen, checked here with its echo)."""
        site = site if site is not None else load_site(robot)
        if interface == "socketcan":
            problems = socketcan_problems(channel, frames_per_period=len(site.joints) + 3)
            if problems:
                raise DriverFault("; ".join(problems))
        return cls(robot, site, open_network(interface=interface, channel=channel,
                                             receive_own_messages=True, bitrate=site.bitrate,
                                             tx_queue_frames=tx_queue_frames),
                   **options)

    # -- the protocol -----------------------------------------------------------------------------
    def reference(self, q_ref, *, by_whom: str | None = None) -> dict[str, int]:
        """The clinician (``by_whom``) confirms the arm stands at ``q_ref`` [rad] (dof,): every
        incremental joint's present count becomes that angle, and a fresh power marker goes
        into its drive. Before the first ``enable`` only. Returns the referenced zero offsets
        [counts] by joint id; ``references`` holds the whole record (to store per station)."""
        self._before_start("reference the joints")
        offsets = referenced_offsets(self.nodes, self.site, q_ref, self._cycle.names)
        self._apply_references(confirmed_references(self.nodes, self.site, q_ref, offsets,
                                                    by_whom=by_whom))
        return dict(self.reference_offsets_counts)

    def restore_references(self, stored) -> dict[str, AxisReference]:
        """Reuse the stored references (``stored``: this station's rows for this robot, from
        ``app.storage.drive_references``) of the axes whose drives still hold the stored
        power marker; every other incremental axis stays unreferenced, with the reason in
        ``references``. Before the first ``enable`` only."""
        self._before_start("restore the references")
        found = restored_references(self.nodes, self.site, stored)
        self._apply_references(found)
        return found

    def _before_start(self, what: str) -> None:
        if self._started:
            raise DriverFault(f"{what} before the first enable (the software limits are "
                              "written in referenced counts at start-up)")

    def _apply_references(self, found: dict[str, AxisReference]) -> None:
        for j, drive in enumerate(self.site.joints):
            axis = found.get(drive.joint)
            if axis is None:
                continue
            self.references[drive.joint] = axis
            self.reference_events.append(axis)
            if axis.referenced and axis.zero_offset_counts is not None:
                self._joint_units[j] = dataclasses.replace(
                    drive.units, zero_offset_counts=axis.zero_offset_counts)
                self.referenced[j] = True
                self.reference_offsets_counts[drive.joint] = axis.zero_offset_counts
        self._set_units()

    def enable(self) -> JointState:
        cycle = self._cycle
        if cycle.fault is not None:
            raise DriverFault(f"{cycle.fault}; resume (reset the fault) before enabling")
        unreferenced = [(cycle.names[j], self.site.joints[j].joint)
                        for j, ok in enumerate(self.referenced) if not ok]
        if unreferenced:
            raise DriverFault(unreferenced_message(unreferenced, self.references))
        if not self._started:
            self._start_up()
        elif not self._cycle.monitoring:
            raise DriverFault("the start-up did not finish; close the driver and start again")
        if cycle.expected_mode != cia402.CYCLIC_SYNCHRONOUS_POSITION:
            self._back_to_csp()                         # enabling always starts in CSP
        cycle.hold(self._measured_counts())
        self._wait_samples(2, "before enabling")       # the drives hold their own position
        deadline = time.perf_counter() + _STATE_TIMEOUT_S
        while True:
            if cycle.fault is not None:
                raise DriverFault(f"{cycle.fault}; while enabling")
            states = [_state(cycle, j) for j in range(self.dof)]
            waiting = [j for j, s in enumerate(states) if s is not cia402.State.OPERATION_ENABLED]
            if not waiting:
                break
            for j in waiting:
                if states[j] is cia402.State.FAULT:
                    raise DriverFault(f"{cycle.names[j]}: in fault, statusword "
                                      f"{cia402.describe_statusword(cycle.status[j])}; the "
                                      "explicit resume resets it")
                command = cia402.command_towards_enabled(states[j])
                if command is not None and not cycle.send_controlword(command, [j]):
                    raise DriverFault(f"{cycle.fault}; while enabling")
            if time.perf_counter() > deadline:
                raise DriverFault("; ".join(
                    f"{cycle.names[j]} did not reach operation enabled, statusword "
                    f"{cia402.describe_statusword(cycle.status[j])}" for j in waiting))
            self._wait_samples(1, "while enabling")
        cycle.expect_enabled = True
        self._wait_samples(1, "after enabling")
        return self.read()

    def read(self) -> JointState:
        cycle = self._cycle
        state, fault = cycle.snapshot, cycle.fault
        self._read_seq = state.seq
        return state if fault is None else state._replace(fault=fault)

    def command(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Targets for the next SYNC (CSP: position only; the drives interpolate the velocity
        from successive targets). Ignored unless enabled and unfaulted. A command that misses
        its SYNC is carried on one period at the last step (``statistics['missed_commands']``).
        After interaction commands the drives are in CST, and a drive switches modes only at
        rest: the console then closes a stiff position loop itself (``_POSITION_LOOP_HZ``)
        through CST torques, so a stop from an interaction mode brakes on its set-points."""
        cycle = self._cycle
        if cycle.expect_enabled and cycle.fault is None:
            if cycle.expected_mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE:
                self._torque_position_loop(q, qd)
                return
            cycle.stream(self.units.counts_from_q(q))

    def _torque_position_loop(self, q: np.ndarray, qd: np.ndarray) -> None:
        stiffness, damping = self._loop_gains
        zero = np.zeros(self.dof)
        self.command_interaction(InteractionCommand(np.asarray(q, float), np.asarray(qd, float),
                                                    stiffness, damping, zero))

    # -- interaction commands (app.motion.interaction) ------------------------------------------
    def configure_interaction(self, law, *, weight_support: float = 0.0,
                              inertia_kg_m2: np.ndarray) -> None:
        """The walls and compensation for :meth:`command_interaction` (an
        :class:`app.motion.interaction.InteractionLaw`). ``weight_support`` is accepted for the
        protocol; the console carries no arm weight on the drives in this version.
        ``inertia_kg_m2`` (dof,) sizes the console's position loop for position commands in CST
        (the robot's model: reflected rotor inertia plus a rough arm's)."""
        inertia = np.asarray(inertia_kg_m2, dtype=float)
        omega = 2.0 * np.pi * _POSITION_LOOP_HZ
        self._loop_gains = (omega ** 2 * inertia, 2.0 * omega * inertia)
        self._law = law.table()
        # the compiled law loaded now, at rest: its first call (numba's cache) must not take a
        # control period of the motion (the bus's SYNC schedule would miss its deadlines)
        zeros = np.zeros(self.dof)
        robot_torque(np.zeros(5 * self.dof), zeros, zeros, self._law, np.empty(self.dof))

    @property
    def torque_limits_nm(self) -> np.ndarray:
        """Each joint's torque limit [N·m] (dof,): the motor's rated torque through its reducer,
        the drives' max torque (0x6072) at its default 1000 ‰, where CST saturates."""
        return np.array([j.nm_per_per_mille * 1000.0 for j in self.units.joints])

    def compensation(self) -> tuple[np.ndarray, np.ndarray]:
        """The friction the law compensates [N·m], [N·m·s/rad] (dof,): none here (the site file
        has no friction model of the drives)."""
        return np.zeros(self.dof), np.zeros(self.dof)

    def command_interaction(self, command) -> None:
        """An interaction set-point (each (dof,)) as CST target torques (0x6071): the law
        (:func:`app.motion.interaction.robot_torque`) on the latest measurement, every period.
        The first one switches the drives to CST, which needs the arm at rest."""
        law = getattr(self, "_law", None)
        if law is None:
            raise DriverFault("command_interaction before configure_interaction")
        cycle = self._cycle
        if cycle.expected_mode != cia402.CYCLIC_SYNCHRONOUS_TORQUE:
            self.set_mode("cst")
        state = self.read()
        tau = np.empty(self.dof)
        robot_torque(command.rows()[0], np.ascontiguousarray(state.q, dtype=float),
                     np.ascontiguousarray(state.qd, dtype=float), law, tau)
        self.command_torque(tau)            # each drive saturates at its max torque (0x6072)

    def sync(self) -> None:
        """Wait for the sample after the one last read: the answers to the next SYNC. A late
        SYNC is waited for (up to 5 periods; a fault ends the wait at once): a controller that
        ran on would put its next target on the bus before this one."""
        cycle = self._cycle
        cycle.wait_fresh(max(self._read_seq, self._synced_seq), 5 * self.period_s)
        self._synced_seq = cycle.seq

    # -- torque modes, for interaction control ----------------------------------------------------
    MODES = {"csp": cia402.CYCLIC_SYNCHRONOUS_POSITION, "cst": cia402.CYCLIC_SYNCHRONOUS_TORQUE}

    def set_mode(self, mode: str) -> None:
        """Switch every drive to ``mode``: 'csp' (cyclic synchronous position, the default) or
        'cst' (cyclic synchronous torque, 0x6071), only with the arm at rest (every joint
        measured at most 0.5°/s): a switch in motion would step the torque. Into CST the
        target torque starts at the measured one; back to CSP the target is where the joint
        stands. Raises DriverFault naming the joint that moves, or a drive that refuses."""
        if mode not in self.MODES:
            raise InvalidInput("mode", mode, ", ".join(self.MODES))
        cycle, state = self._cycle, self.read()
        if not cycle.expect_enabled or state.fault is not None:
            raise DriverFault(f"switch modes enabled and unfaulted ({state.fault or 'not enabled'})")
        moving = [f"{cycle.names[j]} at {np.degrees(abs(v)):.2f}°/s"
                  for j, v in enumerate(state.qd) if not abs(v) <= _REST_RAD_S]
        if moving:
            raise DriverFault("mode switch only at rest (≤ 0.5°/s): " + ", ".join(moving))
        wanted = self.MODES[mode]
        cycle.hold(self._measured_counts())
        cycle.target_torques = self.units.per_mille_from_tau(state.tau_motor)
        cycle.expected_mode = None                 # either mode while the drives switch
        for j, node in enumerate(self.nodes):
            try:
                node.sdo[cia402.MODES_OF_OPERATION].raw = wanted
            except (SdoCommunicationError, SdoAbortedError, can.CanError) as exc:
                cycle.latch(f"{cycle.names[j]}: mode {wanted} refused: {exc}")
                raise DriverFault(cycle.fault) from None
        for _ in range(10):
            self._wait_samples(1, "after the mode switch")
            if all(m == wanted for m in cycle.mode):
                break
        else:
            cycle.latch(f"mode of operation display {cycle.mode}, not {wanted} as set")
            raise DriverFault(cycle.fault)
        cycle.expected_mode = wanted

    def _back_to_csp(self) -> None:
        cycle = self._cycle
        for j, node in enumerate(self.nodes):
            try:
                node.sdo[cia402.MODES_OF_OPERATION].raw = cia402.CYCLIC_SYNCHRONOUS_POSITION
            except (SdoCommunicationError, SdoAbortedError, can.CanError) as exc:
                raise DriverFault(f"{cycle.names[j]}: CSP refused: {exc}") from None
        cycle.target_torques = cycle.target_torques * 0
        cycle.expected_mode = cia402.CYCLIC_SYNCHRONOUS_POSITION

    def command_torque(self, tau_nm: np.ndarray) -> None:
        """CST: joint torques [N·m] (dof,) for the next SYNC (0x6071). Ignored unless enabled
        in 'cst' and unfaulted."""
        cycle = self._cycle
        if (cycle.expect_enabled and cycle.fault is None
                and cycle.expected_mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE):
            cycle.target_torques = self.units.per_mille_from_tau(tau_nm)

    def set_torque_offset(self, tau_nm: np.ndarray) -> None:
        """CSP: a torque feed-forward [N·m] (dof,) added to the drives' position loop (0x60B2),
        e.g. the arm's weight or an assistance; zero by default."""
        self._cycle.torque_offsets = self.units.per_mille_from_tau(tau_nm)

    def hold(self) -> None:
        cycle = self._cycle
        if cycle.expect_enabled and cycle.fault is None:
            cycle.hold(self._measured_counts())

    def disable(self) -> None:
        """Quick stop on every drive (a category 1 stop: each brakes on its quick-stop ramp,
        0x6085, then drops to switch on disabled, power off), whether or not the bus cycle
        runs; a frame the bus refuses is sent again every period. Does not wait. A joint
        without a brake (site file ``brake = false``) would fall: its drive holds it powered
        where it is measured instead (``unbraked_joints``); ``close`` switches it off."""
        cycle = self._cycle
        cycle.expect_enabled = False
        if self.network.bus is not None:             # None: closed, disconnected
            cycle.quick_stop_all()

    @property
    def unbraked_joints(self) -> tuple[str, ...]:
        """Joints without a holding brake: they fall when their power is removed."""
        return tuple(j.joint for j in self.site.joints if not j.brake)

    def reset_fault(self) -> None:
        """The explicit resume: to each drive in fault, the fault reset as CiA 402 wants it, a
        rising edge of bit 7 (0x0000, then 0x0080: a second reset after one that did not clear
        works too), whether or not the cycle runs; then clear the latch, only if every drive
        answers SYNC again, none is in fault, every heartbeat is fresh and the bus takes our
        frames; otherwise the fault stays, with the reason added to ``faults``. ``enable``
        then steps the drives up again."""
        cycle = self._cycle
        if cycle.fault is None:
            return
        errors = cycle.transmit_errors
        in_fault = [j for j, word in enumerate(statuswords_now(cycle, self.nodes))
                    if word & 0x08]
        cycle.send_controlword(cia402.Command.DISABLE_VOLTAGE, in_fault)
        cycle.send_controlword(cia402.Command.FAULT_RESET, in_fault)
        problem = recovery_problem(cycle, self.nodes, self.site)
        if problem is None and (cycle.transmit_errors != errors or cycle.quick_stop_pending):
            problem = f"CAN transmit still failing on {cycle.channel}"
        if problem is not None:
            cycle.latch(f"the fault reset did not clear it: {problem}", amend=True)
            return
        cycle.clear_fault()
        for node in self.nodes:
            node.emcy.reset()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        cycle = self._cycle
        if self._started:
            cycle.expect_enabled = False
            cycle.quick_stop_all(unbraked_too=True)     # the session is over: all power off
            deadline = time.perf_counter() + 0.5
            while time.perf_counter() < deadline and any(
                    cia402.state_or_none(w) in (cia402.State.OPERATION_ENABLED,
                                                cia402.State.QUICK_STOP_ACTIVE)
                    for j, w in enumerate(cycle.status) if j not in cycle.silent):
                cycle.wait_fresh(cycle.seq, 2 * self.period_s, until_fault=False)
            cycle.monitoring = False
            for j, node in enumerate(self.nodes):
                if j not in cycle.silent:
                    try:
                        node.nmt.state = "PRE-OPERATIONAL"
                        node.sdo[cia402.HEARTBEAT_CONSUMER][1].raw = 0
                    except (SdoCommunicationError, SdoAbortedError, can.CanError, OSError):
                        pass                   # the drive faults on the lost heartbeat itself
            cycle.stop()
        if self._owns_network:
            self.network.disconnect()
        for resource in self.owned:
            resource.close()
        if self._frozen:
            gc.unfreeze()

    # -- diagnostics ----------------------------------------------------------------------------
    @property
    def time_origin(self) -> float:
        """The ``time.perf_counter()`` at which the driver's clock (``JointState.t_s``) is 0."""
        return self._cycle._t0

    @property
    def faults(self) -> list[tuple[float, str]]:
        """Every distinct fault message since start, (driver time [s], message)."""
        return list(self._cycle.history)

    @property
    def statistics(self) -> dict:
        """Counters of the bus cycle; ``echo_read_late_max_s``: the latest the console's reader
        thread read one of the last 64 SYNC echoes (what a fault's detection time owes to the
        console's own scheduling, not to the drives)."""
        cycle = self._cycle
        return {"cycles": cycle.cycles, "samples": cycle.seq, "late_syncs": cycle.late_syncs,
                "unjudged_cycles": cycle.unjudged, "duplicate_frames": cycle.duplicate_frames,
                "missed_commands": cycle.missed_commands,
                "echo_read_late_max_s": max(cycle.read_lateness, default=0.0)}

    def statuswords(self) -> list[int]:
        """The latest statusword of every drive, from TPDO1."""
        return list(self._cycle.status)

    # -- internals --------------------------------------------------------------------------------
    def _set_units(self) -> None:
        self.units = self._cycle.units = self.site.drive_units(self._joint_units)
        ends = self.units.counts_from_q(self.robot.q_limits)     # (2, dof); direction may flip
        self.limit_counts = np.sort(ends, axis=0)

    def _start_up(self) -> None:
        cycle = self._cycle
        found = []
        for node, drive, units, lo, hi in zip(self.nodes, self.site.joints, self._joint_units,
                                              *self.limit_counts):
            try:
                found.append(configure_drive(node, dataclasses.replace(drive, units=units),
                                             self.site, limit_counts=(int(lo), int(hi))))
            except (SdoCommunicationError, SdoAbortedError, can.CanError, OSError) as exc:
                raise DriverFault(f"node {drive.node_id} ({drive.joint}): start-up SDO failed: "
                                  f"{exc}") from None
        found = [message for message in found if message]
        if found:
            raise DriverFault("; ".join(found) + "; start-up refused: enable again to start")
        # A full collection now, while nothing is cyclic yet, and what survives it frozen out
        # of later ones (until close): a full collection of a large process pauses every thread
        # for tens of ms, which the bus cycle cannot absorb.
        gc.collect()
        gc.freeze()
        self._frozen = True
        for node in self.nodes:
            node.nmt.timestamp = None                  # a boot-up message is no heartbeat
            node.nmt.state = "OPERATIONAL"
        cycle.start()
        self._started = True
        self._check_echo()
        self._wait_samples(1, "after NMT start")
        cycle.hold(self._measured_counts())
        deadline = time.perf_counter() + 3 * self.site.drive_heartbeat_timeout_ms * 1e-3
        while any(node.nmt.timestamp is None for node in self.nodes):
            if time.perf_counter() > deadline:
                silent = [cycle.names[j] for j, node in enumerate(self.nodes)
                          if node.nmt.timestamp is None]
                raise DriverFault(f"{', '.join(silent)}: no heartbeat after start-up")
            self._wait_samples(1, "waiting for heartbeats")
        cycle.monitoring = True

    def _check_echo(self) -> None:
        """The cycle judges by its own frames' echo: without one it cannot run."""
        cycle = self._cycle
        deadline = time.perf_counter() + 20 * self.period_s
        while cycle.echoes < 2:
            if time.perf_counter() > deadline:
                raise DriverFault(f"no echo of the console's own SYNC on {cycle.channel} within "
                                  f"{20 * self.period_s * 1e3:.0f} ms: the CAN adapter must echo "
                                  "transmitted frames (SocketCAN IFF_ECHO, python-can "
                                  f"receive_own_messages){'; ' + cycle.fault if cycle.fault else ''}")
            time.sleep(self.period_s / 4)

    def _measured_counts(self) -> np.ndarray:
        return self.units.counts_from_q(self._cycle.snapshot.q)

    def _wait_samples(self, count: int, what: str) -> None:
        cycle = self._cycle
        for _ in range(count):
            if not cycle.wait_fresh(cycle.seq, 10 * self.period_s):
                raise DriverFault(f"no complete sample from the drives {what}: "
                                  f"{cycle.fault or 'a drive does not answer SYNC'}")



def _state(cycle, j: int) -> cia402.State:
    """Drive ``j``'s state from its last statusword; an unknown word is a DriverFault."""
    word = cycle.status[j]
    try:
        return cia402.state_from_statusword(word)
    except ValueError:
        raise DriverFault(f"{cycle.names[j]}: statusword 0x{word:04X} is no CiA 402 state"
                          ) from None
