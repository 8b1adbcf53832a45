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

from app.exceptions import ModelFileError
from app.resources import data_dir

MIGRATIONS_DIR = data_dir("migrations")
MIGRATION_SET = "rehab-console"
_NAME = re.compile(r"^\d{4}_[a-z0-9_]+\.py$")


@lru_cache(maxsize=4)
def migration_set(directory: Path = MIGRATIONS_DIR) -> Migrations:
    """Every migration of ``directory`` in order, as one set."""
    migrations = Migrations(MIGRATION_SET)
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
        migrations(name=path.stem)(module.migrate)
    return migrations
