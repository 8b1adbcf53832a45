"""The numbered migrations on PostgreSQL: the same functions SQLite runs (:mod:`app.storage.
schema`), recorded in ``schema_migrations``; before them :data:`BOOTSTRAP` (what SQLite has
built in), after them the change notices' trigger on every table
(:mod:`app.storage.change_notices`)."""

from __future__ import annotations

from app.storage import change_notices
from app.storage.postgres import PgDatabase

BOOTSTRAP = (
    """CREATE OR REPLACE FUNCTION json_valid(value text) RETURNS boolean
       LANGUAGE plpgsql IMMUTABLE AS $$
       BEGIN PERFORM value::json; RETURN true; EXCEPTION WHEN others THEN RETURN false; END $$""",
    """CREATE OR REPLACE FUNCTION rehab_refuse() RETURNS trigger LANGUAGE plpgsql AS $$
       BEGIN RAISE EXCEPTION '%', TG_ARGV[0] USING ERRCODE = 'integrity_constraint_violation';
       END $$""",
    """DO $$ BEGIN
         CREATE COLLATION nocase (provider = icu, locale = 'und-u-ks-level2',
                                  deterministic = false);
       EXCEPTION WHEN duplicate_object THEN NULL; END $$""",
)

MIGRATIONS_TABLE = "schema_migrations"


def applied(db: PgDatabase) -> list[str]:
    if MIGRATIONS_TABLE not in db.table_names():
        return []
    return [r[0] for r in db.execute(f"SELECT name FROM {MIGRATIONS_TABLE} ORDER BY id")]


def migrate(db: PgDatabase, where: str, directory) -> list[str]:
    """Apply the pending numbered migrations (the functions SQLite runs), each in its own
    transaction under the write lock: consoles starting together migrate once. Returns the
    names applied."""
    from app.storage.schema import check_known, migration_functions
    with db.transaction(exclusive=True):
        for statement in BOOTSTRAP:
            db.execute(statement)
        db.execute(f"CREATE TABLE IF NOT EXISTS {MIGRATIONS_TABLE} (id INTEGER PRIMARY KEY, "
                   "name TEXT NOT NULL UNIQUE, applied_at TEXT NOT NULL)")
    done = []
    for name, fn in migration_functions(directory):
        with db.transaction(exclusive=True):
            names = applied(db)
            check_known(names, where, directory)
            if name in names:
                continue
            fn(db)
            db.execute(f"INSERT INTO {MIGRATIONS_TABLE} (name, applied_at) VALUES (?, "
                       "to_char(now() AT TIME ZONE 'UTC', 'YYYY-MM-DD HH24:MI:SS.US+00:00'))",
                       (name,))
            done.append(name)
    with db.transaction(exclusive=True):
        change_notices.install(db)             # every table, those a migration just added too
    return done
