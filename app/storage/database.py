"""The console's one SQLite file: connections with the pragmas, and the migrations.

Every connection gets ``foreign_keys=ON`` (SQLite forgets it per connection), ``synchronous=FULL``
(a committed transaction survives a power cut) and a busy timeout; the file is in WAL mode, so
readers never block the recorder's writes. Connections are made with ``check_same_thread=False``
and each is used by one thread at a time: :meth:`Storage.thread_db` keeps one per thread.
"""

from __future__ import annotations

import contextlib
import datetime
import sqlite3
import threading
from pathlib import Path

import sqlite_utils

from app.exceptions import ConsoleError
from app.storage.schema import migration_set

BUSY_TIMEOUT_MS = 5000
PRAGMAS = ("PRAGMA foreign_keys=ON", "PRAGMA synchronous=FULL",
           f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")


class NotFound(ConsoleError, LookupError):
    """No stored record of that kind has that id."""

    def __init__(self, kind: str, key: object):
        self.kind, self.key = kind, key
        super().__init__(f"no {kind} {key!r}")


def utc_now() -> str:
    """The current time as ISO 8601 UTC with microseconds: the one format of every stored
    timestamp (``2025-01-31T08:15:00.123456+00:00``)."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="microseconds")


def iso_utc(epoch_s: float) -> str:
    """A Unix time [s] in the format of :func:`utc_now`."""
    return datetime.datetime.fromtimestamp(epoch_s, datetime.UTC).isoformat(
        timespec="microseconds")


@contextlib.contextmanager
def write_transaction(db: sqlite_utils.Database):
    """``BEGIN IMMEDIATE`` ... ``COMMIT``, rolled back on any error. Immediate: the write lock is
    taken (waiting up to the busy timeout) before the first read, so a read-then-write cannot
    fail half-way because another connection committed in between. Nested: a savepoint."""
    if db.conn.in_transaction:
        with db.atomic():
            yield db
        return
    db.conn.execute("BEGIN IMMEDIATE")
    try:
        yield db
    except BaseException:
        if db.conn.in_transaction:
            db.conn.execute("ROLLBACK")
        raise
    try:
        db.conn.execute("COMMIT")
    except BaseException:
        if db.conn.in_transaction:
            db.conn.execute("ROLLBACK")
        raise


class Storage:
    """The database at ``path``: ``migrate()`` once at start-up, then ``connect()`` per user."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._local = threading.local()

    def __repr__(self) -> str:
        return f"Storage({str(self.path)!r})"

    def connect(self) -> sqlite_utils.Database:
        """A new connection with the pragmas (WAL is a property of the file, set too)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        conn = sqlite3.connect(str(self.path), check_same_thread=False)
        conn.execute("PRAGMA journal_mode=WAL")
        for pragma in PRAGMAS:
            conn.execute(pragma)
        return sqlite_utils.Database(conn, execute_plugins=False)

    def thread_db(self) -> sqlite_utils.Database:
        """This thread's connection, made on first use."""
        db = getattr(self._local, "db", None)
        if db is None:
            db = self._local.db = self.connect()
        return db

    def migrate(self) -> list[str]:
        """Apply the pending migrations in order; returns the names applied (none: up to date)."""
        db = self.connect()
        try:
            migrations = migration_set()
            pending = [m.name for m in migrations.pending(db)]
            migrations.apply(db)
            return pending
        finally:
            db.close()
