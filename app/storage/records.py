"""Rows as dicts: JSON columns decoded on the way out, encoded on the way in."""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Iterable

import sqlite_utils


def encode_json(value: object) -> str | None:
    """Strict JSON text (no NaN or infinity); a str is taken as JSON text already, checked."""
    if value is None:
        return None
    if isinstance(value, str):
        json.loads(value)
        return value
    return json.dumps(value, allow_nan=False, separators=(",", ":"))


def finite_or_none(value: object) -> float | None:
    """A finite float, or None for None/NaN/inf (strict JSON cannot carry those)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def fetch_all(db: sqlite_utils.Database, sql: str, params: Iterable = (),
              json_columns: tuple[str, ...] = ()) -> list[dict]:
    cursor = db.execute(sql, tuple(params))
    names = [c[0] for c in cursor.description]
    rows = [dict(zip(names, row)) for row in cursor.fetchall()]
    if json_columns:
        for row in rows:
            for column in json_columns:
                if row.get(column) is not None:
                    row[column] = json.loads(row[column])
    return rows


def fetch_one(db: sqlite_utils.Database, sql: str, params: Iterable = (),
              json_columns: tuple[str, ...] = ()) -> dict | None:
    rows = fetch_all(db, sql, params, json_columns)
    return rows[0] if rows else None


def insert(db: sqlite_utils.Database, table: str, row: dict) -> int:
    """INSERT one row (values already encoded); returns its rowid."""
    columns = ", ".join(row)
    marks = ", ".join("?" for _ in row)
    cursor = db.execute(f"INSERT INTO {table} ({columns}) VALUES ({marks})", tuple(row.values()))
    return cursor.lastrowid


def update(db: sqlite_utils.Database, table: str, key: int, fields: dict) -> None:
    """UPDATE the row ``id = key`` with ``fields`` (column names come from code, never users)."""
    if not fields:
        return
    assignments = ", ".join(f"{name} = ?" for name in fields)
    db.execute(f"UPDATE {table} SET {assignments} WHERE id = ?", (*fields.values(), key))


def is_unique_violation(error: sqlite3.IntegrityError, column: str) -> bool:
    return "UNIQUE" in str(error) and column in str(error)


def update_by(db: sqlite_utils.Database, table: str, key_column: str, key: object,
              fields: dict) -> None:
    """UPDATE the row ``key_column = key`` (a table whose key is not ``id``, or not an int)."""
    if not fields:
        return
    assignments = ", ".join(f"{name} = ?" for name in fields)
    db.execute(f"UPDATE {table} SET {assignments} WHERE {key_column} = ?",
               (*fields.values(), key))
