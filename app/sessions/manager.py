"""The session runtime in the server: the controller process, recording, live streams, stops.

``SessionManager`` starts the controller process (``app.sessions.worker``), beats the console
heartbeat into it, turns what it reports into stored sessions, samples and safety events (small
transactions, at most ~100 ms of samples in memory), and fans the latest sample out to live
subscribers. Stop and e-stop go down a pipe of their own: they need no database, no lock that a
request in flight could hold, and never wait behind a run being sent.

When the controller process dies, the recorder stores what it had sent, marks the running and
pending sessions ``interrupted``, and stops and e-stops answer :class:`ControllerDown` (503) until
a new controller is up. Up to ``settings.controller_restarts`` times the manager starts a new one,
after ``RESTART_DELAY_S``; it comes up latched (stopped, naming the death) and moves nothing before
the explicit resume. A real robot's drives remove power by themselves when the dead controller's
bus heartbeat stops; the new controller opens the bus only for the next session.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import os
import queue
import threading
import time
from dataclasses import dataclass, field

from app.motion.messages import Report
from app.motion.samples import CHANNELS, edge_values
from app.sessions.recorder import BUSY_TIMEOUT_MS, PendingWrites, transient
from app.sessions.runs import RunRequest
from app.sessions.worker import controller_process_main
from app.storage import iso_utc
from app.storage import sessions as session_store

log = logging.getLogger(__name__)

HEARTBEAT_PERIOD_S = 0.02
STOP_PATH_NICE = -5        # the loop, heartbeat and recorder threads: with the controller's -5
COMMIT_EVERY_S = 0.1
RESTART_DELAY_S = 1.0      # a controller that dies at start-up is not restarted in a tight loop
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


class SessionBusy(Exception):
    """Another session is moving the arm."""


class ControllerDown(Exception):
    """The controller process is not running: a command (a stop too) could not be sent."""


@dataclass
class _ControllerProcess:
    """One controller process and its channels (a new set per process: a killed process can
    leave a queue's lock held or a message half-written)."""

    process: object
    commands: object           # runs, resume, shutdown
    stops: object              # stops and e-stops only
    events: object
    beat: object
    died: bool = False
    send_lock: threading.Lock = field(default_factory=threading.Lock)
    stop_lock: threading.Lock = field(default_factory=threading.Lock)


class SessionManager:
    """Owns the controller process for one console."""

    def __init__(self, *, settings, storage):
        self.settings, self.storage = settings, storage
        self._subscribers: dict[int, list[tuple[asyncio.AbstractEventLoop, asyncio.Queue]]] = {}
        self._listeners: list = []
        self._lock = threading.Lock()          # guards subscribers and the active session only
        self._spawn_lock = threading.Lock()    # a restart against shutdown
        self.active: int | None = None
        self.latched: str | None = None
        self.down: str | None = None           # why no controller is up (None: one is)
        self.restarts = 0
        self.heartbeat_gap_max_s = 0.0
        self._resumed = threading.Event()
        self._resume_reply: dict = {}
        self._resume_lock = threading.Lock()
        self._resume_ticket = 0
        self._running = self._stopping = False
        self._controller: _ControllerProcess | None = None
        self.ready = threading.Event()
        self.pending = PendingWrites()           # the recorder's writes, kept across restarts
        self.recorder_restarts = 0
        self._recorder: threading.Thread | None = None
        self._recorder_done = False
        self._in_hand, self._queued = None, False
        self.pusher = None
        if settings.fhir_push_on_finish:           # the hospital gets each session as it ends
            from app.fhir.push import PushOnFinish
            self.pusher = PushOnFinish(storage, settings)

    # -- lifecycle ------------------------------------------------------------------------------
    def start(self) -> None:
        self._controller = self._spawn(latched=None)
        self._running = True
        self._threads = [threading.Thread(target=self._heartbeat_loop, name="heartbeat",
                                          daemon=True),
                         threading.Thread(target=self._watchdog_loop, name="recorder-watchdog",
                                          daemon=True)]
        self._start_recorder()
        for thread in self._threads:
            thread.start()

    def _spawn(self, *, latched: str | None) -> _ControllerProcess:
        ctx = mp.get_context("spawn")
        commands, commands_child = ctx.Pipe()
        stops, stops_child = ctx.Pipe()
        events = ctx.Queue()
        beat = ctx.Value("d", time.monotonic(), lock=False)
        process = ctx.Process(target=controller_process_main, name="rehab-controller",
                              args=(commands_child, stops_child, events, beat, latched),
                              daemon=True)
        process.start()
        commands_child.close()          # only the child holds its ends: its death is an EOF
        stops_child.close()
        return _ControllerProcess(process, commands, stops, events, beat)

    def shutdown(self) -> None:
        if not self._running:
            return
        with self._spawn_lock:
            self._stopping = True
            current = self._controller
        try:
            self._send(("shutdown",))
        except ControllerDown:
            pass
        current.process.join(timeout=5)
        if current.process.is_alive():
            current.process.terminate()
        self._running = False
        current.events.put(Report("closed", None, {}))
        self._recorder.join(timeout=CLOSING_WRITE_S + 2)
        for thread in self._threads:
            thread.join(timeout=2)
        if self.pusher is not None:
            self.pusher.close()

    @property
    def alive(self) -> bool:
        current = self._controller
        return (self._running and self.down is None and current is not None
                and not current.died and current.process.is_alive())

    def unavailable(self) -> str:
        """Why no command reaches a controller now, for the 503."""
        if not self._running:
            return "the controller is not running"
        return self.down or "the controller process has just exited"

    def _send(self, command: tuple) -> None:
        """To the current controller: a stop on its stop pipe, anything else on the other."""
        current = self._controller
        if current is None or not self.alive:
            raise ControllerDown(self.unavailable())
        lock, connection = ((current.stop_lock, current.stops) if command[0] == "stop"
                            else (current.send_lock, current.commands))
        try:
            with lock:
                connection.send(command)
        except (OSError, ValueError) as exc:       # the process died under us
            raise ControllerDown(f"{self.unavailable()} ({exc})") from None

    def _heartbeat_loop(self) -> None:
        ahead_of_ordinary_work()
        last = time.monotonic()
        while self._running:
            now = time.monotonic()
            gap = now - last
            if gap > self.heartbeat_gap_max_s:     # the longest the controller went unbeaten
                self.heartbeat_gap_max_s = gap
            last = now
            current = self._controller
            if current is not None:
                current.beat.value = now
            time.sleep(HEARTBEAT_PERIOD_S)

    # -- requests ------------------------------------------------------------------------------
    def run(self, request: RunRequest) -> None:
        """Hand a prepared run to the controller (the session row exists, status pending).
        Blocking while a large run is written: call it from a worker thread."""
        with self._lock:
            if self.active is not None:
                raise SessionBusy(f"session {self.active} is moving the arm")
            self.active = request.session_id
        self.heartbeat_gap_max_s = 0.0          # from now on: this session's
        try:
            self._send(("run", request))
        except ControllerDown:
            with self._lock:
                if self.active == request.session_id:
                    self.active = None
            raise

    def stop(self, session_id: int | None, reason: str) -> None:
        """Protective stop of one session (None: the e-stop of all motion, latched until the
        resume). Idempotent; never waits behind a run; :class:`ControllerDown` when there is no
        controller to tell."""
        if session_id is None:              # the run sent last may still be in transit
            self._send(("stop", None, reason, self.active))
            self.latched = reason
        else:
            self._send(("stop", session_id, reason))

    def resume(self, timeout_s: float = 5.0) -> dict:
        """The explicit resume after a supervisor stop: the controller process applies the
        resume rules to the measured arm. Returns its answer, ``{"resumed": bool}`` and, when
        refused, ``reason``, ``field``, ``value``, ``allowed``. One resume at a time."""
        with self._resume_lock:
            with self._lock:
                active = self.active
            if active is not None:
                return {"resumed": False, "reason": f"session {active} is moving the arm; stop "
                        "it first", "field": "session", "value": active,
                        "allowed": "no session running"}
            self._resume_ticket += 1
            self._resumed.clear()
            self._send(("resume", self._resume_ticket))
            if not self._resumed.wait(timeout_s):
                return {"resumed": False, "reason": "the controller did not answer in "
                        f"{timeout_s:g} s", "field": "controller", "value": None,
                        "allowed": "a controller that answers"}
            return dict(self._resume_reply)

    def move_twin_arm_by_hand(self, q_rad) -> None:
        """Move the idle twin's arm to ``q_rad`` with its power removed, as a therapist would by
        hand (tests and demonstrations; refused, and logged, on a real robot or while moving).
        Commands run in order: a resume sent after it sees the arm where it was put."""
        self._send(("move_by_hand", [float(v) for v in q_rad]))

    # -- live subscribers ------------------------------------------------------------------------
    def add_listener(self, listener) -> None:
        """``listener(session_id, message)`` for every live message of every session, called on
        the recorder thread: it must return at once (the 3D viewer queues and drops)."""
        with self._lock:
            self._listeners.append(listener)

    def subscribe(self, session_id: int, loop: asyncio.AbstractEventLoop) -> asyncio.Queue:
        queue: asyncio.Queue = asyncio.Queue(maxsize=64)
        with self._lock:
            self._subscribers.setdefault(session_id, []).append((loop, queue))
        return queue

    def unsubscribe(self, session_id: int, queue: asyncio.Queue) -> None:
        with self._lock:
            subs = self._subscribers.get(session_id, [])
            self._subscribers[session_id] = [s for s in subs if s[1] is not queue]

    def _broadcast(self, session_id: int, message: dict) -> None:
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

    # -- what the controller reports --------------------------------------------------------------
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

    def _record(self, db, current: _ControllerProcess) -> str:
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

    def _controller_died(self, db, current: _ControllerProcess) -> None:
        current.died = True
        self.ready.clear()
        why = (f"the controller process died (exit code {current.process.exitcode}) at "
               f"{iso_utc(time.time())}")
        self.latched = why
        will_restart = self.restarts < self.settings.controller_restarts
        self.down = why + ("; a new controller is starting, stopped until the explicit resume"
                           if will_restart else "; restart the console")
        with self._lock:
            self.active = None
        interrupted = []
        for attempt in range(100):          # the lock of another process: wait it out
            try:
                interrupted = session_store.interrupt_running(
                    db, station=self.settings.station, reason=why)
                break
            except Exception as exc:        # noqa: BLE001
                if not transient(exc) or attempt == 99:
                    log.exception("sessions not marked interrupted")
                    break
                time.sleep(0.1)
        log.error("%s; sessions %s interrupted", why, interrupted)
        for sid in interrupted:
            self._broadcast(sid, {"status": "interrupted", "stop_reason": why})

    def _restart(self) -> None:
        """A new controller, latched on the death, or none (stops stay 503; the recorder waits
        on the dead one's queue for the shutdown)."""
        if self.restarts >= self.settings.controller_restarts:
            return
        time.sleep(RESTART_DELAY_S)
        with self._spawn_lock:
            if self._stopping:
                return
            self.restarts += 1
            self._controller = self._spawn(latched=self.latched)

    def _take(self, message) -> None:
        """One message: its writes queued first (``self._queued``), then what it means in
        memory, then the live view (listeners are others' code: last)."""
        kind, sid, payload = message.kind, message.session_id, message.payload
        if kind == "samples":
            self.pending.add_samples(sid, payload)
            self._queued = True
            self._broadcast(sid, _live_message(payload, "running"))
        elif kind == "status":
            self.pending.add_update("status", sid, payload)
            self._queued = True
            self._broadcast(sid, {"status": "running"})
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
            self._broadcast(sid, {"status": payload["status"],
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


def _offer(queue: asyncio.Queue, message: dict) -> None:
    """Put without blocking; a slow subscriber loses its oldest message, never the newest."""
    if queue.full():
        queue.get_nowait()
    queue.put_nowait(message)


def _live_message(block, status: str) -> dict:
    """The live view's message: the newest sample of a block, angles in degrees."""
    last = block.last()
    return {"t_s": last.t_s, "phase": block.phases[last.phase],
            "q_deg": edge_values(CHANNELS[0], last.values["q"]).tolist(),
            "q_cmd_deg": edge_values(CHANNELS[1], last.values["q_cmd"]).tolist(),
            "status": status}
