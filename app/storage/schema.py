"""The migrations: numbered modules ``migrations/NNNN_name.py``, each with ``migrate(db)``.

They are loaded in file-name order into one ``sqlite_utils.Migrations`` set, which records what
it applied in ``_sqlite_migrations``; applying it again does nothing. Add a migration as the next
number (or the one you were given); never edit one that has shipped.
"""

from __future__ import annotations

import importlib.util
import re
from functools import lru_cache
from pathlib import Path

from sqlite_utils import Migrations

from app.exceptions import ConsoleError, ModelFileError
from app.resources import data_dir

MIGRATIONS_DIR = data_dir("migrations")
MIGRATION_SET = "rehab-console"
_NAME = re.compile(r"^\d{4}_[a-z0-9_]+\.py$")


class SchemaTooNew(ConsoleError):
    """The database was migrated by a newer console: this code does not know its schema."""

    def __init__(self, where: str, unknown: list[str]):
        self.unknown = unknown
        super().__init__(f"database {where}: its schema is newer than this console (applied "
                         f"migrations this code does not have: {', '.join(unknown)}); "
                         "run the newer console, or upgrade this one")


def check_known(applied: list[str], where: str, directory: Path = MIGRATIONS_DIR) -> None:
    """Raise :class:`SchemaTooNew` when ``applied`` names a migration ``directory`` lacks."""
    known = {name for name, _ in migration_functions(directory)}
    unknown = [name for name in applied if name not in known]
    if unknown:
        raise SchemaTooNew(where, unknown)


def applied_migrations(db) -> list[str]:
    """The names of the migrations applied to ``db``, in the order applied (either engine)."""
    if getattr(db, "dialect", None) == "postgresql":
        from app.storage.pg_migrations import applied
        return applied(db)
    return [m.name for m in migration_set().applied(db)]


@lru_cache(maxsize=4)
def migration_set(directory: Path = MIGRATIONS_DIR) -> Migrations:
    """Every migration of ``directory`` in order, as one set (SQLite's record of them)."""
    migrations = Migrations(MIGRATION_SET)
    for name, fn in migration_functions(directory):
        migrations(name=name)(fn)
    return migrations


@lru_cache(maxsize=4)
def migration_functions(directory: Path = MIGRATIONS_DIR) -> tuple[tuple[str, object], ...]:
    """(name, migrate function) of every migration of ``directory``, in order."""
    found = []
    paths = sorted(p for p in directory.glob("*.py") if _NAME.match(p.name))
    numbers = [int(p.name[:4]) for p in paths]
    # Unique and increasing; a gap is allowed because migrations are numbered per change and
    # merged from branches in any order (each applies once, by name, whatever came first).
    if len(set(numbers)) != len(numbers) or not numbers or numbers[0] != 1:
        raise ModelFileError(str(directory), "migrations",
                             f"numbered {numbers}; they must start at 0001, each number once")
    for path in paths:
        spec = importlib.util.spec_from_file_location(f"rehab_migration_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        if not callable(getattr(module, "migrate", None)):
            raise ModelFileError(str(path), "migrate", "each migration defines migrate(db)")
        found.append((path.stem, module.migrate))
    return tuple(found)
