"""``rehab db migrate``, ``rehab db check`` and ``rehab db copy``: the database's operations."""

from __future__ import annotations

import argparse

from app.cli.command import Result, add_command
from app.exceptions import ConsoleError, InvalidInput


class SchemaNotCurrent(ConsoleError):
    """``rehab db check``: migrations are pending."""


def register(commands) -> None:
    from app.cli.server import _add_db, _station
    db = commands.add_parser("db", help="the database: migrate, check, copy",
                             description="the database: migrate, check, copy")
    sub = db.add_subparsers(dest="db_command", required=True, metavar="COMMAND")
    migrate = add_command(sub, "migrate", help="apply the pending numbered migrations",
                          run=_migrate)
    _add_db(migrate)
    check = add_command(sub, "check", help="connect and compare the schema with this console's "
                        "migrations (exit 2 when unreachable, behind or newer)", run=_check)
    _add_db(check)
    copy = add_command(sub, "copy", help="copy a console's history (e.g. its SQLite file) into "
                       "another database (e.g. the shared PostgreSQL), ids remapped", run=_copy)
    copy.add_argument("--from", dest="source", required=True, type=_target, metavar="DB",
                      help="the database copied from: a SQLite file or a PostgreSQL URL")
    copy.add_argument("--to", dest="target", required=True, type=_target, metavar="DB",
                      help="the database copied into (migrated first)")
    copy.add_argument("--station", type=_station, default=None, metavar="NAME",
                      help="the station of sessions and audit rows recorded before stations "
                      "(default $REHAB_STATION, else the host name)")


def _target(value: str):
    from app.api.settings import db_target
    return db_target(value)


def _storage(target):
    from app.api.settings import default_db_path
    from app.storage import Storage
    return Storage(target or default_db_path())


def _migrate(args: argparse.Namespace) -> Result:
    storage = _storage(args.db)
    applied = storage.migrate()
    text = (f"{storage.display}: applied {', '.join(applied)}" if applied
            else f"{storage.display}: up to date")
    return Result(text, {"database": storage.display, "engine": storage.engine,
                         "applied": applied})


def _check(args: argparse.Namespace) -> Result:
    from app.storage.schema import applied_migrations, check_known, migration_functions
    storage = _storage(args.db)
    db = storage.connect()
    try:
        applied = applied_migrations(db)
        check_known(applied, storage.display)
        tables = db.table_names()
        counts = {t: db.execute(f"SELECT count(*) FROM {t}").fetchone()[0]
                  for t in ("patients", "sessions", "sample_blocks", "audit_log") if t in tables}
    finally:
        db.close()
    pending = [name for name, _ in migration_functions() if name not in applied]
    if pending:
        raise SchemaNotCurrent(f"database {storage.display}: {len(pending)} migrations pending "
                               f"({', '.join(pending)}): run rehab db migrate")
    return Result(f"{storage.display} ({storage.engine}): schema current ({applied[-1]}); "
                  + ", ".join(f"{t} {n}" for t, n in counts.items()),
                  {"database": storage.display, "engine": storage.engine, "applied": applied,
                   "pending": pending, "rows": counts, "ok": True})


def _copy(args: argparse.Namespace) -> Result:
    from app.api.settings import default_station
    from app.storage import Storage
    from app.storage.copy import copy_database
    source, target = Storage(args.source), Storage(args.target)
    if str(source.path) == str(target.path):
        raise InvalidInput("--to", target.display, "a database other than --from")
    source.migrate()
    target.migrate()
    src, dst = source.connect(), target.connect()
    try:
        result = copy_database(src, dst, station=args.station or default_station(),
                               source_name=source.display)
    finally:
        src.close()
        dst.close()
    rows = ", ".join(f"{t} {n}" for t, n in result.copied.items() if n)
    return Result(f"copied {source.display} into {target.display}: {rows}",
                  {"from": source.display, "to": target.display, **result.summary()})
