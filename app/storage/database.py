"""The console's database: one SQLite file (the default), or a PostgreSQL server shared by
several consoles (``Storage("postgresql://user@host:port/dbname")``: :class:`PostgresStorage`,
the dialect in :mod:`app.storage.postgres`). Both have ``connect``, ``thread_db`` and
``migrate``; the storage functions take what either returns.

Every connection gets ``foreign_keys=ON`` (SQLite forgets it per connection), ``synchronous=FULL``
(a committed transaction survives a power cut) and a busy timeout; the file is in WAL mode, so
readers never block the recorder's writes. Connections are made with ``check_same_thread=False``
and each is used by one thread at a time: :meth:`Storage.thread_db` keeps one per thread.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime
import re
import sqlite3
import threading
from pathlib import Path

import sqlite_utils

from app.exceptions import ConsoleError
from app.storage import change_notices, pg_migrations, postgres
from app.storage.schema import MIGRATIONS_DIR, applied_migrations, check_known, migration_set

BUSY_TIMEOUT_MS = 5000
PRAGMAS = ("PRAGMA foreign_keys=ON", "PRAGMA synchronous=FULL",
           f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")


class StorageUnavailable(ConsoleError):
    """The database cannot be reached (or opened); the message says which and why."""

    def __init__(self, where: str, why: object):
        self.where = where
        super().__init__(f"database {where}: cannot connect: {why}")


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
    fail half-way because another connection committed in between. Nested: a savepoint.
    On PostgreSQL: BEGIN and the database's one advisory write lock (:mod:`app.storage.postgres`)."""
    if getattr(db, "dialect", None) == "postgresql":
        with db.transaction(exclusive=True):
            yield db
        return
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


def data_version(db) -> object:
    """A value that changes whenever any connection commits a change (SQLite's
    ``PRAGMA data_version``). PostgreSQL: the event loop's connection counts the change notices
    it has received (no round trip; :mod:`app.storage.change_notices`: a commit elsewhere counts
    once its notice arrives); any other connection, or one without notices, reads the current
    snapshot (a commit always changes it)."""
    if getattr(db, "dialect", None) == "postgresql":
        version = db.change_version()
        if version is not None:
            return version
        return db.execute(postgres.DATA_VERSION).fetchone()[0]
    return db.conn.execute("PRAGMA data_version").fetchone()[0]


class Storage:
    """The database at ``path``: ``migrate()`` once at start-up, then ``connect()`` per user.
    ``Storage("postgresql://…")`` is a :class:`PostgresStorage`."""

    engine = "sqlite"

    def __new__(cls, path: str | Path):
        if cls is Storage and postgres.is_postgres_url(str(path)):
            return super().__new__(PostgresStorage)
        return super().__new__(cls)

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._local = threading.local()

    def __repr__(self) -> str:
        return f"Storage({str(self.path)!r})"

    @property
    def display(self) -> str:
        """Where the data is, for messages (never a password)."""
        return str(self.path)

    def connect(self, *, lock_timeout_ms: int = BUSY_TIMEOUT_MS) -> sqlite_utils.Database:
        """A new connection with the pragmas (WAL is a property of the file, set too); a write
        waits up to ``lock_timeout_ms`` for another connection's lock."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        conn = sqlite3.connect(str(self.path), check_same_thread=False)
        conn.execute("PRAGMA journal_mode=WAL")
        for pragma in PRAGMAS:
            conn.execute(pragma)
        if lock_timeout_ms != BUSY_TIMEOUT_MS:
            conn.execute(f"PRAGMA busy_timeout={int(lock_timeout_ms)}")
        return sqlite_utils.Database(conn, execute_plugins=False)

    def thread_db(self) -> sqlite_utils.Database:
        """This thread's connection, made on first use."""
        db = getattr(self._local, "db", None)
        if db is None:
            db = self._local.db = self.connect()
        return db

    def migrate(self, *, directory: Path = MIGRATIONS_DIR) -> list[str]:
        """Apply the pending migrations in order; returns the names applied (none: up to date).
        :class:`SchemaTooNew` when the database has one this code lacks."""
        db = self.connect()
        try:
            migrations = migration_set(directory)
            check_known(applied_migrations(db), self.display, directory)
            pending = [m.name for m in migrations.pending(db)]
            migrations.apply(db)
            return pending
        finally:
            db.close()

    def close(self) -> None:
        """Nothing held (each thread's connection closes with the thread)."""


def _in_event_loop() -> bool:
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return False
    return True


class PostgresStorage(Storage):
    """A PostgreSQL database shared by consoles; ``path`` is its URL. ``thread_db`` handles
    share one connection pool (:data:`app.storage.postgres.POOL_MAX`), made on first use."""

    engine = "postgresql"

    def __init__(self, path: str):
        self.path = str(path)
        self._local = threading.local()
        self._pool = None
        self._pool_lock = threading.Lock()

    @property
    def display(self) -> str:
        return re.sub(r"://([^:@/]*):[^@/]*@", r"://\1:***@", self.path)

    def _open(self, lock_timeout_ms: int = BUSY_TIMEOUT_MS):
        try:
            return postgres.connect(self.path, lock_timeout_ms=lock_timeout_ms)
        except sqlite3.OperationalError as exc:
            raise StorageUnavailable(self.display, exc.__cause__ or exc) from None

    def connect(self, *, lock_timeout_ms: int = BUSY_TIMEOUT_MS,
                listen: bool = False) -> postgres.PgDatabase:
        """A connection of its own, opened again on the first statement after it broke (the
        server restarted; the statement that met the break failed); ``listen``: it receives
        the change notices (its data version costs no round trip)."""
        return postgres.PgDatabase(connection=self._open(lock_timeout_ms),
                                   reconnect=lambda: self._open(lock_timeout_ms),
                                   notices=change_notices.ChangeNotices() if listen else None)

    def thread_db(self) -> postgres.PgDatabase:
        """The event loop's thread: a connection of its own (it runs every request's short
        queries, one at a time) that receives the change notices; any other thread: statements
        on the shared pool."""
        db = getattr(self._local, "db", None)
        if db is None and _in_event_loop():
            db = self._local.db = self.connect(listen=True)
        if db is None:
            with self._pool_lock:
                if self._pool is None:
                    try:
                        self._pool = postgres.pool(self.path)
                    except Exception as exc:            # noqa: BLE001 - psycopg_pool's timeout
                        raise StorageUnavailable(self.display, exc) from None
            db = self._local.db = postgres.PgDatabase(connection_pool=self._pool)
        return db

    def migrate(self, *, directory: Path = MIGRATIONS_DIR) -> list[str]:
        db = self.connect()
        try:
            return pg_migrations.migrate(db, self.display, directory)
        finally:
            db.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None
