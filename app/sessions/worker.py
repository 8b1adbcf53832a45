"""The controller process: owns the driver, runs one session at a time, never blocks on the API.

The server talks to it over a pipe (commands) and a queue (what happened). A listener thread turns
a stop command into ``Controller.request_stop`` at once, so a stop reaches the control loop at its
next tick whatever the run is doing. The console's heartbeat is a shared double (monotonic time
of the last beat) that the supervisor checks every tick.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
import traceback

from app.control.controller import Controller, Heartbeat, Motion, MotionRefused
from app.control.recording import PHASES
from app.control.rehearsal import rehearse
from app.control.summary import run_summary
from app.safety import Supervisor
from app.safety.supervisor import ResumeRefused, check_resume
from app.sessions.runs import DriverSpec, RunRequest
from app.twin.pacing import realtime_priority

SAMPLE_BLOCK = 2           # recorded samples per message: 20 ms at 100 Hz (live at 50 Hz)


class SharedHeartbeat(Heartbeat):
    """The console's beats, read from shared memory (CLOCK_MONOTONIC is system-wide)."""

    def __init__(self, value):
        self._value = value

    def beat(self) -> None:
        self._value.value = time.monotonic()

    def age_s(self) -> float:
        return time.monotonic() - self._value.value


class _Publisher:
    """Collects the controller's snapshots into sample rows and ships them in blocks."""

    def __init__(self, events, session_id: int):
        self.events, self.session_id, self.rows, self.k = events, session_id, [], 0

    def __call__(self, snap: dict) -> None:
        self.rows.append((self.k, snap["t_s"], PHASES[snap["phase"]], snap["q"].tolist(),
                          snap["q_cmd"].tolist(), snap["qd"].tolist(), snap["qd_cmd"].tolist(),
                          snap["tau_motor"].tolist(), snap["tau_interaction"].tolist()))
        self.k += 1
        if len(self.rows) >= SAMPLE_BLOCK:
            self.flush()

    def flush(self) -> None:
        if self.rows:
            self.events.put(("samples", self.session_id, self.rows))
            self.rows = []


class ControllerWorker:
    """The state of the controller process: its driver, the current run, a latched stop."""

    def __init__(self, events, heartbeat_value):
        self.events = events
        self.heartbeat = SharedHeartbeat(heartbeat_value)
        self.driver = None
        self.driver_spec: DriverSpec | None = None
        self.controller: Controller | None = None
        self.current: int | None = None
        self.cancelled: str | None = None
        self.latched: str | None = None
        self.limits = None                 # the last run's limits: what a resume checks against
        self.robot = None
        self.runs: queue.Queue = queue.Queue()
        # Held for a whole run (dry run included), so a resume never touches a driver in use.
        self._moving = threading.Lock()

    # -- called from the listener thread ---------------------------------------------------------
    def handle(self, command: tuple) -> bool:
        """One command; False once told to shut down."""
        kind = command[0]
        if kind == "run":
            self.runs.put(command[1])
        elif kind == "stop":
            _, session_id, reason = command
            if session_id is None or session_id == self.current:
                self.cancelled = reason            # a stop before motion starts cancels it
                controller = self.controller
                if controller is not None:
                    controller.request_stop(reason)
        elif kind == "resume":
            self._resume(command[1] if len(command) > 1 else None)
        elif kind == "move_by_hand":
            self._move_by_hand(command[1])
        elif kind == "shutdown":
            if self.controller is not None:
                self.controller.request_stop("console shutting down")
            self.runs.put(None)
            return False
        return True

    def _resume(self, ticket=None) -> None:
        """The explicit resume, as the supervisor rules it: refused while a session holds the
        arm; else reset the drive's fault, check the measured pose (finite, inside the last
        run's limits with the margin: :func:`check_resume`), and only then power and hold.
        The answer carries ``ticket``, so the server never takes it for a later request's."""
        if not self._moving.acquire(blocking=False):
            self.events.put(("resume_refused", None, {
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
            self.events.put(("resumed", None, {"ticket": ticket}))
        except ResumeRefused as exc:
            self.events.put(("resume_refused", None, {"reason": str(exc), "field": exc.field,
                                                      "value": exc.value, "allowed": exc.allowed,
                                                      "ticket": ticket}))
        except Exception as exc:        # report, never die: the arm must stay held
            self.events.put(("resume_refused", None, {
                "reason": f"the driver did not resume: {exc}", "field": "driver",
                "value": type(exc).__name__, "allowed": "a driver that resets and enables",
                "ticket": ticket}))
        finally:
            self._moving.release()

    def _move_by_hand(self, q) -> None:
        """The twin's arm moved by hand, power off (tests and demonstrations; no real robot)."""
        move = getattr(self.driver, "move_by_hand", None)
        if move is None or not self._moving.acquire(blocking=False):
            self.events.put(("move_refused", None, {"reason": "no idle twin to move"}))
            return
        try:
            move(q)
        except Exception as exc:        # report, never die
            self.events.put(("move_refused", None, {"reason": str(exc)}))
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
                self.events.put(("done", request.session_id, {
                    "status": "aborted", "stop_reason": f"controller error: {exc}",
                    "trace": traceback.format_exc(limit=5)}))
        if self.driver is not None:
            self.driver.hold()
            self.driver.close()

    def _driver_for(self, request: RunRequest):
        """The twin is built per session (the patient's arm is in it); a real robot persists."""
        spec = request.driver
        if self.driver is not None and spec == self.driver_spec and spec.kind != "twin":
            return self.driver
        if self.driver is not None:
            self.driver.close()
        self.driver, self.driver_spec = spec.build(q0=request.q[0]), spec
        self.driver.enable()
        return self.driver

    def _run(self, request: RunRequest) -> None:
        sid = request.session_id
        if self.latched is not None:
            self.events.put(("done", sid, {"status": "aborted", "stop_reason":
                                           f"motion is stopped ({self.latched}); resume first"}))
            return
        motion = Motion(request.q, request.qd, request.qdd)
        self.current, self.cancelled, self.controller = sid, None, None
        self.robot, self.limits = request.driver.robot(), request.limits
        self.arm_weight = request.driver.arm_weight()
        names = self.robot.joint_names
        driver = self._driver_for(request)
        if request.dry_run is not None:
            rehearsal = self._rehearse(request, motion)
            self.events.put(("dry_run", sid, rehearsal))
            if rehearsal["status"] != "completed":
                self.events.put(("done", sid, {"status": "aborted", "stop_reason":
                                               "refused by the twin dry run: "
                                               f"{rehearsal['stop_reason']}"}))
                return
        driver.enable()                 # holds the pose and restarts real-time pacing
        supervisor = Supervisor(request.limits, names, driver.period_s,
                                arm_weight=self.arm_weight)
        publisher = _Publisher(self.events, sid)
        self.controller = Controller(driver, supervisor, heartbeat=self.heartbeat,
                                     publish=publisher, publish_every=request.record_every)
        if self.cancelled is not None:
            self.current = None
            self.events.put(("done", sid, {"status": "stopped", "stop_reason": self.cancelled}))
            return
        self.events.put(("status", sid, {"status": "running", "started_at": time.time()}))
        try:
            with realtime_priority() if driver.realtime else contextlib.nullcontext():
                result = self.controller.run(motion)
        except MotionRefused as exc:
            self.events.put(("done", sid, {"status": "aborted", "stop_reason": str(exc)}))
            return
        finally:
            self.current = None
            publisher.flush()
        summary = run_summary(result, self.robot)
        pacing = getattr(driver, "pacing_stats", lambda: None)()
        if pacing is not None:
            summary["pacing"] = {"periods": pacing.n, "overruns": pacing.overruns,
                                 "period_error_p50_ms": pacing.period_error_p50_s * 1e3,
                                 "period_error_p99_ms": pacing.period_error_p99_s * 1e3,
                                 "period_error_max_ms": pacing.period_error_max_s * 1e3}
        if result.event is not None:
            self.latched = result.event.message
            self.events.put(("event", sid, summary["event"]))
        self.events.put(("done", sid, summary))

    def _rehearse(self, request: RunRequest, motion: Motion) -> dict:
        """The same motion on a fast twin from the arm's measured pose, with a virtual console."""
        twin = request.dry_run.build(q0=self.driver.read().q)
        twin.enable()
        try:
            summary = rehearse(twin, self.robot, request.limits, motion,
                               arm_weight=self.arm_weight)
        finally:
            twin.close()
        summary.pop("recording", None)
        return summary


def controller_process_main(commands, events, heartbeat_value) -> None:
    """Entry point of the controller process (spawned)."""
    try:
        import os
        os.nice(-5)                         # ahead of the web server where permitted
    except (OSError, AttributeError):
        pass
    worker = ControllerWorker(events, heartbeat_value)
    events.put(("ready", None, {}))

    def listen() -> None:
        while True:
            try:
                command = commands.recv()
            except (EOFError, OSError):
                command = ("shutdown",)
            if not worker.handle(command):
                return

    threading.Thread(target=listen, name="controller-commands", daemon=True).start()
    worker.serve()
