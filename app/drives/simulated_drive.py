"""A simulated CiA 402 servo drive: the test double of the drive, on a real CAN bus.

A canopen ``LocalNode`` with the drive's EDS answers SDO, NMT and sends its heartbeat; that is
all the library does for a slave. The rest is here, as a drive's firmware does it: the CiA 402
state machine on controlwords (SDO or RPDO), the PDOs exactly as the master configured them over
SDO (read from the object dictionary when NMT starts the node; PDO parameters are refused while
operational), SYNC handling (advance the motor one interpolation period, sample, send the
synchronous TPDOs, latch the synchronous RPDOs), the master-heartbeat consumer (0x1016), EMCY on
faults, software position limits (0x607D) and the quick-stop ramp (0x6085, option code 2).

Where hardware is less kind than an ideal model, so is this drive: a state transition takes
effect ``transition_s`` after its controlword (at the next SYNC or read after that); a fault goes
through *fault reaction active* (braking on the quick-stop ramp, 0x605E = 2) before *fault*; a
fault whose cause persists (``inject_fault(persist=True)``) is not cleared by a reset; the
following error is monitored (0x6065 window, 0x6066 time: EMCY 0x8611); a target beyond the
software limits is a fault (EMCY 0x8612), not a silent clamp; an incremental encoder counts from
0 at power-up wherever the joint is; a joint without a brake falls under gravity when its power
stage is off; an NMT command addressed to another node leaves this one alone.
"""

from __future__ import annotations

import math
import struct
import threading
import time

from canopen.sdo import SdoAbortedError

from app.drives import cia402
from app.drives.cia402 import State
from app.drives.drive_faults import DriveFaults
from app.drives.servo_model import ServoAxis
from app.drives.site import JointDrive
from app.drives.startup import SYNC_COB_ID
from app.drives.units import INT16_MAX, INT16_MIN, DriveUnits

_PDO_PARAMETERS = range(0x1400, 0x1C00)
_STRUCT_CODES = {0x02: "b", 0x03: "h", 0x04: "i", 0x05: "B", 0x06: "H", 0x07: "I"}
_LIVE = (cia402.STATUSWORD, cia402.MODES_DISPLAY, cia402.POSITION_ACTUAL, cia402.VELOCITY_ACTUAL,
         cia402.TORQUE_ACTUAL, cia402.ERROR_REGISTER, cia402.TARGET_POSITION, cia402.CONTROLWORD)
FOLLOWING_ERROR, REFERENCE_LIMIT = 0x8611, 0x8612          # EMCY codes (CiA 402)
_ABORT_STATE = 0x08000022          # "data cannot be transferred: present device state"
_ABORT_VALUE = 0x06090030          # "value range of parameter exceeded"
_REST_COUNTS_S = 1000.0            # slower than this a joint is at rest (0.14-0.44°/s here)


class SimulatedDrive(DriveFaults):
    """The drive of ``drive`` (a site JointDrive) on ``network``, its joint at ``q0`` [rad].

    inertia_kgm2 and friction_nm_s_rad load the joint; bandwidth_hz is the position loop's;
    gravity_nm the load's weight about the joint [N·m, joint coordinates] (felt only with the
    power off: an unbraked joint falls); transition_s the time a state transition takes.
    enabled_at_start_offset_counts: the drive is found in operation enabled (CSP) at power-up,
    its target this far from where it stands (left so by an earlier run)."""

    def __init__(self, network, drive: JointDrive, eds_path, *, q0: float,
                 inertia_kgm2: float = 0.05, friction_nm_s_rad: float = 0.2,
                 bandwidth_hz: float = 60.0, gravity_nm: float = 0.0,
                 transition_s: float = 0.002, enabled_at_start_offset_counts: int | None = None):
        self.joint, self.node_id, self.network = drive.joint, drive.node_id, network
        self.node = network.create_node(drive.node_id, str(eds_path))
        units = drive.units
        self.node.data_store[cia402.MOTOR_RATED_TORQUE] = {
            0: round(units.rated_torque_nm * 1000).to_bytes(4, "little")}
        per_mille_nm = units.nm_per_per_mille
        true_counts = float(DriveUnits([units]).counts_from_q([q0])[0])
        # An incremental encoder starts counting at 0 wherever the joint stands.
        # (A drive left enabled never lost power: its count is the one it had.)
        self.power_up_offset_counts = (true_counts if drive.encoder == "incremental"
                                       and enabled_at_start_offset_counts is None else 0.0)
        self.brake = drive.brake
        self._gravity_accel = (gravity_nm / inertia_kgm2 * units.direction
                               * units.counts_per_rad)
        self._transition_s = transition_s
        self._counts_per_rev = units.counts_per_rev
        self._velocity_word = 1.0               # counts/s per unit of 0x606C (see 0x60A9)
        self._pending: tuple[State, float] | None = None
        self._enabled_at_start = enabled_at_start_offset_counts
        self.cause: int | None = None              # a fault cause that persists
        self._window, self._window_s, self._beyond_s = math.inf, 0.0, 0.0
        self._last_step = -math.inf
        self._weak: float | None = None
        self.axis = ServoAxis(
            position=true_counts - self.power_up_offset_counts,
            accel_per_torque=per_mille_nm * units.counts_per_rad / inertia_kgm2,
            friction_per_velocity=friction_nm_s_rad / (units.counts_per_rad * per_mille_nm),
            bandwidth_hz=bandwidth_hz)
        self.state = State.NOT_READY_TO_SWITCH_ON
        self.controlword, self.mode, self.target, self.error_register = 0, 0, 0, 0
        self.torque_offset = self.target_torque = 0         # per mille (0x60B2, 0x6071)
        self.alive = True
        self.emcy_sent: list[int] = []
        self._lock = threading.RLock()
        self._nmt = "INITIALISING"
        self._sync_rpdos, self._event_rpdos, self._tpdos = [], [], []
        self._applied: dict[int, float | None] = {}
        self._syncs = 0
        self._period_s, self._max_torque, self._limits = 0.001, 1000.0, (-2**31, 2**31 - 1)
        self._quick_stop_decel = 1.0
        self._master_cob, self._master_timeout_s, self._master_seen = None, 0.0, None
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        network.subscribe(SYNC_COB_ID, self._on_sync)
        network.subscribe(0, self._on_nmt)

    def boot(self) -> None:
        """Power-up: boot-up message, NMT pre-operational, CiA 402 switch on disabled (or, left
        enabled by an earlier run, operation enabled in CSP with a stale target)."""
        self.node.nmt.state = "INITIALISING"
        self.node.nmt.state = "PRE-OPERATIONAL"
        self._nmt = self.node.nmt.state
        with self._lock:
            self.state = State.SWITCH_ON_DISABLED
            if self._enabled_at_start is not None:
                self.state, self.mode = State.OPERATION_ENABLED, cia402.CYCLIC_SYNCHRONOUS_POSITION
                self.controlword = cia402.Command.ENABLE_OPERATION
                self.axis.hold_here()
                self.target = self.position_counts + self._enabled_at_start

    @property
    def position_counts(self) -> int:
        return round(self.axis.position)

    # -- the bus ----------------------------------------------------------------------------------
    def _on_sync(self, can_id, data, timestamp) -> None:
        with self._lock:
            if not self.alive or self._nmt != "OPERATIONAL":
                return
            self._settle()
            self._last_step = time.perf_counter()
            axis, period = self.axis, self._period_s
            limit = self._max_torque if self._weak is None else self._weak
            if self.state is State.OPERATION_ENABLED and self.mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE:
                axis.drive_torque(period, self.target_torque, limit)
            elif self.state is State.OPERATION_ENABLED:
                axis.follow(period, limit, self.torque_offset)
                self._monitor_following(period)
            elif self.state is State.QUICK_STOP_ACTIVE:
                if axis.brake(period, self._quick_stop_decel):
                    self.state = State.SWITCH_ON_DISABLED        # option code 2
            elif self.state is State.FAULT_REACTION_ACTIVE:
                if axis.brake(period, self._quick_stop_decel):
                    self.state = State.FAULT                     # 0x605E = 2, then power off
            elif self.brake:
                axis.power_off()
            else:
                axis.fall(period, self._gravity_accel)
            values = self._values()
            self._syncs += 1
            send = self.network.send_message
            for every, cob, layout, indices in self._tpdos:
                if self._syncs % every == 0:
                    send(cob, layout.pack(*[values[i] for i in indices]))
            for pdo in self._sync_rpdos:
                if pdo.timestamp != self._applied.get(pdo.cob_id):
                    self._applied[pdo.cob_id] = pdo.timestamp
                    self._receive(pdo)
            if self.state is State.OPERATION_ENABLED and self.mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE:
                if not self._limits[0] <= axis.position <= self._limits[1]:
                    self.inject_fault(REFERENCE_LIMIT)          # torque mode: the position
            elif self.state is State.OPERATION_ENABLED:
                low, high = self._limits
                if not low <= self.target <= high:
                    self.inject_fault(REFERENCE_LIMIT)          # no silent clamp
                axis.latch(min(max(self.target, low), high))

    def _monitor_following(self, period_s: float) -> None:
        """Following error beyond 0x6065 for longer than 0x6066: a fault, EMCY 0x8611."""
        if abs(self.axis.following_error) > self._window:
            self._beyond_s += period_s
            if self._beyond_s > self._window_s:
                self.inject_fault(FOLLOWING_ERROR)
        else:
            self._beyond_s = 0.0

    def _power_off(self) -> None:
        """The power stage off: the brake holds the joint, or it is left to fall."""
        if self.brake:
            self.axis.power_off()
        else:
            self.axis.torque = 0.0

    def _settle(self) -> None:
        """Under the lock: a requested transition takes effect once its time has passed."""
        if self._pending is not None and time.perf_counter() >= self._pending[1]:
            new, self._pending = self._pending[0], None
            self._enter(new)

    def _values(self) -> dict[int, int]:
        axis = self.axis
        return {cia402.STATUSWORD: cia402.statusword_from_state(
                    self.state, csp=self.mode == cia402.CYCLIC_SYNCHRONOUS_POSITION),
                cia402.MODES_DISPLAY: self.mode, cia402.POSITION_ACTUAL: round(axis.position),
                cia402.VELOCITY_ACTUAL: round(axis.velocity / self._velocity_word),
                cia402.TORQUE_ACTUAL: min(max(round(axis.torque), INT16_MIN), INT16_MAX),
                cia402.ERROR_REGISTER: self.error_register, cia402.TARGET_POSITION: self.target,
                cia402.CONTROLWORD: self.controlword}

    def _receive(self, pdo) -> None:
        for var in pdo.map:
            if var.index == cia402.TARGET_POSITION:
                self.target = var.raw
            elif var.index == cia402.TORQUE_OFFSET:
                self.torque_offset = var.raw
            elif var.index == cia402.TARGET_TORQUE:
                self.target_torque = var.raw
            elif var.index == cia402.CONTROLWORD:
                self._apply_controlword(var.raw)

    def _on_event_rpdo(self, pdo) -> None:
        with self._lock:
            if self.alive and self._nmt == "OPERATIONAL":
                self._receive(pdo)

    def _apply_controlword(self, word: int) -> None:
        now_state = self._pending[0] if self._pending is not None else self.state
        new = cia402.next_state(now_state, word, self.controlword)
        self.controlword = word
        if self.state is State.FAULT and self.cause is not None:
            return                                # the cause persists: the reset is refused
        if new is now_state:
            return
        if new is State.QUICK_STOP_ACTIVE and self.axis.velocity == 0.0:
            new = State.SWITCH_ON_DISABLED        # a ramp of no length (option code 2)
        self._pending = (new, time.perf_counter() + self._transition_s)
        if self._transition_s <= 0:
            self._settle()

    def _enter(self, new: State) -> None:
        if new is self.state:
            return
        if new is State.OPERATION_ENABLED:
            self.axis.hold_here()
            self._beyond_s = 0.0
        if self.state is State.FAULT:
            self.error_register = 0
            self.node.emcy.reset()
        if new not in (State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE):
            self._power_off()
        self.state = new

    def _on_nmt(self, can_id, data, timestamp) -> None:
        with self._lock:
            if not self.alive:
                return
            before, self._nmt = self._nmt, self.node.nmt.state
            if self._nmt == "OPERATIONAL" and before != "OPERATIONAL":
                self._start_pdos()
            elif (before == "OPERATIONAL" and self._nmt != "OPERATIONAL"
                  and self.state is State.OPERATION_ENABLED):
                self.state = State.QUICK_STOP_ACTIVE     # lost its master: brake
            # An NMT command to another node changes nothing here.

    def _start_pdos(self) -> None:
        """NMT start: take the PDO map, the interpolation period and the limits the master
        wrote over SDO from the object dictionary."""
        sdo = self.node.sdo
        self.node.rpdo.read()
        self.node.tpdo.read()
        rpdos = [p for p in self.node.rpdo.map.values() if p.enabled]
        self._sync_rpdos = [p for p in rpdos if p.trans_type <= 240]
        self._event_rpdos = [p for p in rpdos if p.trans_type > 240]
        for pdo in self._event_rpdos:
            if self._on_event_rpdo not in pdo.callbacks:
                pdo.add_callback(self._on_event_rpdo)
        self._tpdos = [(p.trans_type, p.cob_id, _layout(p), [v.index for v in p.map])
                       for p in self.node.tpdo.map.values()
                       if p.enabled and 1 <= p.trans_type <= 240]
        self._applied = {p.cob_id: p.timestamp for p in self._sync_rpdos}
        period = sdo[cia402.INTERPOLATION_PERIOD]
        self._period_s = period[1].raw * 10.0 ** period[2].raw
        self._max_torque = float(sdo[cia402.MAX_TORQUE].raw)
        self._limits = (sdo[cia402.SOFTWARE_POSITION_LIMIT][1].raw,
                        sdo[cia402.SOFTWARE_POSITION_LIMIT][2].raw)
        self._quick_stop_decel = float(sdo[cia402.QUICK_STOP_DECELERATION].raw)
        window = sdo[cia402.FOLLOWING_ERROR_WINDOW].raw
        self._window = math.inf if window == 0xFFFFFFFF else float(window)
        self._window_s = sdo[cia402.FOLLOWING_ERROR_TIMEOUT].raw * 1e-3
        si_velocity = (sdo[SI_UNIT_VELOCITY].raw if SI_UNIT_VELOCITY in self.node.object_dictionary
                       else None)
        self._velocity_word = _counts_s_per_velocity_word(si_velocity, self._counts_per_rev)

    def _on_read(self, index, subindex, od):
        if index in _LIVE:
            with self._lock:
                self._settle()
                return self._values()[index]
        return None

    def _on_write(self, index, subindex, od, data) -> None:
        if index in _PDO_PARAMETERS and self._nmt == "OPERATIONAL":
            raise SdoAbortedError(_ABORT_STATE)
        if index == cia402.MODES_OF_OPERATION:
            mode = od.decode_raw(data)
            if mode not in (cia402.CYCLIC_SYNCHRONOUS_POSITION, cia402.CYCLIC_SYNCHRONOUS_TORQUE):
                raise SdoAbortedError(_ABORT_VALUE)          # the modes this drive has
            with self._lock:
                if mode != self.mode and abs(self.axis.velocity) > _REST_COUNTS_S and \
                        self.state is State.OPERATION_ENABLED:
                    raise SdoAbortedError(_ABORT_STATE)      # a switch only at rest
                self.axis.hold_here()
                self.mode = mode
        elif index == cia402.CONTROLWORD:
            with self._lock:
                self._apply_controlword(od.decode_raw(data))
        elif index == cia402.TARGET_POSITION:
            self.target = od.decode_raw(data)
        elif index == cia402.HEARTBEAT_CONSUMER and subindex == 1:
            self._consume_master(od.decode_raw(data))



SI_UNIT_VELOCITY = 0x60A9
_RPM = 0x00B44700          # CiA 303-2: revolutions (0xB4) per minute (0x47), prefix in bits 24-31


def _counts_s_per_velocity_word(si_unit: int | None, counts_per_rev: int) -> float:
    """Encoder counts/s per unit of the velocity words a drive reports, from its 0x60A9 (SI
    unit velocity): motor rpm times 10^prefix (as an EPOS4), else counts/s."""
    if si_unit is None or si_unit & 0x00FFFFFF != _RPM:
        return 1.0
    prefix = struct.unpack("b", bytes([si_unit >> 24]))[0]
    return counts_per_rev / 60.0 * 10.0 ** prefix


def _layout(pdo) -> struct.Struct:
    """The frame layout of a PDO as mapped: whole-byte integer objects, little-endian."""
    codes = []
    for var in pdo.map:
        code = _STRUCT_CODES.get(var.od.data_type)
        if code is None or var.length != struct.calcsize(code) * 8:
            raise SdoAbortedError(0x06040041)            # "object cannot be mapped to the PDO"
        codes.append(code)
    return struct.Struct("<" + "".join(codes))
