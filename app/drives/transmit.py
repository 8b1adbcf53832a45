"""The transmit path of the bus cycle: every frame the driver sends, and the quick stop.

Every frame goes out through ``send``, which never raises: SocketCAN refuses a frame when the
transmit queue is full, on bus-off or with the interface down, and one such error must neither
end the SYNC thread nor go unnoticed. A refused frame latches "CAN transmit failed on <channel>"
and quick-stops every drive; a quick stop that could not be sent is sent again every period
until it goes out. The SYNC echo is the transmit path's watchdog: no echo of a SYNC within the
site's ``sync_echo_timeout_ms`` latches a fault too (frames accepted but not reaching the
bus). No target goes out before the drives' measured positions are known (``hold``).

A mixin of :class:`app.drives.cycle.BusCycle` (its network, nodes, lock, ``latch`` and
``silent``), apart so that the one rule "a send never raises, a refused frame is a fault" has
one place.
"""

from __future__ import annotations

import can

from app.drives import cia402
from app.drives.startup import CONTROLWORD


class TransmitPath:
    """Sends for a BusCycle: ``send``, ``send_controlword``, ``quick_stop_all``."""

    def send(self, cob_id: int, data: bytes) -> bool:
        """One frame; False (and a latched fault, a quick stop of every drive) when the bus
        refused it. Never raises: every thread sends through here."""
        try:
            self.network.send_message(cob_id, data)
            return True
        except (can.CanError, OSError, RuntimeError) as exc:
            self.transmit_errors += 1
            self.latch(f"CAN transmit failed on {self.channel}: {exc}", transmit=True)
            return False
        except Exception as exc:                 # noqa: BLE001 - a bus reader's error, re-raised
            # canopen re-raises a listener's exception in the next send; the frame went out.
            self.latch(f"the CAN bus reader failed: {type(exc).__name__}: {exc}")
            return True

    @property
    def quick_stop_pending(self) -> bool:
        """A quick stop the bus has not taken yet (sent again every period)."""
        return bool(self._quick_stop_due)

    def quick_stop_all(self, *, unbraked_too: bool = False) -> None:
        """Quick stop (0x0002) to every drive that answers; one that cannot be sent now is
        sent again every period until it goes out. A joint without a brake would fall once its
        drive switched off: unless ``unbraked_too``, it is held powered where it is measured
        (a category 2 stop for that joint; a drive in fault has no power to hold it with)."""
        if self.expected_mode != cia402.CYCLIC_SYNCHRONOUS_POSITION:
            unbraked_too = True              # a held position needs CSP: stop them all
            self.target_torques = self.target_torques * 0
        braked = [j.brake for j in self.site.joints]
        with self._lock:
            due = [j for j in range(len(self.nodes))
                   if j not in self.silent and (braked[j] or unbraked_too)]
            held = [j for j in range(len(self.nodes)) if not braked[j] and j not in due]
            self._quick_stop_due.update(due)
            positions = list(self._pos)
        if held:
            with self._targets_lock:
                if self.targets is not None:
                    targets = self.targets.copy()
                    targets[held] = [positions[j] for j in held]
                    self.targets = targets
                self._streamed = self._streaming = False
        for j in due:
            self._quick_stop(j)

    def _quick_stop(self, j: int) -> None:
        with self._lock:
            if j not in self._quick_stop_due:
                return                            # sent already (another thread)
            self._quick_stop_due.discard(j)
        if not self._send_quietly(self._cw_ids[j], CONTROLWORD.pack(cia402.Command.QUICK_STOP)):
            with self._lock:
                self._quick_stop_due.add(j)

    def _send_quietly(self, cob_id: int, data: bytes) -> bool:
        """``send`` without a new quick stop of every drive (the failure is latched)."""
        try:
            self.network.send_message(cob_id, data)
            return True
        except (can.CanError, OSError, RuntimeError) as exc:
            self.transmit_errors += 1
            self.latch(f"CAN transmit failed on {self.channel}: {exc}")
            return False
        except Exception:                        # noqa: BLE001 - a reader's error: frame sent
            return True

    def send_controlword(self, word: int, joints=None) -> bool:
        """Controlword ``word`` on RPDO2 (event-driven: the drive applies it on reception),
        whether or not the cycle runs. False when the bus refused one (a fault latched)."""
        payload = CONTROLWORD.pack(word)
        ok = True
        for j in range(len(self.nodes)) if joints is None else joints:
            if j not in self.silent:
                ok &= self.send(self._cw_ids[j], payload)
        return ok
