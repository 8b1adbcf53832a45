"""Report PDFs rendered off the server: a few worker processes, a queue, retries, stored results.

Drawing a report (matplotlib, fpdf2) takes 0.3-1.5 s of CPU. In a thread of the server it holds
the GIL, and the event loop that answers stops and reads waits behind it; so every PDF is drawn
in a worker process of its own (spawned, at ``nice`` +10: the controller and the server come
first on a 2-core machine), which stores it (``session_reports``, keyed by the report's
fingerprint) together with the session's outcome metrics.

Work arrives two ways. A session that ends is *queued* (:meth:`ReportRenderer.queue`, from the
session manager's listener); finished sessions with no stored report are queued when the console
starts (:meth:`backfill`); a queued job waits ``QUEUED_DELAY_S`` (1 s) first. A request for one
report (``GET …/report.pdf``, a FHIR ``Binary`` read, a push) is *urgent* (:meth:`render`): it
goes ahead of every queued one and shares the job of its session when one is already queued or
running. A job that fails (an exception, the worker dying, no answer within ``timeout_s``) is
retried after ``retry_delay_s`` (doubling), at most ``attempts`` times; a queued job of a
session whose end is not committed yet fails the same way and is retried. Nothing here runs on
the event loop: callers get a ``concurrent.futures.Future``.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from concurrent.futures import Future, InvalidStateError
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, field

from app.reports.render_worker import Worker, base_nice

log = logging.getLogger(__name__)

URGENT, QUEUED = 0, 1
# A session's end reaches the listener before the recorder commits it, and the clinician acts
# then (stop, resume, the next session): a queued job waits this long before it may start.
QUEUED_DELAY_S = 1.0


class ReportUnavailable(RuntimeError):
    """The workers could not make a report (every attempt failed, or the console is stopping);
    the message names why."""


@dataclass
class _Job:
    sid: int
    priority: int
    seq: int
    future: Future = field(default_factory=Future)
    attempts: int = 0
    not_before: float = 0.0
    running: bool = False
    again: bool = False         # queued while running: draw once more after (it may have ended)
    errors: list[str] = field(default_factory=list)


def _settle(future: Future, pdf: bytes | None = None, *,
            error: Exception | None = None) -> None:
    """Answer a job's future, unless a caller cancelled it (a slot thread must never raise)."""
    try:
        if error is not None:
            future.set_exception(error)
        else:
            future.set_result(pdf)
    except InvalidStateError:
        pass


def _ordinary_priority() -> None:
    """The calling slot thread at the server's ordinary niceness: it inherits its creator's, and
    the first job may come from the recorder's thread (nice -5, the stop path)."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), base_nice())
    except (AttributeError, OSError):
        pass


class ReportRenderer:
    """The console's report workers (started on the first job) and their queue."""

    def __init__(self, db_path, *, workers: int = 1, attempts: int = 3,
                 retry_delay_s: float = 1.0, timeout_s: float = 120.0,
                 queued_delay_s: float = QUEUED_DELAY_S):
        if not (isinstance(workers, int) and 1 <= workers <= 8):
            raise ValueError(f"workers: got {workers!r}; allowed: a whole number 1..8")
        if not (isinstance(attempts, int) and 1 <= attempts <= 10):
            raise ValueError(f"attempts: got {attempts!r}; allowed: a whole number 1..10")
        if not (0 <= retry_delay_s <= 60 and 0 < timeout_s <= 3600 and 0 <= queued_delay_s <= 60):
            raise ValueError(f"retry_delay_s {retry_delay_s!r}, timeout_s {timeout_s!r}, "
                             f"queued_delay_s {queued_delay_s!r}: allowed 0..60 s, (0, 3600] s "
                             "and 0..60 s")
        self.db_path, self.workers, self.attempts = str(db_path), workers, attempts
        self.retry_delay_s, self.timeout_s = retry_delay_s, timeout_s
        self.queued_delay_s = queued_delay_s
        self._jobs: dict[int, _Job] = {}           # waiting or running, by session
        self._waiting: list[_Job] = []
        self._changed = threading.Condition()
        self._seq = 0
        self._threads: list[threading.Thread] = []
        self._workers: dict[int, Worker] = {}      # by slot
        self._closing = False
        self.stats = {"rendered": 0, "retried": 0, "failed": 0, "urgent": 0, "queued": 0}

    # -- what callers use ----------------------------------------------------------------------
    def queue(self, sid: int) -> Future:
        """Render and store session ``sid``'s report in the background (it has ended)."""
        return self._submit(sid, QUEUED)

    def render(self, sid: int) -> Future:
        """Session ``sid``'s report, ahead of every queued one (a caller waits for it)."""
        return self._submit(sid, URGENT)

    def pdf(self, sid: int) -> bytes:
        """:meth:`render` and wait (for worker threads, never the event loop);
        ReportUnavailable when it cannot be made in time."""
        try:
            return self.render(sid).result(self.timeout_s * self.attempts + 5)
        except FutureTimeout:
            raise ReportUnavailable(f"the report of session {sid} was not made in time") from None

    def listener(self, sid: int, message: dict) -> None:
        """For ``SessionManager.add_listener``: queue a session the moment it ends. Called on
        the recorder's thread for every live message, so it only looks at the status."""
        from app.reports.record import FINISHED
        if message.get("status") in FINISHED:
            self.queue(sid)

    def backfill(self, db) -> list[int]:
        """Queue every finished session with no stored report (the console was stopped before
        it was drawn, or the session predates the workers); the ids queued."""
        from app.reports.record import FINISHED
        marks = ", ".join("?" for _ in FINISHED)
        sids = [row[0] for row in db.execute(
            f"SELECT id FROM sessions WHERE status IN ({marks}) AND id NOT IN "
            "(SELECT session_id FROM session_reports) ORDER BY id", FINISHED).fetchall()]
        for sid in sids:
            self.queue(sid)
        return sids

    def worker_pids(self) -> list[int]:
        """The process ids of the live workers."""
        return [w.process.pid for w in list(self._workers.values()) if w.process.is_alive()]

    def close(self) -> None:
        """Stop the workers at once, a report half-drawn too (its transaction rolls back); jobs
        not finished fail (a queued one is backfilled at the next start)."""
        with self._changed:
            self._closing = True
            dropped = list(self._waiting)
            self._waiting.clear()
            self._changed.notify_all()
        for job in dropped:
            self._jobs.pop(job.sid, None)
            _settle(job.future, error=ReportUnavailable("the console is stopping"))
        for worker in list(self._workers.values()):
            worker.stop_now()
        for thread in self._threads:
            thread.join(10)

    # -- the queue ---------------------------------------------------------------------------
    def _submit(self, sid: int, priority: int) -> Future:
        with self._changed:
            if self._closing:
                future: Future = Future()
                future.set_exception(ReportUnavailable("the console is stopping"))
                return future
            self.stats["urgent" if priority == URGENT else "queued"] += 1
            job = self._jobs.get(sid)
            if job is None:
                self._seq += 1
                job = self._jobs[sid] = _Job(sid, priority, self._seq, not_before=(
                    time.monotonic() + self.queued_delay_s if priority == QUEUED else 0.0))
                self._waiting.append(job)
            elif job.running and priority == QUEUED:  # the session ended while it was drawn
                job.again = True
            elif priority < job.priority:           # a caller now waits for a queued job
                job.priority, job.not_before = priority, min(job.not_before, time.monotonic())
            if len(self._threads) < self.workers:
                self._start_slot()
            self._changed.notify()
            return job.future

    def _start_slot(self) -> None:
        thread = threading.Thread(target=self._slot, args=(len(self._threads),), daemon=True,
                                  name=f"report-slot-{len(self._threads)}")
        self._threads.append(thread)
        thread.start()

    def _next(self) -> _Job | None:
        """The most urgent job that may run now (None when closing); waits for one."""
        with self._changed:
            while not self._closing:
                now = time.monotonic()
                ready = [j for j in self._waiting if j.not_before <= now]
                if ready:
                    job = min(ready, key=lambda j: (j.priority, j.seq))
                    self._waiting.remove(job)
                    job.running = True
                    return job
                later = [j.not_before - now for j in self._waiting]
                self._changed.wait(min(later) if later else None)
            return None

    def _slot(self, index: int) -> None:
        _ordinary_priority()
        worker = None
        try:
            while (job := self._next()) is not None:
                if self._closing:                  # taken as close() began: no new worker
                    job.attempts = self.attempts
                    self._failed(job, "the console is stopping")
                    continue
                if worker is None or not worker.process.is_alive():
                    if worker is not None:
                        worker.kill()
                    worker = self._workers[index] = Worker(self.db_path,
                                                            f"rehab-report-{index}")
                job.attempts += 1
                try:
                    pdf = worker.ask(job.sid, job.priority == QUEUED, self.timeout_s)
                except (RuntimeError, OSError, EOFError) as exc:
                    self._failed(job, str(exc))
                    continue
                with self._changed:
                    self._jobs.pop(job.sid, None)
                    self.stats["rendered"] += 1
                _settle(job.future, pdf)
                self._again(job)
        finally:
            if worker is not None:
                worker.close()

    def _failed(self, job: _Job, error: str) -> None:
        job.errors.append(error)
        with self._changed:
            if job.attempts < self.attempts and not self._closing:
                job.running = False
                self.stats["retried"] += 1
                job.not_before = time.monotonic() + self.retry_delay_s * 2 ** (job.attempts - 1)
                self._waiting.append(job)
                self._changed.notify()
                return
            job.running = False
            self._jobs.pop(job.sid, None)
            self.stats["failed"] += 1
        log.warning("report of session %s failed after %d attempt(s): %s", job.sid,
                    job.attempts, "; ".join(job.errors))
        _settle(job.future, error=ReportUnavailable(
            f"the report of session {job.sid} failed {job.attempts} time(s): {job.errors[-1]}"))
        self._again(job)

    def _again(self, job: _Job) -> None:
        if job.again and not self._closing:
            self.queue(job.sid)
