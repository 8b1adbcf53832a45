"""The rehearsal process: the fast twin's dry run of a session, in a process of its own, kept
ready.

The controller process runs the real arm tick by tick; a rehearsal thread beside it would fight
that loop for the GIL (measured on exo6: period error p99 0.25-0.49 ms alone, 0.73-3.7 ms with a
rehearsal thread, and 24-115 missed deadlines in 4 s instead of 7). So the rehearsal runs here,
in a child started when the controller starts (its ~1 s of imports are paid before any session)
and reused session after session.

Channels, all owned by the parent (:class:`RehearsalProcess`): the child's stdin and stdout carry
pickled messages (a :class:`RehearsalJob` in, ``("ready", None)`` and ``("result", job_id,
summary)`` out; nothing else writes to that stdout); the motion crosses in the job as what the
controller got (a :class:`PlannedMotion`: the segments, kilobytes; the child samples them as its
loop reaches them, the same numbers as the real run's); a small mapped file holds the progress
the real run reads every tick without a message (:data:`JOB`, :data:`HORIZON`, :data:`STATE`,
:data:`CANCEL`, :data:`REAL`, int64 each, written by one side only). The child ends at EOF on
stdin, and mid-job when its parent is no longer the controller process (a killed controller
cannot cancel it): a dead controller takes it down.

The child runs at nice 5 (absolute, whatever it inherited: the controller process runs at -10;
below the real-time loop, the web server and a browser on the same machine) and paces itself:
at most ``ahead_max`` ticks (the lead, the start buffer and
:data:`app.sessions.rehearsal_ahead.PACE_AHEAD_S`) ahead of the real run's tick, so after its
first burst it takes the CPU for ~5 ms a second of motion instead of all of it for seconds.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

JOB, HORIZON, STATE, CANCEL, REAL = range(5)    # slots of the progress file
_SLOTS = 5
RUNNING, COMPLETED, SHORT = 0, 1, 2         # STATE: still going, the whole motion, ended short
PROGRESS_EVERY = 16       # ticks between the rehearsal's progress reports (16 ms of motion)
REHEARSAL_NICE = 5        # absolute: below the real-time loop, the web server and a browser
PACE_POLL_S = 0.005       # a rehearsal far enough ahead looks this often whether to go on
READY_TIMEOUT_S = 60.0    # the child's imports, on a loaded machine
_SHM_DIR = "/dev/shm" if os.path.isdir("/dev/shm") else None


@dataclass(frozen=True)
class RehearsalJob:
    """One rehearsal: ``spec`` builds the fast twin (the patient model in it) at ``q0`` (dof,)
    [rad], the real arm's measured start; ``arm`` (the real driver's spec) gives the supervisor's
    arm weight; ``motion``: the run's set-points (a :class:`PlannedMotion` or arrays);
    ``ahead_max``: ticks the rehearsal may run ahead of the real run's (:data:`REAL`), so it
    takes the CPU in short bursts, not all at the start."""

    job_id: int
    spec: object
    arm: object
    limits: object
    q0: np.ndarray
    motion: object
    ahead_max: int


class RehearsalRun:
    """The parent's view of one job: progress from the shared file, the summary when it ends."""

    def __init__(self, owner: RehearsalProcess, job: RehearsalJob, on_result):
        self._owner, self.job, self._on_result = owner, job, on_result
        self._done = threading.Event()
        self.summary: dict | None = None

    def progress(self) -> tuple[int, int]:
        """(state, horizon): ``horizon`` ticks rehearsed clean (every set-point before it ran on
        the twin and every sample it led to passed the supervisor); state RUNNING, COMPLETED or
        SHORT (tripped, refused, failed, cancelled, or the process died)."""
        p, summary = self._owner.progress, self.summary
        if summary is not None and summary.get("status") != "completed":
            return SHORT, int(p[HORIZON]) if int(p[JOB]) == self.job.job_id else 0
        if int(p[JOB]) != self.job.job_id:
            return SHORT, 0
        state = int(p[STATE])                   # first: a final state's horizon is final
        return state, int(p[HORIZON])

    def wait(self, horizon: int, timeout_s: float) -> tuple[int, int]:
        """Wait up to ``timeout_s`` until ``horizon`` ticks are rehearsed or the rehearsal ends;
        the progress then. Polls: the child writes the progress without a message."""
        deadline = time.monotonic() + timeout_s
        while True:
            state, done = self.progress()
            if state != RUNNING or done >= horizon or time.monotonic() >= deadline:
                return state, done
            time.sleep(2e-4)

    def real_at(self, tick: int) -> None:
        """The real run is at ``tick`` (the rehearsal paces itself at most ``ahead_max``
        ticks ahead of it)."""
        self._owner.progress[REAL] = tick

    def cancel(self) -> None:
        self._owner.progress[CANCEL] = self.job.job_id

    def result(self, timeout_s: float) -> dict | None:
        """The rehearsal's run summary (None if it has not ended within ``timeout_s``)."""
        return self.summary if self._done.wait(timeout_s) else None

    def _finish(self, summary: dict) -> None:
        if self.summary is not None:
            return
        self.summary = summary
        if self._on_result is not None:       # before a waiter goes on: its report comes first
            self._on_result(summary)
        self._done.set()


class RehearsalProcess:
    """The rehearsal child of the controller process, started at once and restarted on demand."""

    def __init__(self):
        self._lock = threading.Lock()
        self._jobs = 0
        self._current: RehearsalRun | None = None
        self._child: subprocess.Popen | None = None
        self._spawn()

    def _spawn(self) -> None:
        fd, path = tempfile.mkstemp(prefix="rehab-progress-", dir=_SHM_DIR)
        os.ftruncate(fd, 8 * _SLOTS)
        os.close(fd)
        # a plain view: indexing a memmap costs microseconds, the loop reads it every tick
        self.progress = np.memmap(path, dtype=np.int64, mode="r+",
                                  shape=(_SLOTS,)).view(np.ndarray)
        self.progress[:] = (-1, 0, SHORT, -1, 0)
        self._ready = threading.Event()
        self._child = subprocess.Popen([sys.executable, "-m", "app.sessions.rehearsal_process",
                                        path], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        threading.Thread(target=self._read, args=(self._child, path, self._ready),
                         name="rehearsal-results", daemon=True).start()

    def _read(self, child: subprocess.Popen, progress_path: str, ready: threading.Event) -> None:
        """The child's messages, until EOF (it died or closed): a job in flight then ends."""
        try:
            while True:
                kind, *rest = pickle.load(child.stdout)
                if kind == "ready":
                    os.unlink(progress_path)        # mapped on both sides now
                    ready.set()
                elif kind == "result":
                    run = self._current
                    if run is not None and run.job.job_id == rest[0]:
                        run._finish(rest[1])
        except (EOFError, OSError, pickle.UnpicklingError):
            pass
        child.wait()
        if not ready.is_set():                      # it ended before mapping the file
            try:
                os.unlink(progress_path)
            except OSError:
                pass
        run = self._current
        if run is not None and child is self._child:
            run._finish({"status": "aborted", "stop_reason": "the rehearsal process ended "
                         f"(exit code {child.returncode}) during the dry run", "samples": 0})

    @property
    def pid(self) -> int | None:
        return None if self._child is None else self._child.pid

    def start(self, *, spec, arm, limits, q0, motion, ahead_max: int,
              on_result: Callable[[dict], None] | None = None) -> RehearsalRun:
        """Rehearse ``motion`` (a :class:`PlannedMotion`, or q, qd, qdd arrays) on a twin built
        from ``spec`` at ``q0``; returns at once. ``on_result(summary)`` is called (from a
        reader thread) when it ends."""
        with self._lock:
            if self._child.poll() is not None:          # died since: a new one (~1 s)
                self._spawn()
            if not self._ready.wait(READY_TIMEOUT_S):
                raise RuntimeError("the rehearsal process did not start")
            self._jobs += 1
            job = RehearsalJob(self._jobs, spec, arm, limits, np.array(q0, float), motion,
                               int(ahead_max))
            run = RehearsalRun(self, job, on_result)
            self.progress[HORIZON], self.progress[STATE], self.progress[REAL] = 0, RUNNING, 0
            self.progress[JOB] = job.job_id
            self._current = run
            try:
                pickle.dump(job, self._child.stdin)
                self._child.stdin.flush()
            except (BrokenPipeError, OSError) as exc:
                run._finish({"status": "aborted", "stop_reason": f"the rehearsal process did "
                             f"not take the job: {exc}", "samples": 0})
            return run

    def close(self) -> None:
        child = self._child
        if child is None:
            return
        try:
            child.stdin.close()                 # EOF: the child ends
            child.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            child.kill()


# -- the child --------------------------------------------------------------------------------

class _Cancelled(Exception):
    """The real run has ended (or the controller process is gone): the rehearsal stops where it
    is."""


def _rehearse_job(job: RehearsalJob, progress: np.ndarray, parent: int) -> dict:
    from app.control.rehearsal import rehearse

    def cancelled() -> bool:
        return progress[CANCEL] == job.job_id or os.getppid() != parent

    def report(snapshot: dict) -> None:
        if cancelled():
            raise _Cancelled
        if snapshot["status"] == "running":
            progress[HORIZON] = tick = snapshot["tick"]
            while tick - progress[REAL] > job.ahead_max:     # far enough ahead: wait for it
                if cancelled():
                    raise _Cancelled
                time.sleep(PACE_POLL_S)
        else:                                   # the rehearsal's stop: the horizon is final
            progress[STATE] = SHORT

    twin = None
    try:
        twin = job.spec.build(q0=job.q0)
        twin.enable()
        summary = rehearse(twin, job.spec.robot(), job.limits, job.motion,
                           arm_weight=job.arm.arm_weight(), publish=report,
                           publish_every=PROGRESS_EVERY)
    except _Cancelled:
        summary = {"status": "cancelled", "stop_reason": "the real run ended first",
                   "samples": int(progress[HORIZON])}
    except Exception as exc:                    # reported, never silent: the real run stops
        summary = {"status": "aborted", "stop_reason": f"the dry run failed: {exc}",
                   "samples": int(progress[HORIZON])}
    finally:
        if twin is not None:
            twin.close()
    summary.pop("recording", None)
    progress[STATE] = COMPLETED if summary["status"] == "completed" else SHORT
    return summary


def main(progress_path: str) -> None:
    parent = os.getppid()                   # the controller process: its death ends us
    try:                                    # first, so that every thread started later has it
        if os.getpriority(os.PRIO_PROCESS, 0) < REHEARSAL_NICE:
            os.setpriority(os.PRIO_PROCESS, 0, REHEARSAL_NICE)
    except (AttributeError, OSError):
        pass
    import app.control.rehearsal  # noqa: F401  (the imports, before "ready")
    import app.twin  # noqa: F401
    out = sys.stdout.buffer
    sys.stdout = sys.stderr                     # the message pipe is ours alone
    progress = np.memmap(progress_path, dtype=np.int64, mode="r+",
                         shape=(_SLOTS,)).view(np.ndarray)
    pickle.dump(("ready", None), out)
    out.flush()
    while True:
        try:
            job = pickle.load(sys.stdin.buffer)
        except (EOFError, OSError):
            return
        if job is None:
            return
        summary = _rehearse_job(job, progress, parent)
        pickle.dump(("result", job.job_id, summary), out)
        out.flush()


if __name__ == "__main__":
    main(sys.argv[1])
