"""The bus cycle at the SYNC rate: targets out, SYNC, measurements in, and the watchdogs.

One thread keeps the schedule from start-up to close, whether or not a controller runs: each
period it sends every drive its target (RPDO1), then SYNC, and every few periods the console's
heartbeat. The drives answer SYNC with TPDO1 and TPDO2; when both have arrived from every drive,
the cycle's sample is published with ``seq`` + 1.

Which answers belong to which SYNC is decided by bus order, not by arrival time in this process:
the driver's bus echoes its own frames, so when the echo of SYNC k+1 is read, every frame sent
before it on the bus has been read too. At that echo, cycle k is judged: a drive with a TPDO
missing did not answer SYNC k within the period. The judgement is skipped (and counted) when the
console itself sent SYNC k or k+1 more than half a period late, or was stalled for 1 ms or more
between them (the SYNC thread naps 1 ms at a time and sees its naps overrun): then the drive
did not have its period. Heartbeats are judged at the same echo, against the SYNC's bus time.

A drive that did not answer, a stale heartbeat, an EMCY, a drive not in *operation enabled* while
it should be: each latches a fault (the first one is kept, the rest are in ``history``) and
quick-stops the drives at once, without waiting for the controller.

Every frame goes out through ``send`` (``app.drives.transmit``), which never raises. The SYNC
echo is the transmit path's watchdog: no echo of a SYNC ``sync_echo_timeout_ms`` (site file;
20 ms, 5 periods) after it was sent latches a fault (frames accepted but not reaching the
bus). No target goes out before the drives' measured positions are known (``hold``).
"""

from __future__ import annotations

import collections
import threading
import time

import numpy as np

from app.motion.drivers import JointState
from app.drives import cia402
from app.drives.bus import use_realtime_priority
from app.drives.site import DriveSite
from app.drives.transmit import TransmitPath
from app.drives.startup import RPDO_LAYOUT, SYNC_COB_ID, TARGET, TPDO_STRUCTS, cob_id

_SPIN_S = 0.0002            # the last stretch before a SYNC deadline is waited out actively
_NAP_S = 0.001              # the SYNC thread wakes at least this often: it sees stalls
_STALL_S = 0.001            # a period with a stall this long is not judged
_REBASE = 0.25              # a SYNC this late (in periods) moves the schedule
_HISTORY = 64
_LATE_LIMIT = 5             # consecutive SYNCs late by half a period: the schedule is lost


class BusCycle(TransmitPath):
    """The SYNC schedule and watchdogs for ``nodes`` (canopen RemoteNodes, in joint order)."""

    def __init__(self, network, nodes, site: DriveSite, *, priority: int | None = None,
                 missed_syncs_tolerated: int = 0, channel=None):
        self.network, self.nodes, self.site = network, list(nodes), site
        self.channel = channel if channel is not None else getattr(network.bus, "channel_info",
                                                                   "the CAN bus")
        self.priority, self.missed_syncs_tolerated = priority, missed_syncs_tolerated
        self.names = [f"node {j.node_id} ({j.joint})" for j in site.joints]
        self.units = site.units
        n = len(self.nodes)
        self.period_s = site.period_s
        self._full = (1 << (2 * n)) - 1
        self._lock = threading.Lock()
        self.fresh = threading.Condition(self._lock)
        self.status = [0] * n
        self.mode = [0] * n
        self._pos, self._vel, self._torque = [0] * n, [0] * n, [0] * n
        self.targets: np.ndarray | None = None      # None: nothing measured yet, none sent
        self._targets_lock = threading.Lock()
        self._quick_stop_due: set[int] = set()       # joints whose quick stop is still unsent
        # Per mille of rated torque: the CSP feed-forward (0x60B2) and the CST target (0x6071).
        self.torque_offsets = np.zeros(n, dtype=np.int64)
        self.target_torques = np.zeros(n, dtype=np.int64)
        self.expected_mode = cia402.CYCLIC_SYNCHRONOUS_POSITION
        self.transmit_errors = 0
        self._streamed = self._streaming = self._carried = False
        self._sent = self._sent_before = self.targets
        self._rpdo_ids = [cob_id(RPDO_LAYOUT[0][0], node.id) for node in self.nodes]
        self._cw_ids = [cob_id(RPDO_LAYOUT[1][0], node.id) for node in self.nodes]
        self._syncs = collections.deque()       # (t [s], late [s]) of each SYNC, until echoed
        self._mask = 0
        self._cycle_t, self._cycle_late, self._echoes = 0.0, 0.0, 0
        self._t0 = time.perf_counter()
        self.seq = 0
        nan = np.full(n, np.nan)
        self.snapshot = JointState(0.0, 0, nan, nan, nan, nan)
        self.fault: str | None = None
        self.history: list[tuple[float, str]] = []     # distinct fault messages, in order
        self.silent: set[int] = set()           # joints that did not answer SYNC
        self._misses = [0] * n                  # SYNCs in a row each joint did not answer
        self.expect_enabled = False
        self.monitoring = False
        self.cycles = self.duplicate_frames = self.late_syncs = self.unjudged = 0
        self.read_lateness = collections.deque(maxlen=_HISTORY)  # [s] of the last echoes
        self.missed_commands = 0
        self._late_run = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        network.subscribe(SYNC_COB_ID, self._on_sync_echo)
        for j, node in enumerate(self.nodes):
            for k in range(len(TPDO_STRUCTS)):
                node.tpdo[k + 1].add_callback(self._tpdo_handler(j, k))
            node.emcy.add_callback(self._emcy_handler(j))
            node.nmt.add_heartbeat_callback(self._nmt_handler(j))

    # -- the schedule ---------------------------------------------------------------------------
    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="canopen SYNC", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        use_realtime_priority(self.priority)
        deadline = time.perf_counter()
        while not self._stop.is_set():
            deadline += self.period_s
            stalled = _sleep_until(deadline)
            try:
                deadline = self.period(deadline, stalled > _STALL_S)
            except Exception as exc:             # noqa: BLE001 - the schedule must go on
                self.latch(f"the SYNC thread failed: {type(exc).__name__}: {exc}")

    def period(self, deadline: float, stalled: bool = False, now: float | None = None) -> float:
        """One period's frames: quick stops still due, targets, SYNC, every few periods the
        heartbeat; the watchdog on the SYNC echo. The deadline of this SYNC in, the one the
        next period counts from out (``now``: the clock, for a test that drives it)."""
        period = self.period_s
        for j in sorted(self._quick_stop_due):
            self._quick_stop(j)
        targets = self._next_targets()
        if targets is not None:
            offsets, torques = self.torque_offsets, self.target_torques
            for j, (cob, target) in enumerate(zip(self._rpdo_ids, targets)):
                self.send(cob, TARGET.pack(int(target), int(offsets[j]), int(torques[j])))
        now = time.perf_counter() if now is None else now
        late = now - deadline                    # as the SYNC goes out
        if late > _REBASE * period:
            # Late: the next SYNC a full period after this one, not on the old schedule,
            # whose next deadline is now close. A short period is the worse error: the
            # drives interpolate over 0x60C2, and the controller could not keep up.
            deadline = now
        t = now - self._t0
        with self._lock:
            oldest = self._syncs[0][0] if self._syncs else None
            echoed = self._echoes > 0
        timeout_s = self.site.sync_echo_timeout_ms * 1e-3
        if echoed and oldest is not None and not stalled and t - oldest > timeout_s:
            self.latch(f"no echo of the console's SYNC for {(t - oldest) * 1e3:.0f} ms on "
                       f"{self.channel} (sync_echo_timeout_ms: {timeout_s * 1e3:g} ms): frames "
                       "are not reaching the bus")
        with self._lock:
            self._syncs.append((t, late, stalled))
            if len(self._syncs) > _HISTORY:       # never echoed: keep the oldest ones
                self._syncs.pop()
        if not self.send(SYNC_COB_ID, b""):
            with self._lock:
                if self._syncs and self._syncs[-1][0] == t:
                    self._syncs.pop()            # it never went out: no echo to wait for
        if self.cycles % self._heartbeat_every == 0:
            self.send(0x700 + self.site.master_node_id, bytes([cia402.NMT_OPERATIONAL]))
        self.cycles += 1
        return deadline

    @property
    def echoes(self) -> int:
        """SYNC echoes read back so far."""
        return self._echoes

    @property
    def _heartbeat_every(self) -> int:
        return max(1, int(self.site.master_heartbeat_ms * 1e-3 / self.period_s))

    def stream(self, targets: np.ndarray) -> None:
        """The controller's targets for the next SYNC (a stream: one per period)."""
        with self._targets_lock:
            self.targets = targets
            self._streamed = True

    def hold(self, targets: np.ndarray) -> None:
        # The first call starts the targets: the drives' measured positions (none before).
        """Targets to stay at (no stream: nothing is carried on)."""
        with self._targets_lock:
            self.targets = targets
            self._streamed = self._streaming = False

    def _next_targets(self) -> np.ndarray:
        """The targets for this SYNC. When a stream misses its SYNC (the controller late), its
        motion is carried on for this one period at its last step, then held: the drives see
        no stop-and-jump, and the step is one the supervisor checked a period before."""
        with self._targets_lock:
            streamed, self._streamed = self._streamed, False
            if streamed:
                self.missed_commands += self._carried
                self._carried = False
            elif self._streaming and self._sent_before is not None:
                self.targets = 2 * self._sent - self._sent_before
                self._carried = True
            self._streaming = streamed
            self._sent_before, self._sent = self._sent, self.targets
            return self.targets

    def _on_sync_echo(self, can_id, data, timestamp) -> None:
        """Our SYNC, read back in bus order: judge the cycle it closes, open the next."""
        if not self._syncs:
            return
        t, late, stalled = self._syncs.popleft()
        # How late this thread reads the echo: an ordinary thread, which load delays; what a
        # judgement's timing owes to the console rather than to the drives (statistics).
        self.read_lateness.append(time.perf_counter() - self._t0 - t)
        with self._lock:
            mask, previous_late = self._mask, self._cycle_late
            judge = self.monitoring and self._echoes > 0
            self._mask, self._cycle_t, self._cycle_late = 0, t, late
            self._echoes += 1
        if not judge:
            return
        half = 0.5 * self.period_s
        self.late_syncs += late > half
        self._late_run = self._late_run + 1 if late > half else 0
        if self._late_run >= _LATE_LIMIT:
            self.latch(f"the console missed its SYNC schedule: {self._late_run} SYNCs in a row "
                       f"more than {half * 1e3:.0f} ms late")
        self._check_heartbeats(timestamp)       # every period: a stall has no bearing on them
        if late > half or previous_late > half or stalled:
            self.unjudged += 1                   # the drives did not get their period
            return
        misses = self._misses
        for j in range(len(self.nodes)):
            misses[j] = misses[j] + 1 if (mask >> (2 * j)) & 3 != 3 else 0
        silent = [j for j, m in enumerate(misses) if m > self.missed_syncs_tolerated]
        if silent:
            self.silent.update(silent)
            times = "" if self.missed_syncs_tolerated == 0 else f" {misses[silent[0]]} times"
            self.latch(", ".join(self.names[j] for j in silent) + ": no TPDO answered SYNC"
                       f"{times} within {self.period_s * 1e3:.0f} ms (drive silent)")

    def _check_heartbeats(self, timestamp: float) -> None:
        timeout_s = self.site.drive_heartbeat_timeout_ms * 1e-3
        for j, node in enumerate(self.nodes):
            last = node.nmt.timestamp
            if last is None or timestamp - last > timeout_s:
                self.latch(f"{self.names[j]}: heartbeat lost (none within "
                           f"{self.site.drive_heartbeat_timeout_ms} ms)")

    # -- what the drives send -------------------------------------------------------------------
    def _tpdo_handler(self, j: int, k: int):
        unpack, bit = TPDO_STRUCTS[k].unpack_from, 1 << (2 * j + k)

        def on_tpdo(pdo) -> None:
            with self._lock:
                if self._mask & bit:
                    self.duplicate_frames += 1
                if k == 0:
                    self.status[j], self.mode[j], self._pos[j] = unpack(pdo.data)
                    problem = self._check_state(j)
                else:
                    self._vel[j], self._torque[j] = unpack(pdo.data)
                    problem = None
                self._mask |= bit
                if self._mask == self._full:
                    self._publish()
            if problem is not None:
                self.latch(problem)
        return on_tpdo

    def _check_state(self, j: int) -> str | None:
        word = self.status[j]
        try:
            state = cia402.state_from_statusword(word)
        except ValueError:
            return f"{self.names[j]}: statusword 0x{word:04X} is no CiA 402 state"
        if word & 0x08:
            return f"{self.names[j]}: drive in fault, statusword {cia402.describe_statusword(word)}"
        if not self.expect_enabled:
            return None
        if state is not cia402.State.OPERATION_ENABLED:
            return (f"{self.names[j]}: left operation enabled, statusword "
                    f"{cia402.describe_statusword(word)}")
        if self.expected_mode is not None and self.mode[j] != self.expected_mode:
            return (f"{self.names[j]}: mode of operation {self.mode[j]}, not "
                    f"{self.expected_mode} as set")
        return None

    def _publish(self) -> None:
        """Under the lock: the cycle's sample, complete for every joint."""
        units = self.units
        self.seq += 1
        self._mask |= 1 << (2 * len(self.nodes))        # published: later frames are extra
        tau = units.tau_from_per_mille(self._torque)
        # No cuff sensor on the bus: all joint torque is taken as torque on the patient's arm,
        # the safe side for the supervisor's interaction limit.
        self.snapshot = JointState(self._cycle_t, self.seq, units.q_from_counts(self._pos),
                                   units.qd_from_velocity_words(self._vel), tau, tau)
        self.fresh.notify_all()

    def _emcy_handler(self, j: int):
        def on_emcy(error) -> None:
            if error.code & 0xFF00 == 0:                  # "error reset / no error"
                return
            self.latch(f"{self.names[j]}: EMCY 0x{error.code:04X} "
                       f"({cia402.describe_emcy(error.code)}), error register "
                       f"0x{error.register:02X}")
        return on_emcy

    def _nmt_handler(self, j: int):
        def on_heartbeat(state: int) -> None:
            if self.monitoring and state != cia402.NMT_OPERATIONAL:
                what = "rebooted (boot-up)" if state == 0 else f"NMT state {state}"
                self.latch(f"{self.names[j]}: {what}, expected operational")
        return on_heartbeat

    # -- faults and controlwords ----------------------------------------------------------------
    def latch(self, message: str, *, amend: bool = False, transmit: bool = False) -> None:
        """Record a fault; the first stays the fault until cleared (``amend``: add ``message``
        to it). Quick-stops every drive at once when the drives may be powered (after start-up)
        or the bus refused a frame (``transmit``)."""
        with self._lock:
            if len(self.history) < _HISTORY and all(m != message for _, m in self.history):
                self.history.append((time.perf_counter() - self._t0, message))
            first = self.fault is None
            if first:
                self.fault = message
            elif amend and message not in self.fault:
                self.fault = f"{self.fault}; {message}"
            self.fresh.notify_all()
        # Only a new fault quick-stops: a frame refused while one is latched adds no burst of
        # quick stops to a full queue (those due are sent again every period anyway).
        if first and (self.expect_enabled or self.monitoring or transmit):
            self.expect_enabled = False
            # A bus that refuses frames cannot keep an unbraked joint held for long (its drive
            # faults when the console's heartbeat stops): every drive stops on its ramp now.
            self.quick_stop_all(unbraked_too=transmit)

    def clear_fault(self) -> None:
        with self._lock:
            self.fault = None
            self.silent.clear()
            self._late_run = 0
            self._misses = [0] * len(self.nodes)

    def wait_fresh(self, after_seq: int, timeout_s: float, *, until_fault: bool = True) -> bool:
        """Wait until a sample newer than ``after_seq`` (or, ``until_fault``, a fault);
        True if one came."""
        deadline = time.perf_counter() + timeout_s
        with self._lock:
            while self.seq <= after_seq and not (until_fault and self.fault is not None):
                remaining = deadline - time.perf_counter()
                if remaining <= 0:
                    break
                self.fresh.wait(remaining)
            return self.seq > after_seq


def _sleep_until(deadline: float) -> float:
    """Sleep to ``deadline`` (perf_counter s) in naps of at most 1 ms, the last 0.2 ms in a
    loop that yields, so SYNC goes out on time without holding the interpreter. Returns the
    longest a nap overran [s]: how long this process was stalled during the period."""
    stalled = 0.0
    while True:
        now = time.perf_counter()
        remaining = deadline - now - _SPIN_S
        if remaining <= 0:
            break
        nap = min(remaining, _NAP_S)
        time.sleep(nap)
        stalled = max(stalled, time.perf_counter() - now - nap)
    while time.perf_counter() < deadline:
        time.sleep(0)
    return stalled
