"""The session runtime in the server: the controller process, recording, live streams, stops.

``SessionManager`` starts the controller process (``app.sessions.worker``), beats the console
heartbeat into it, turns what it reports into stored sessions, samples and safety events (small
transactions, at most ~100 ms of samples in memory), and fans the latest sample out to live
subscribers. Stop and e-stop go straight down the command pipe: they need no database and no
lock that a request in flight could hold.
"""

from __future__ import annotations

import asyncio
import json
import logging
import multiprocessing as mp
import queue
import threading
import time

from app.sessions.runs import RunRequest
from app.sessions.worker import controller_process_main

log = logging.getLogger(__name__)

HEARTBEAT_PERIOD_S = 0.02
COMMIT_EVERY_S = 0.1


class SessionBusy(Exception):
    """Another session is moving the arm."""


class SessionManager:
    """Owns the controller process for one console."""

    def __init__(self, *, settings, storage):
        self.settings, self.storage = settings, storage
        self._subscribers: dict[int, list[tuple[asyncio.AbstractEventLoop, asyncio.Queue]]] = {}
        self._listeners: list = []
        self._lock = threading.Lock()          # guards subscribers and the active session only
        self._send_lock = threading.Lock()
        self.active: int | None = None
        self.latched: str | None = None
        self._resumed = threading.Event()
        self._resume_reply: dict = {}
        self._resume_lock = threading.Lock()
        self._resume_ticket = 0
        self._running = False
        self.ready = threading.Event()
        self.pusher = None
        if settings.fhir_push_on_finish:           # the hospital gets each session as it ends
            from app.fhir.push import PushOnFinish
            self.pusher = PushOnFinish(storage, settings)

    # -- lifecycle ------------------------------------------------------------------------------
    def start(self) -> None:
        ctx = mp.get_context("spawn")
        self._commands, child = ctx.Pipe()
        self._events = ctx.Queue()
        self._beat = ctx.Value("d", time.monotonic(), lock=False)
        self._process = ctx.Process(target=controller_process_main, name="rehab-controller",
                                    args=(child, self._events, self._beat), daemon=True)
        self._process.start()
        self._running = True
        self._threads = [threading.Thread(target=self._heartbeat_loop, name="heartbeat",
                                          daemon=True),
                         threading.Thread(target=self._event_loop, name="session-recorder",
                                          daemon=True)]
        for thread in self._threads:
            thread.start()

    def shutdown(self) -> None:
        if not self._running:
            return
        self._send(("shutdown",))
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.terminate()
        self._running = False
        self._events.put(("closed", None, {}))
        for thread in self._threads:
            thread.join(timeout=2)
        if self.pusher is not None:
            self.pusher.close()

    @property
    def alive(self) -> bool:
        return self._running and self._process.is_alive()

    def _send(self, command: tuple) -> None:
        with self._send_lock:
            self._commands.send(command)

    def _heartbeat_loop(self) -> None:
        while self._running:
            self._beat.value = time.monotonic()
            time.sleep(HEARTBEAT_PERIOD_S)

    # -- requests ------------------------------------------------------------------------------
    def run(self, request: RunRequest) -> None:
        """Hand a prepared run to the controller (the session row exists, status pending)."""
        with self._lock:
            if self.active is not None:
                raise SessionBusy(f"session {self.active} is moving the arm")
            self.active = request.session_id
        self._send(("run", request))

    def stop(self, session_id: int | None, reason: str) -> None:
        """Protective stop of one session (None: all motion). Idempotent, never blocks."""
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
        for loop, queue in subs:
            try:
                loop.call_soon_threadsafe(_offer, queue, message)
            except RuntimeError:            # the subscriber's loop has closed
                self.unsubscribe(session_id, queue)

    # -- what the controller reports --------------------------------------------------------------
    def _event_loop(self) -> None:
        from app.storage import sessions as store
        db = self.storage.connect()
        pending: dict[int, list] = {}
        last_commit = time.monotonic()
        while True:
            try:
                kind, sid, payload = self._events.get(timeout=COMMIT_EVERY_S)
            except queue.Empty:             # time to commit what we hold
                kind = None
            if kind == "closed":
                break
            try:
                if kind == "samples":
                    pending.setdefault(sid, []).extend(payload)
                    self._broadcast(sid, _live_message(payload[-1], "running"))
                elif kind is not None:
                    self._flush(store, db, pending)
                    self._handle(store, db, kind, sid, payload)
            except Exception:               # a bad record must not stop the recorder
                log.exception("recording %s of session %s failed", kind, sid)
            if pending and time.monotonic() - last_commit >= COMMIT_EVERY_S:
                self._flush(store, db, pending)
                last_commit = time.monotonic()
        self._flush(store, db, pending)

    def _flush(self, store, db, pending: dict) -> None:
        for sid, rows in list(pending.items()):
            if rows:
                store.append_samples(db, sid, rows)
        pending.clear()

    def _handle(self, store, db, kind: str, sid, payload: dict) -> None:
        if kind == "status":
            store.update_session(db, sid, status=payload.get("status", "running"),
                                 started_at=_iso(payload["started_at"]))
            self._broadcast(sid, {"status": "running"})
        elif kind == "dry_run":
            store.update_session(db, sid, dry_run=json.dumps(payload))
        elif kind == "event":
            store.add_safety_event(db, sid, payload)
        elif kind == "done":
            metrics = {k: v for k, v in payload.items() if k not in ("status", "stop_reason")}
            known = (store.get_session(db, sid) or {}).get("metrics") or {}
            metrics = {**known, **metrics}          # what the start recorded (the arm) stays
            store.update_session(db, sid, status=payload["status"],
                                 stop_reason=payload.get("stop_reason"), ended_at=_iso(time.time()),
                                 metrics=json.dumps(metrics))
            if payload.get("event"):
                self.latched = payload["stop_reason"]
            with self._lock:
                if self.active == sid:
                    self.active = None
            self._broadcast(sid, {"status": payload["status"],
                                  "stop_reason": payload.get("stop_reason")})
            if self.pusher is not None:
                self.pusher.submit(sid)
        elif kind in ("resumed", "resume_refused"):
            if kind == "resumed":
                self.latched = None
            if payload.pop("ticket", None) == self._resume_ticket:   # not a late answer
                self._resume_reply = {"resumed": kind == "resumed", **payload}
                self._resumed.set()
        elif kind == "move_refused":
            log.warning("the twin's arm was not moved: %s", payload.get("reason"))
        elif kind == "ready":
            self.ready.set()


def _offer(queue: asyncio.Queue, message: dict) -> None:
    """Put without blocking; a slow subscriber loses its oldest message, never the newest."""
    if queue.full():
        queue.get_nowait()
    queue.put_nowait(message)


def _live_message(row: tuple, status: str) -> dict:
    import math
    k, t_s, phase, q, q_cmd, *_ = row
    return {"t_s": t_s, "phase": phase, "q_deg": [math.degrees(v) for v in q],
            "q_cmd_deg": [math.degrees(v) for v in q_cmd], "status": status}


def _iso(epoch_s: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(epoch_s)) + \
        f".{int((epoch_s % 1) * 1000):03d}Z"
