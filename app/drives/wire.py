"""The simulated CAN wire: python-can's virtual bus with the limits of a real one.

python-can's ``virtual`` bus delivers every frame at once and never refuses one. A real bus
carries one frame at a time at its bitrate, and a SocketCAN interface holds at most
``txqueuelen`` frames waiting to go out: a send beyond that raises ``CanOperationError``
(ENOBUFS), as does a send on a bus that is off or down. ``WireBus`` keeps that account: every
bus on a channel shares one wire (its time busy), each has its own transmit queue of
``tx_queue_frames``, and a test can make the next sends fail (``fail_sends``).

Still idealised: a frame that is accepted reaches the other buses at once (the bandwidth decides
only what the queue refuses), there is no arbitration by COB-ID and no error frames.
"""

from __future__ import annotations

import collections
import errno
import math
import threading
import time

import can
from can.interfaces.virtual import VirtualBus

_wires: dict = {}
_wires_lock = threading.Lock()


def frame_bits(data_bytes: int) -> int:
    """Bits on the wire of a standard (11-bit id) data frame, worst-case bit stuffing: 47 bits of
    frame plus the data, and one stuff bit per 4 of the 34 + 8n bits stuffing applies to."""
    return 47 + 8 * data_bytes + (34 + 8 * data_bytes - 1) // 4


class _Wire:
    """One channel's medium: until when it is busy [s of the wire's clock]."""

    def __init__(self, bitrate: int, clock):
        self.bitrate, self.clock, self.busy_until = bitrate, clock, -math.inf
        self.lock = threading.Lock()


def _wire(channel, bitrate: int, clock) -> _Wire:
    with _wires_lock:
        wire = _wires.get(channel)
        if wire is None:
            wire = _wires[channel] = _Wire(bitrate, clock)
        return wire


class WireBus(VirtualBus):
    """A virtual bus on ``channel`` whose sends queue behind the others' on one wire at
    ``bitrate``; at most ``tx_queue_frames`` of its own frames wait (None: no limit). ``clock``:
    the wire's time [s] (``time.perf_counter``; a test may drive it)."""

    def __init__(self, channel, *, receive_own_messages: bool = False, bitrate: int = 1_000_000,
                 tx_queue_frames: int | None = None, clock=time.perf_counter):
        super().__init__(channel=channel, receive_own_messages=receive_own_messages)
        self.wire = _wire(channel, bitrate, clock)
        self.tx_queue_frames = tx_queue_frames
        self._pending: collections.deque[float] = collections.deque()   # when each goes out
        self._fail: list = []                  # (from wire time, sends left) of injected errors
        self.sent = self.refused = 0

    def fail_sends(self, count: int = 1, *, at: float | None = None) -> None:
        """The next ``count`` sends (from wire time ``at`` on, else now) raise, as SocketCAN does
        on bus-off or an interface that went down."""
        self._fail.append([-math.inf if at is None else at, count])

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        wire = self.wire
        with wire.lock:
            now = wire.clock()
            for entry in self._fail:
                if now >= entry[0]:
                    entry[1] -= 1
                    if entry[1] <= 0:
                        self._fail.remove(entry)
                    self.refused += 1
                    raise can.CanOperationError("Failed to transmit: injected bus error "
                                                f"({errno.errorcode[errno.ENETDOWN]})",
                                                error_code=errno.ENETDOWN)
            pending = self._pending
            while pending and pending[0] <= now:
                pending.popleft()
            if self.tx_queue_frames is not None and len(pending) >= self.tx_queue_frames:
                self.refused += 1
                raise can.CanOperationError(
                    f"Failed to transmit: transmit queue full ({len(pending)} frames, "
                    f"txqueuelen {self.tx_queue_frames}) [{errno.errorcode[errno.ENOBUFS]}]",
                    error_code=errno.ENOBUFS)
            start = max(now, wire.busy_until)
            wire.busy_until = start + frame_bits(len(msg.data)) / wire.bitrate
            pending.append(wire.busy_until)
            self.sent += 1
        super().send(msg, timeout)

    def shutdown(self) -> None:
        super().shutdown()
        with _wires_lock:
            if not self.channel:              # the last bus on the channel: the wire goes too
                _wires.pop(self.channel_id, None)
