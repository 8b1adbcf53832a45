"""The live view's fan-out: the newest sample of each block to a session's subscribers.

Subscribers are the dashboard's websockets (an asyncio queue each, on their event loop) and
listeners (the 3D viewer), called on the recorder thread: nothing here blocks it. A slow
subscriber loses its oldest message, never the newest. A message carries the sample's time,
phase and interaction mode, the measured and commanded angles [deg], the assistance level, the
commanded and interaction torques [N·m] (per joint; null where not finite: the commanded torque
under position control) and the run's status.
"""

from __future__ import annotations

import asyncio
import logging
import math
import threading

from app.motion.samples import CHANNEL, edge_values

log = logging.getLogger(__name__)
QUEUE_SIZE = 64
LIVE_CHANNELS = ("q", "q_cmd", "assistance", "tau_cmd", "tau_interaction")


class LiveFanout:
    """Who watches which session live."""

    def __init__(self):
        self._lock = threading.Lock()
        self._subscribers: dict[int, list[tuple[asyncio.AbstractEventLoop, asyncio.Queue]]] = {}
        self._listeners: list = []

    def add_listener(self, listener) -> None:
        """``listener(session_id, message)`` for every live message of every session, called on
        the recorder thread: it must return at once (the 3D viewer queues and drops)."""
        with self._lock:
            self._listeners.append(listener)

    def remove_listener(self, listener) -> None:
        with self._lock:
            self._listeners.remove(listener)

    def subscribe(self, session_id: int, loop: asyncio.AbstractEventLoop) -> asyncio.Queue:
        queue: asyncio.Queue = asyncio.Queue(maxsize=QUEUE_SIZE)
        with self._lock:
            self._subscribers.setdefault(session_id, []).append((loop, queue))
        return queue

    def unsubscribe(self, session_id: int, queue: asyncio.Queue) -> None:
        with self._lock:
            subs = self._subscribers.get(session_id, [])
            self._subscribers[session_id] = [s for s in subs if s[1] is not queue]

    def broadcast(self, session_id: int, message: dict) -> None:
        with self._lock:
            subs = list(self._subscribers.get(session_id, []))
            listeners = list(self._listeners)
        for listener in listeners:
            try:
                listener(session_id, message)
            except Exception:               # a subscriber's bug never stops the recorder
                log.exception("live listener failed")
        for loop, inbox in subs:
            try:
                loop.call_soon_threadsafe(_offer, inbox, message)
            except RuntimeError:            # the subscriber's loop has closed
                self.unsubscribe(session_id, inbox)


def _offer(queue: asyncio.Queue, message: dict) -> None:
    """Put without blocking; a slow subscriber loses its oldest message, never the newest."""
    if queue.full():
        queue.get_nowait()
    queue.put_nowait(message)


def live_message(block, status: str) -> dict:
    """The live view's message: the newest sample of a block, at the edges' units."""
    last = block.last()
    message = {"t_s": last.t_s, "phase": block.phases[last.phase],
               "mode": block.mode_names()[-1], "status": status}
    for name in LIVE_CHANNELS:
        channel = CHANNEL[name]
        values = edge_values(channel, last.values[name]).tolist()
        message[channel.edge] = [v if math.isfinite(v) else None for v in values]
    return message
