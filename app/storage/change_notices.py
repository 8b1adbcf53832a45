"""PostgreSQL change notices: the data version of the event loop's connection, read without a
round trip to the server.

Every table has a statement-level trigger, :data:`TRIGGER` (installed by :func:`install` after
the migrations, so a table a later migration adds gets one too), that NOTIFYs :data:`CHANNEL`.
PostgreSQL delivers a notification to every listening session when the writing transaction
commits (one per transaction, whatever and however much it wrote), and to the writing session
itself before its COMMIT returns. The event loop's connection LISTENs (:class:`ChangeNotices`);
its data version is ``(listening generation, notices received)``: reading it is libpq's
non-blocking read of what the server has already sent (2-8 µs, where the snapshot that
proved the response cache current was one round trip, 0.3-4 ms on a loaded machine).

So a commit on this connection (a route's write: a token revoked, a patient registered)
changes the version at once; a commit anywhere else (this console's worker threads and
recorder, another station) changes it as soon as its notice reaches this connection: the
server's delivery (measured in the README). It fails closed: without the trigger on every
table, or once the connection broke (the server's FATAL between statements, an error reading,
or the round trip that proves the link every :data:`PROOF_EVERY_S` while requests come), there
is no version here and :func:`app.storage.data_version` reads the snapshot, one round trip, as
before; a new connection is a new generation, so nothing cached before a break is served after
it.
"""

from __future__ import annotations

import itertools
import logging
import time

import psycopg

log = logging.getLogger(__name__)

CHANNEL = "rehab_changes"
TRIGGER = "rehab_changed"
FUNCTION = (f"""CREATE OR REPLACE FUNCTION rehab_notify_change() RETURNS trigger
                LANGUAGE plpgsql AS $$
                BEGIN PERFORM pg_notify('{CHANNEL}', ''); RETURN NULL; END $$""")
_TABLES = ("SELECT c.relname FROM pg_class c JOIN pg_namespace n ON n.oid = c.relnamespace "
           "WHERE c.relkind IN ('r', 'p') AND n.nspname = current_schema()")
_WITHOUT_TRIGGER = _TABLES + (" AND NOT EXISTS (SELECT 1 FROM pg_trigger t WHERE t.tgrelid ="
                              f" c.oid AND t.tgname = '{TRIGGER}' AND t.tgenabled <> 'D')"
                              " ORDER BY 1")
# A connection can break without telling (a cable pulled): at most this long after the last
# proof, a round trip proves it still up, so a silent break is seen within it.
PROOF_EVERY_S = 1.0
_generations = itertools.count(1)


def install(db) -> None:
    """The notifying function and the trigger on every table of the schema (idempotent)."""
    db.execute(FUNCTION)
    for (table,) in db.execute(_TABLES).fetchall():
        db.execute(f"CREATE OR REPLACE TRIGGER {TRIGGER} AFTER INSERT OR UPDATE OR DELETE OR "
                   f"TRUNCATE ON {table} FOR EACH STATEMENT EXECUTE FUNCTION "
                   "rehab_notify_change()")


def tables_without_notices(conn: psycopg.Connection) -> list[str]:
    """The tables whose changes would not be noticed (none on a migrated database)."""
    return [row[0] for row in conn.execute(_WITHOUT_TRIGGER).fetchall()]


class ChangeNotices:
    """The notices one connection (the latest it was attached to) has received."""

    def __init__(self, *, proof_every_s: float = PROOF_EVERY_S):
        self._conn: psycopg.Connection | None = None
        self._generation = 0
        self._received = 0
        self._proof_every_s = proof_every_s
        self._proved_at = 0.0

    def _count(self, _notify) -> None:
        self._received += 1

    def _server_said(self, diagnostic) -> None:
        """A FATAL that arrives between statements: the server is ending this connection."""
        if diagnostic.severity_nonlocalized in ("FATAL", "PANIC"):
            self._conn = None

    def attach(self, conn: psycopg.Connection) -> None:
        """LISTEN on ``conn`` (a new connection: a new generation). Not when a table lacks the
        trigger: then :meth:`version` is None and the caller reads the snapshot."""
        self._conn = None
        missing = tables_without_notices(conn)
        if missing:
            log.warning("tables %s have no %s trigger (run rehab db migrate): the response "
                        "cache checks the database on every request", ", ".join(missing),
                        TRIGGER)
            return
        conn.add_notify_handler(self._count)       # notices read while a statement runs
        conn.add_notice_handler(self._server_said)
        conn.execute(f"LISTEN {CHANNEL}")
        self._generation, self._received = next(_generations), 0
        self._proved_at = time.monotonic()
        self._conn = conn

    def version(self, conn: psycopg.Connection) -> tuple[int, int] | None:
        """(generation, notices received so far) of ``conn``, after reading what the server has
        sent; None when ``conn`` is not listening or is broken."""
        if conn is not self._conn or conn.broken or conn.closed:
            return None
        pgconn = conn.pgconn
        try:
            pgconn.consume_input()
            while pgconn.notifies() is not None:      # (a FATAL goes to _server_said)
                self._received += 1
            now = time.monotonic()
            if now - self._proved_at > self._proof_every_s:
                conn.execute("SELECT 1")              # the link is up: the notices flow
                self._proved_at = now
        except psycopg.Error:
            self._conn = None                         # the next statement reconnects
        if self._conn is None:
            return None
        return self._generation, self._received
