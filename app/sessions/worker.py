"""The controller process: owns the driver, runs one session at a time, never blocks on the API.

The server talks to it over two pipes and a queue (what happened): ``commands`` carries runs (a
trajectory's segments: kilobytes; a ``Motion`` of arrays can be megabytes), resume and shutdown;
``stops`` carries only stops and e-stops, so a stop never waits behind a run being transferred. A listener thread per pipe turns a stop into
``Controller.request_stop`` at once, so a stop reaches the control loop at its next tick whatever
the run is doing. The console's heartbeat is a shared double (monotonic time of the last beat)
that the supervisor checks every tick.

No stop is lost. A stop names a session that may not have started yet (queued, rehearsing, or its
run still in transit on the other pipe): it is remembered, and every run is checked against it,
against the e-stop latch and against shutdown before the rehearsal, while it builds its lead and
at the hand-over to the controller (under one lock, so a stop either finds the controller or is
found by the run). The rehearsal runs ahead of the real run in a process of its own
(:mod:`app.sessions.rehearsal_ahead`); a stop of the real run ends it too. One run, its
interaction mode included, is :func:`app.sessions.session_run.run_session`.
An e-stop latches until the explicit resume and cancels every queued run. The server gone (a pipe
at EOF) latches for good and drains the queue: nothing starts after it.
"""

from __future__ import annotations

import queue
import threading
import time
import traceback

from app.control.controller import Controller, Heartbeat
from app.motion.drivers import DriverFault
from app.motion.messages import Report
from app.safety.supervisor import ResumeRefused, check_resume
from app.sessions.rehearsal_ahead import AheadRehearsal
from app.sessions.rehearsal_process import RehearsalProcess
from app.sessions.runs import DriverSpec, RunRequest
from app.sessions.session_run import rehearse_ahead, run_session

CANCELLED_KEPT = 256       # stops remembered for sessions not (yet) seen; the oldest go first


class SharedHeartbeat(Heartbeat):
    """The console's beats, read from shared memory (CLOCK_MONOTONIC is system-wide)."""

    def __init__(self, value):
        self._value = value

    def beat(self) -> None:
        self._value.value = time.monotonic()

    def age_s(self) -> float:
        return time.monotonic() - self._value.value


class ControllerWorker:
    """The state of the controller process: its driver, the current run, a latched stop."""

    def __init__(self, events, heartbeat_value, *, latched: str | None = None):
        self.events = events
        self.heartbeat = SharedHeartbeat(heartbeat_value)
        self.driver = None
        self.driver_spec: DriverSpec | None = None
        self.controller: Controller | None = None
        self.current: int | None = None
        self.latched: str | None = latched    # a supervisor stop, an e-stop, a controller death
        self.closing: str | None = None       # the server is gone: final, no resume
        self.pending: set[int] = set()        # queued runs, not yet taken up
        self.cancelled: dict[int, str] = {}   # session id -> the stop that cancels it
        self.limits = None                    # the last run's limits: what a resume checks
        self.robot = None
        self.runs: queue.Queue = queue.Queue()
        self.rehearsals = RehearsalProcess()  # kept ready: its imports are paid before a session
        self._lock = threading.Lock()         # the hand-over of a run against stops
        # Held for a whole run (dry run included), so a resume never touches a driver in use.
        self._moving = threading.Lock()

    # -- called from the listener threads --------------------------------------------------------
    def handle(self, command: tuple) -> bool:
        """One command; False once told to shut down."""
        kind = command[0]
        if kind == "run":
            request = command[1]
            with self._lock:
                closing = self.closing
                if closing is None:
                    self.pending.add(request.session_id)
            if closing is not None:
                self._finish_unstarted(request.session_id, closing)
            else:
                self.runs.put(request)
        elif kind == "stop":
            _, session_id, reason, *sent = command
            if session_id is None:          # sent: the run the server last sent, maybe in transit
                self._estop(reason, sent[0] if sent else None)
            else:
                self._stop(session_id, reason)
        elif kind == "resume":
            self._resume(command[1] if len(command) > 1 else None)
        elif kind == "move_by_hand":
            self._move_by_hand(command[1])
        elif kind == "shutdown":
            self._shutdown(command[1] if len(command) > 1 else "the console shut down")
            return False
        return True

    def _stop(self, session_id: int, reason: str) -> None:
        with self._lock:
            self._remember_cancel(session_id, reason)
            controller = self.controller if session_id == self.current else None
        if controller is not None:
            controller.request_stop(reason)

    def _estop(self, reason: str, sent: int | None = None) -> None:
        """Stop all motion and latch until the explicit resume; queued runs never start."""
        with self._lock:
            self.latched = reason
            for sid in (*self.pending, self.current, sent):
                if sid is not None:
                    self._remember_cancel(sid, reason)
            controller = self.controller if self.current is not None else None
        if controller is not None:
            controller.request_stop(reason, emergency=True)

    def _shutdown(self, reason: str) -> None:
        with self._lock:
            self.closing = self.latched = reason
            controller = self.controller if self.current is not None else None
        if controller is not None:
            controller.request_stop(reason)
        self.runs.put(None)

    def _remember_cancel(self, session_id: int, reason: str) -> None:
        """Call with the lock held. Bounded: stops for finished or unknown sessions pile up
        otherwise; a queued or running session's stop is never the one dropped."""
        self.cancelled.setdefault(session_id, reason)
        for sid in list(self.cancelled):
            if len(self.cancelled) <= CANCELLED_KEPT:
                break
            if sid not in self.pending and sid != self.current:
                del self.cancelled[sid]

    def _refusal(self, session_id: int) -> tuple[str, str] | None:
        """Call with the lock held: (status, reason) when this run must not move, else None."""
        if self.closing is not None:
            return "interrupted", f"the console shut down before the session moved ({self.closing})"
        if session_id in self.cancelled:
            return "stopped", self.cancelled[session_id]
        if self.latched is not None:
            return "aborted", f"motion is stopped ({self.latched}); resume first"
        return None

    def _finish_unstarted(self, session_id: int, reason: str) -> None:
        self.events.put(Report("done", session_id, {
            "status": "interrupted",
            "stop_reason": f"the console shut down before the session moved ({reason})"}))

    def _resume(self, ticket=None) -> None:
        """The explicit resume, as the supervisor rules it: refused while a session holds the
        arm; else reset the drive's fault, check the measured pose (finite, inside the last
        run's limits with the margin: :func:`check_resume`), and only then power and hold.
        The answer carries ``ticket``, so the server never takes it for a later request's."""
        if self.closing is not None:
            self.events.put(Report("resume_refused", None, {
                "reason": f"the console is shutting down ({self.closing})", "field": "console",
                "value": "closing", "allowed": "a running console", "ticket": ticket}))
            return
        if not self._moving.acquire(blocking=False):
            self.events.put(Report("resume_refused", None, {
                "reason": f"session {self.current} is moving the arm; stop it first",
                "field": "session", "value": self.current, "allowed": "no session running",
                "ticket": ticket}))
            return
        try:
            if self.driver is not None:
                self.driver.reset_fault()
                check_resume(self.driver.read(), self.limits, self.robot.joint_names)
                self.driver.enable()
            self.latched = None
            self.events.put(Report("resumed", None, {"ticket": ticket}))
        except ResumeRefused as exc:
            self.events.put(Report("resume_refused", None, {
                "reason": str(exc), "field": exc.field, "value": exc.value,
                "allowed": exc.allowed, "ticket": ticket}))
        except Exception as exc:        # report, never die: the arm must stay held
            self.events.put(Report("resume_refused", None, {
                "reason": f"the driver did not resume: {exc}", "field": "driver",
                "value": type(exc).__name__, "allowed": "a driver that resets and enables",
                "ticket": ticket}))
        finally:
            self._moving.release()

    def _move_by_hand(self, q) -> None:
        """The twin's arm moved by hand, power off (tests and demonstrations; no real robot)."""
        move = getattr(self.driver, "move_by_hand", None)
        if move is None or not self._moving.acquire(blocking=False):
            self.events.put(Report("move_refused", None, {"reason": "no idle twin to move"}))
            return
        try:
            move(q)
        except Exception as exc:        # report, never die
            self.events.put(Report("move_refused", None, {"reason": str(exc)}))
        finally:
            self._moving.release()

    # -- the main thread --------------------------------------------------------------------------
    def serve(self) -> None:
        while True:
            request = self.runs.get()
            if request is None:
                break
            try:
                with self._moving:
                    self._run(request)
            except Exception as exc:
                self.events.put(Report("done", request.session_id, {
                    "status": "aborted", "stop_reason": f"controller error: {exc}",
                    "trace": traceback.format_exc(limit=5)}))
            finally:
                with self._lock:
                    self.current = self.controller = None
                    self.cancelled.pop(request.session_id, None)
        while True:                     # runs queued behind the end: reported, never started
            try:
                request = self.runs.get_nowait()
            except queue.Empty:
                break
            if request is not None:
                self._finish_unstarted(request.session_id, self.closing or "shutdown")
        if self.driver is not None:
            try:
                self.driver.hold()          # an unpowered drive refuses: it stays unpowered
            except DriverFault:
                pass
            self.driver.close()
        self.rehearsals.close()

    def driver_for(self, request: RunRequest):
        """The twin is built per session (the patient's arm is in it); a real robot persists."""
        spec = request.driver
        if self.driver is not None and spec == self.driver_spec and spec.kind != "twin":
            return self.driver
        if self.driver is not None:
            self.driver.close()
        self.driver, self.driver_spec = spec.build(q0=request.q0), spec
        references = getattr(self.driver, "reference_events", None)   # CANopen: to store
        if references:
            self.events.put(Report("references", request.session_id, {
                "robot": spec.robot_id, "axes": [a.document() for a in references]}))
        self.driver.enable()
        return self.driver

    def take_up(self, sid: int, controller: Controller | None = None, *,
                 ahead: AheadRehearsal | None = None) -> bool:
        """The checkpoint before each step towards motion: False (and the session reported) when
        a stop, the e-stop latch or shutdown forbids it. With ``controller``, a pass also hands
        the run to it, under the same lock as the stops, so none falls between. A refusal ends
        the rehearsal ``ahead`` first (its report comes before the session's end)."""
        with self._lock:
            refusal = self._refusal(sid)
            if refusal is None and controller is not None:
                self.controller = controller
        if refusal is not None:
            if ahead is not None:
                ahead.finish()
            self.events.put(Report("done", sid, {"status": refusal[0],
                                                 "stop_reason": refusal[1]}))
        return refusal is None

    def refused(self, sid: int) -> bool:
        """Whether a stop, the e-stop latch or shutdown now forbids session ``sid`` to move."""
        with self._lock:
            return self._refusal(sid) is not None

    def latch(self, reason: str) -> None:
        """A supervisor stop latches until the explicit resume (the first reason stays)."""
        with self._lock:
            self.latched = self.latched or reason

    def rehearse(self, request: RunRequest, motion) -> AheadRehearsal:
        """The rehearsal ahead of the real run (:func:`rehearse_ahead`), once it has its lead,
        ended short, or a stop came."""
        return rehearse_ahead(self, request, motion)

    def _run(self, request: RunRequest) -> None:
        sid = request.session_id
        with self._lock:
            self.pending.discard(sid)
            self.current, self.controller = sid, None
        if self.take_up(sid):
            run_session(self, request)


def listen(connection, worker: ControllerWorker) -> None:
    """Hand each command on ``connection`` to ``worker``; EOF (the server gone) is a shutdown."""
    while True:
        try:
            command = connection.recv()
        except (EOFError, OSError):
            command = ("shutdown", "the console's command pipe closed")
        if not worker.handle(command):
            return


def controller_process_main(commands, stops, events, heartbeat_value,
                            latched: str | None = None) -> None:
    """Entry point of the controller process (spawned); ``latched``: come up stopped with this
    reason (a restart after a controller death), until the explicit resume."""
    try:
        import os
        os.nice(-5)                         # ahead of the web server where permitted
    except (OSError, AttributeError):
        pass
    worker = ControllerWorker(events, heartbeat_value, latched=latched)
    events.put(Report("ready", None, {}))
    for connection, name in ((stops, "controller-stops"), (commands, "controller-commands")):
        threading.Thread(target=listen, args=(connection, worker), name=name,
                         daemon=True).start()
    worker.serve()
