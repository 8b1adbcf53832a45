"""The recorder thread of the session manager: what the controller process reports, in order.

Each message of the controller is queued for the database first (``self.pending``, written in
~100 ms transactions, :mod:`app.sessions.recorder`), then acted on in memory (a ``done`` frees
the arm for the next start at once), then shown live (:mod:`app.sessions.live`). A watchdog
restarts a dead recorder thread; the queue survives it. A mixin of
:class:`app.sessions.manager.SessionManager`, whose state it reads and writes (split out of it
by concept: the manager owns the controller process and the requests, this the recording).
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time

from app.sessions.live import live_message
from app.sessions.recorder import BUSY_TIMEOUT_MS

log = logging.getLogger("app.sessions.manager")

STOP_PATH_NICE = -5        # the loop, heartbeat and recorder threads: with the controller's -5
COMMIT_EVERY_S = 0.1
WATCHDOG_PERIOD_S = 0.25   # how often the recorder thread is checked
CLOSING_WRITE_S = 30.0     # at shutdown or a controller death: how long a locked file is awaited


def ahead_of_ordinary_work() -> bool:
    """Run the calling thread at STOP_PATH_NICE where permitted (Linux nice is per thread);
    whether it did. For the threads a stop passes through: the event loop that answers it, the
    heartbeat, the recorder (a thread descheduled while holding the GIL holds up the others)."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), STOP_PATH_NICE)
        return True
    except (AttributeError, OSError):        # not Linux, or not permitted: ordinary priority
        return False


class RecorderLoop:
    """The recorder thread's methods (see the module's notes)."""

    def _start_recorder(self) -> None:
        self._recorder = threading.Thread(target=self._event_loop, name="session-recorder",
                                          daemon=True)
        self._recorder.start()

    def _watchdog_loop(self) -> None:
        """Restart a dead recorder thread (a bug, or a listener that raised past ``except
        Exception``); what it held is in ``self.pending`` and is written by the next one, and
        a message it had taken but not queued is marked lost."""
        while self._running:
            time.sleep(WATCHDOG_PERIOD_S)
            if not self._running or self._recorder.is_alive() or self._recorder_done:
                continue
            message, self._in_hand = self._in_hand, None
            log.error("the recorder thread died; restarting it (message in hand: %s)",
                      getattr(message, "kind", None))
            if message is not None and not self._queued:
                self._mark_message_lost(message, "the recorder thread died handling it")
            self.recorder_restarts += 1
            self._start_recorder()

    def _mark_message_lost(self, message, why: str) -> None:
        sid = message.session_id
        if sid is None:
            return
        if message.kind == "samples":
            block = message.block
            self.pending.mark_lost(sid, f"samples k={block.k0}..{block.k0 + block.n - 1} "
                                   f"({block.n})", why, float(block.t_s[0]))
        else:
            self.pending.mark_lost(sid, f"the {message.kind} report", why)

    def _event_loop(self) -> None:
        ahead_of_ordinary_work()
        db = self.storage.connect(lock_timeout_ms=BUSY_TIMEOUT_MS)    # never stall the live view
        while True:
            current = self._controller
            if self._record(db, current) == "closed":
                break
            self._controller_died(db, current)
            self._restart()
        self._recorder_done = True

    def _record(self, db, current) -> str:
        """What one controller process reports, until "closed" (shutdown) or "died"."""
        last_write = time.monotonic()
        while True:
            try:
                message = current.events.get(timeout=COMMIT_EVERY_S)
            except queue.Empty:             # time to write what we hold
                message = None
                if (not current.died and not self._stopping
                        and current.process.exitcode is not None):
                    self.pending.write_all(db, CLOSING_WRITE_S)   # every sample it sent
                    return "died"
            if message is not None and message.kind == "closed":
                break
            if message is not None:
                self._in_hand, self._queued = message, False
                try:
                    self._take(message)
                except Exception:           # a bad record must not stop the recorder
                    log.exception("recording %s of session %s failed", message.kind,
                                  message.session_id)
                self._in_hand = None
            urgent = message is not None and message.kind in ("event", "done")
            if urgent or time.monotonic() - last_write >= COMMIT_EVERY_S:
                try:
                    self.pending.write(db)
                except Exception:           # not transient: logged; the recorder goes on
                    log.exception("the recorder's write failed")
                last_write = time.monotonic()
        if not self.pending.write_all(db, CLOSING_WRITE_S):
            log.error("shutting down with writes not stored (the database stayed locked)")
        return "closed"

    def _take(self, message) -> None:
        """One message: its writes queued first (``self._queued``), then what it means in
        memory, then the live view (listeners are others' code: last)."""
        kind, sid, payload = message.kind, message.session_id, message.payload
        if kind == "samples":
            self.pending.add_samples(sid, payload)
            self._queued = True
            self.live.broadcast(sid, live_message(payload, "running"))
        elif kind == "status":
            self.pending.add_update("status", sid, payload)
            self._queued = True
            self.live.broadcast(sid, {"status": "running"})
        elif kind == "dry_run":
            self.pending.add_update("dry_run", sid, payload)
            self._queued = True
        elif kind == "event":
            self.pending.add_event(sid, payload)
            self._queued = True
        elif kind == "done":
            pusher = self.pusher
            self.pending.add_update("done", sid, payload, after=None if pusher is None else
                                    (lambda: pusher.submit(sid)))
            self._queued = True
            if payload.get("event"):
                self.latched = payload["stop_reason"]
            with self._lock:
                if self.active == sid:
                    self.active = None
            self.live.broadcast(sid, {"status": payload["status"],
                                  "stop_reason": payload.get("stop_reason")})
        elif kind in ("resumed", "resume_refused"):
            if kind == "resumed":
                self.latched = None
            if payload.pop("ticket", None) == self._resume_ticket:   # not a late answer
                self._resume_reply = {"resumed": kind == "resumed", **payload}
                self._resumed.set()
        elif kind == "references":          # what the CANopen driver referenced or lost
            self.pending.add_update("references", sid,
                                    {**payload, "station": self.settings.station})
            self._queued = True
        elif kind == "move_refused":
            log.warning("the twin's arm was not moved: %s", payload.get("reason"))
        elif kind == "ready":
            self.down = None
            self.ready.set()
