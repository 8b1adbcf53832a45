"""What the recorder owes the database, written in the order that matters, retried, never lost.

The recorder thread (:class:`app.sessions.manager.SessionManager`) takes each message from the
controller, does what it means in memory at once (the session is no longer active, the live
view is told) and queues its writes here. :meth:`PendingWrites.write` then writes, in order:
safety events first, each in a transaction of its own; then the samples, one transaction per
session; then the session rows (status, dry run, the end), each after the samples before it.
A transient error (``database is locked`` or ``busy``: another process holds the write lock;
``database unavailable``: the PostgreSQL server restarting, the connection opened again;
``disk I/O error``) leaves everything queued and backs off (50 ms doubling to 1 s); the
recorder's connection waits at most ``BUSY_TIMEOUT_MS`` a try, so it keeps draining the queue
and feeding the live view while the lock is held. Any other error is not retried: the write is
dropped and marked, a ``recording_lost`` safety event naming what was lost and why.
"""

from __future__ import annotations

import json
import logging
import sqlite3
import time
from collections import deque
from dataclasses import dataclass, field
from collections.abc import Callable

from app.motion.samples import SampleBlock
from app.storage import drive_references as reference_store
from app.storage import iso_utc, write_transaction
from app.storage import samples as sample_store
from app.storage import sessions as session_store

log = logging.getLogger(__name__)

BUSY_TIMEOUT_MS = 100          # a try waits this long for the write lock, then backs off
RETRY_FIRST_S = 0.05
RETRY_MAX_S = 1.0
LOST = "recording_lost"
_TRANSIENT = ("locked", "busy", "disk i/o error", "unable to open",
              "database unavailable")        # PostgreSQL: the server restarting, reconnected


def transient(exc: BaseException) -> bool:
    """Whether a database error may go away by itself (another writer holds the lock)."""
    return isinstance(exc, sqlite3.OperationalError) and any(
        text in str(exc).lower() for text in _TRANSIENT)


@dataclass
class _Update:
    """A session row write: ``kind`` status | dry_run | done, and what to do once written."""

    kind: str
    session_id: int
    payload: dict
    at_s: float                      # when it arrived (epoch s): the end's ``ended_at``
    after: Callable[[], None] | None = None


@dataclass
class PendingWrites:
    """Queued writes and the back-off state (one recorder at a time uses it)."""

    events: deque = field(default_factory=deque)          # (session id, event dict)
    samples: dict = field(default_factory=dict)           # session id -> [SampleBlock]
    updates: deque = field(default_factory=deque)         # _Update
    retry_at: float = 0.0
    backoff_s: float = RETRY_FIRST_S
    retries: int = 0                                      # transient failures so far
    lost: int = 0                                         # marks written

    # -- queueing (never touches the database) ---------------------------------------------------
    def add_samples(self, sid: int, block: SampleBlock) -> None:
        self.samples.setdefault(sid, []).append(block)

    def add_event(self, sid: int, event: dict) -> None:
        self.events.append((sid, event))

    def add_update(self, kind: str, sid: int, payload: dict, after=None) -> None:
        self.updates.append(_Update(kind, sid, payload, time.time(), after))

    def mark_lost(self, sid: int, what: str, why: str, t_s: float | None = None) -> None:
        """Queue the mark of something that will never be stored (itself a safety event)."""
        log.error("session %s: %s not stored: %s", sid, what, why)
        self.events.append((sid, {"kind": LOST, "t_s": t_s, "message":
                                  f"{what} not stored: {why}"}))

    @property
    def empty(self) -> bool:
        return not (self.events or self.updates or any(self.samples.values()))

    # -- writing ---------------------------------------------------------------------------------
    def write(self, db, *, now: float | None = None) -> bool:
        """Write what is pending unless backing off; True when nothing is left queued."""
        now = time.monotonic() if now is None else now
        if self.empty:
            return True
        if now < self.retry_at:
            return False
        try:
            self._write_events(db)
            self._write_samples(db)
            self._write_updates(db)
        except sqlite3.Error as exc:
            if not transient(exc):
                raise
            self.retries += 1
            self.retry_at = time.monotonic() + self.backoff_s
            self.backoff_s = min(RETRY_MAX_S, self.backoff_s * 2)
            return False
        self.backoff_s = RETRY_FIRST_S
        return True

    def write_all(self, db, timeout_s: float) -> bool:
        """Keep writing (with the back-off) until nothing is left or ``timeout_s`` passed."""
        deadline = time.monotonic() + timeout_s
        while not self.write(db):
            if time.monotonic() > deadline:
                return False
            time.sleep(max(0.0, min(self.retry_at - time.monotonic(), 0.25)))
        return True

    def _write_events(self, db) -> None:
        while self.events:
            sid, event = self.events[0]
            try:
                with write_transaction(db):
                    session_store.add_safety_event(db, sid, event)
            except sqlite3.Error as exc:
                if transient(exc):
                    raise
                log.error("safety event of session %s not stored: %s (%s)", sid, exc, event)
            if event.get("kind") == LOST:
                self.lost += 1
            self.events.popleft()

    def _write_samples(self, db) -> None:
        for sid in list(self.samples):
            blocks = self.samples[sid]
            if not blocks:
                continue
            try:
                sample_store.append_blocks(db, sid, blocks)
            except Exception as exc:                  # noqa: BLE001 - marked, never silent
                if transient(exc):
                    raise
                first, last = blocks[0], blocks[-1]
                self.mark_lost(sid, f"samples k={first.k0}..{last.k0 + last.n - 1} "
                               f"({sum(b.n for b in blocks)})", str(exc), float(first.t_s[0]))
                self._write_events(db)
            self.samples[sid] = []

    def _write_updates(self, db) -> None:
        while self.updates:
            update = self.updates[0]
            try:
                with write_transaction(db):
                    _apply(db, update)
            except sqlite3.Error as exc:
                if transient(exc):
                    raise
                log.error("session %s: %s not stored: %s", update.session_id, update.kind, exc)
            except Exception as exc:                  # noqa: BLE001 - a bad record: logged
                log.error("session %s: %s not stored: %s", update.session_id, update.kind, exc)
            self.updates.popleft()
            if update.after is not None:
                update.after()


def _apply(db, update: _Update) -> None:
    sid, payload = update.session_id, update.payload
    if update.kind == "status":
        session_store.update_session(db, sid, status=payload.get("status", "running"),
                                     started_at=iso_utc(payload["started_at"]))
    elif update.kind == "dry_run":
        session_store.update_session(db, sid, dry_run=json.dumps(payload))
    elif update.kind == "done":
        metrics = {k: v for k, v in payload.items() if k not in ("status", "stop_reason")}
        known = (session_store.get_session(db, sid) or {}).get("metrics") or {}
        session_store.update_session(db, sid, status=payload["status"],
                                     stop_reason=payload.get("stop_reason"),
                                     ended_at=iso_utc(update.at_s),
                                     metrics=json.dumps({**known, **metrics}))
    elif update.kind == "references":
        for axis in payload["axes"]:
            if not axis["restored"]:            # a restored one is stored already
                reference_store.record_reference(
                    db, station=payload["station"], robot=payload["robot"],
                    **{k: axis[k] for k in ("joint", "node_id", "referenced", "method",
                                            "homing_method", "q_ref_rad", "zero_offset_counts",
                                            "power_marker", "reason", "by_whom", "at")})
    else:
        raise ValueError(f"update kind {update.kind!r}: status, dry_run, done or references")
