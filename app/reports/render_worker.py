"""A report worker process (spawned, at nice +10) and the server's handle on it.

The process answers ``(session id, queued)`` on its pipe with ``("ok", pdf)`` or
``("error", text)``: it stores the session's outcome metrics and report PDF
(:func:`render_in_worker`). The handle (:class:`Worker`) sends one job and waits for its answer,
noticing a process that died or went silent.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time

WORKER_NICE = 10


class NotFinishedYet(Exception):
    """A queued session's end is not in the database yet (the recorder commits it): retry."""


def render_in_worker(db, sid: int, *, queued: bool) -> bytes:
    """The worker's job: session ``sid``'s outcome metrics and report PDF, stored when it has
    finished (a running session's report is drawn but not stored). A queued job of a session
    that has not finished raises :class:`NotFinishedYet`."""
    from app.reports.record import load_record, outcomes
    from app.reports.service import session_report
    record = load_record(db, sid)
    if queued and not record.finished:
        raise NotFinishedYet(f"session {sid} is {record.session['status']}, not finished")
    outcomes(db, record)                    # stored first: $everything reads them
    return session_report(db, sid)


def worker_main(connection, db_path: str, nice: int) -> None:
    """The worker process: answers ``(sid, queued)`` with ``("ok", pdf)`` or ``("error", text)``."""
    try:                # absolute: the spawning thread's own niceness (-5 on the stop path) aside
        os.setpriority(os.PRIO_PROCESS, 0, nice)
    except (AttributeError, OSError):
        pass
    from app.storage import Storage
    import app.reports.service  # noqa: F401  (matplotlib and fpdf2 loaded before the first job)
    storage = Storage(db_path)
    db = storage.connect()
    connection.send(("ready", None))
    while True:
        try:
            message = connection.recv()
        except (EOFError, OSError):          # the server has gone
            return
        if message is None:
            return
        sid, queued = message
        try:
            connection.send(("ok", render_in_worker(db, sid, queued=queued)))
        except Exception as exc:             # the answer names it; the server retries
            connection.send(("error", f"{type(exc).__name__}: {exc}"))
            db.close()
            db = storage.connect()           # a fresh connection after any failure


def base_nice() -> int:
    """The server's ordinary niceness: its main thread's (a Linux thread id is a process id)."""
    try:
        return os.getpriority(os.PRIO_PROCESS, os.getpid())
    except (AttributeError, OSError):
        return 0


class Worker:
    """One worker process and its pipe; restarted by its slot thread when it dies."""

    def __init__(self, db_path: str, name: str):
        ctx = mp.get_context("spawn")
        self.connection, child = ctx.Pipe()
        self.process = ctx.Process(target=worker_main, name=name, daemon=True,
                                   args=(child, db_path, base_nice() + WORKER_NICE))
        self.process.start()
        child.close()

    def ask(self, sid: int, queued: bool, timeout_s: float) -> bytes:
        """The PDF, or RuntimeError naming why not (the process is killed when it is silent)."""
        self.connection.send((sid, queued))
        deadline = time.monotonic() + timeout_s
        while True:
            if self.connection.poll(0.1):
                kind, value = self.connection.recv()
                if kind == "ready":
                    continue
                if kind == "ok":
                    return value
                raise RuntimeError(value)
            if not self.process.is_alive():
                raise RuntimeError(f"the report worker died (exit code {self.process.exitcode})")
            if not time.monotonic() < deadline:        # NaN-proof: only a real "in time" waits
                self.kill()
                raise RuntimeError(f"the report worker gave no answer in {timeout_s:g} s")

    def stop_now(self) -> None:
        """Kill the process only (from another thread): the slot thread that owns the pipe sees
        the death and closes it, so no two threads close one descriptor."""
        if self.process.is_alive():
            self.process.kill()

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5)
        self.connection.close()

    def close(self) -> None:
        try:
            self.connection.send(None)
        except (OSError, ValueError):
            pass
        self.process.join(2)
        self.kill()
