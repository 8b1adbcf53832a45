"""A CANopen network on a python-can bus: the in-process virtual bus or a Linux SocketCAN one.

``virtual``: python-can's in-process bus with a real bus's limits (``app.drives.wire``: one
wire at the bitrate, a transmit queue per bus); every bus opened on the same ``channel`` (any
hashable name) sees the frames the others send, so tests give each run a unique channel. ``socketcan``: a
Linux CAN interface (``can0`` on hardware, ``vcan0`` for a virtual kernel bus); its bitrate is
set on the interface (``ip link set can0 type can bitrate 1000000``), not here.
"""

from __future__ import annotations

import os
import threading

import can
import canopen

from app.drives.wire import WireBus
from app.exceptions import InvalidInput

CAN_INTERFACES = ("virtual", "socketcan")
_READ_TIMEOUT_S = 0.05      # the reader thread's wait per read: how long closing the bus takes


def open_network(*, interface: str, channel, receive_own_messages: bool = False,
                 bitrate: int = 1_000_000, tx_queue_frames: int | None = None
                 ) -> canopen.Network:
    """A connected canopen Network (its notifier thread running) on ``interface``/``channel``;
    ``receive_own_messages``: its own frames come back to it in bus order (the driver uses the
    echo of its SYNC to know which answers came before the next SYNC). ``bitrate`` and
    ``tx_queue_frames`` model the wire on ``virtual`` (on SocketCAN the interface has them)."""
    if interface not in CAN_INTERFACES:
        raise InvalidInput("can_interface", interface, " or ".join(CAN_INTERFACES))
    if interface == "socketcan" and not (isinstance(channel, str) and channel):
        raise InvalidInput("can_channel", channel, "a SocketCAN interface name such as can0")
    try:
        if interface == "virtual":
            bus = WireBus(channel, receive_own_messages=receive_own_messages, bitrate=bitrate,
                          tx_queue_frames=tx_queue_frames)
        else:
            bus = can.Bus(interface=interface, channel=channel,
                          receive_own_messages=receive_own_messages)
    except (OSError, can.CanError) as exc:
        raise InvalidInput("can_channel", channel, f"an existing {interface} interface "
                           f"({exc})") from None
    network = canopen.Network(bus)
    network.NOTIFIER_CYCLE = _READ_TIMEOUT_S
    return network.connect()


IFF_ECHO = 0x40000          # <linux/if.h>: the driver echoes a frame once it is on the bus


def socketcan_problems(channel: str, frames_per_period: int, *,
                       sysfs: str = "/sys/class/net") -> list[str]:
    """What makes SocketCAN interface ``channel`` unfit for the bus cycle (empty: fit).

    The cycle knows which answers came before which SYNC from its own frames' echo in bus
    order: a driver without IFF_ECHO has the kernel loop frames back when they are queued, not
    when they are on the wire (vcan is exempt: it has no wire). And the interface's txqueuelen
    must hold at least two periods' frames, else a late period overflows it (ENOBUFS)."""
    problems = []
    try:
        with open(f"{sysfs}/{channel}/flags", encoding="ascii") as f:
            flags = int(f.read().strip(), 16)
        with open(f"{sysfs}/{channel}/tx_queue_len", encoding="ascii") as f:
            queue_len = int(f.read().strip())
    except (OSError, ValueError) as exc:
        return [f"cannot read {sysfs}/{channel} ({exc})"]
    if not flags & IFF_ECHO and not channel.startswith("vcan"):
        problems.append(f"{channel} does not echo frames from the bus (no IFF_ECHO in flags "
                        f"0x{flags:x}); use an adapter whose driver echoes transmitted frames")
    if not queue_len >= 2 * frames_per_period:
        problems.append(f"{channel} txqueuelen is {queue_len}; at least "
                        f"{2 * frames_per_period} (two periods of frames): "
                        f"ip link set {channel} txqueuelen {max(128, 2 * frames_per_period)}")
    return problems


def use_realtime_priority(priority: int | None, threads=()) -> bool:
    """Run ``threads`` (started threads; the calling one when empty) under SCHED_FIFO at
    ``priority`` (1..99), so that the OS does not keep them waiting behind ordinary work.
    None does nothing. False when the OS refuses (no privilege, no such policy)."""
    if priority is None:
        return False
    if not 1 <= priority <= 99:
        raise InvalidInput("priority", priority, "1..99 (SCHED_FIFO) or None")
    ids = [t.native_id for t in threads] or [0]
    try:
        for native_id in ids:
            os.sched_setscheduler(native_id, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError):
        return False
    return True


def reader_threads(network: canopen.Network) -> list[threading.Thread]:
    """The thread(s) python-can's notifier reads ``network``'s bus with."""
    readers = getattr(network.notifier, "_readers", [])
    return [r for r in readers if isinstance(r, threading.Thread)]
