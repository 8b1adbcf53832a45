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
import threading
import time
from dataclasses import dataclass, field

from app.exceptions import Conflict
from app.motion.messages import Report
from app.sessions.live import LiveFanout
from app.sessions.recorder import PendingWrites, transient
from app.sessions.recorder_loop import CLOSING_WRITE_S, RecorderLoop, ahead_of_ordinary_work
from app.sessions.runs import RunRequest
from app.sessions.worker import controller_process_main
from app.storage import iso_utc
from app.storage import sessions as session_store

log = logging.getLogger(__name__)

HEARTBEAT_PERIOD_S = 0.02
RESTART_DELAY_S = 1.0      # a controller that dies at start-up is not restarted in a tight loop


class SessionBusy(Conflict):
    """Another session is moving the arm (409 naming it, as a resume refused for it is)."""

    def __init__(self, active: int):
        super().__init__("session", active, "no session running",
                         f"session {active} is moving the arm; stop it first")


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


class SessionManager(RecorderLoop):
    """Owns the controller process for one console."""

    def __init__(self, *, settings, storage):
        self.settings, self.storage = settings, storage
        self.live = LiveFanout()
        self._lock = threading.Lock()          # guards the active session only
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
                raise SessionBusy(self.active)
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

    # -- live subscribers (app.sessions.live) -------------------------------------------------
    def add_listener(self, listener) -> None:
        self.live.add_listener(listener)

    def remove_listener(self, listener) -> None:
        self.live.remove_listener(listener)

    def subscribe(self, session_id: int, loop: asyncio.AbstractEventLoop) -> asyncio.Queue:
        return self.live.subscribe(session_id, loop)

    def unsubscribe(self, session_id: int, queue: asyncio.Queue) -> None:
        self.live.unsubscribe(session_id, queue)

    # -- when the controller dies (the recorder loop: app.sessions.recorder_loop) ---------------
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
            self.live.broadcast(sid, {"status": "interrupted", "stop_reason": why})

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
