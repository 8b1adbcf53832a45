"""The console's data files (TOML under ``models/``): reading one, and typed reads of its fields.

Every model, twin, drive-site and exercise file is read through :func:`read_toml` and checked
field by field through :class:`Fields`; every error is a :class:`ModelFileError` (or the
subclass the reader names) that says the file, the field (``joints[2].min_deg``), what it got
and what would be valid. One reader, so a field is refused the same way whatever file it is in.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NoReturn

from app.exceptions import ModelFileError


def read_toml(path: Path, error: type[ModelFileError] = ModelFileError) -> dict[str, Any]:
    """A data file's top table; ``error`` (naming the file) when it is not valid UTF-8 TOML."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(str(path), "(file)", f"not valid TOML: {exc}") from None


def read_fields(path: Path, error: type[ModelFileError], missing: str,
                known: Iterable[str]) -> Fields:
    """The top table of the data file at ``path``, its fields among ``known``; ``error`` with
    ``missing`` (what to do) when there is no such file."""
    if not path.is_file():
        raise error(str(path), "(file)", missing)
    field = Fields(str(path), read_toml(path, error), error=error)
    field.known(known)
    return field


class Fields:
    """Typed reads of one table of a data file. ``where``: the table's place in the file
    (``""`` at the top, ``joints[2]`` in an array of tables); ``error``: the exception raised."""

    def __init__(self, source: str, table: object, where: str = "",
                 error: type[ModelFileError] = ModelFileError):
        self.source, self.where, self.error = source, where, error
        if not isinstance(table, dict):
            self.fail(None, "must be a table")
        self.data: dict[str, Any] = table

    def name(self, key: str | None) -> str:
        """The field's full name in the file."""
        if key is None:
            return self.where or "(file)"
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str | None, message: str) -> NoReturn:
        raise self.error(self.source, self.name(key), message)

    def known(self, names: Iterable[str]) -> None:
        """Refuse a field not among ``names`` (a misspelt one would silently keep its default)."""
        names = tuple(names)
        for key in self.data:
            if key not in names:
                self.fail(key, f"unknown field; known: {', '.join(names)}")

    def has(self, key: str) -> bool:
        return key in self.data

    def value(self, key: str, kind: type | tuple[type, ...] | None = None) -> Any:
        """The field's value (of ``kind`` if given; a TOML boolean is never a number)."""
        if key not in self.data:
            self.fail(key, "missing")
        value = self.data[key]
        if kind is not None and (isinstance(value, bool) and kind is not bool
                                 or not isinstance(value, kind)):
            names = kind if isinstance(kind, tuple) else (kind,)
            self.fail(key, f"got {value!r}; must be of type {' or '.join(k.__name__ for k in names)}")
        return value

    def text(self, key: str) -> str:
        value = self.value(key)
        if not isinstance(value, str) or not value:
            self.fail(key, f"got {value!r}; must be a non-empty string")
        return value

    def table(self, key: str) -> Fields:
        """A sub-table, read the same way."""
        return Fields(self.source, self.value(key), self.name(key), self.error)

    def rows(self, key: str) -> list[Fields]:
        """An array of tables (``[[key]]``), each read the same way."""
        return [Fields(self.source, row, f"{self.name(key)}[{i}]", self.error)
                for i, row in enumerate(self.value(key, list))]

    def number(self, key: str, lo: float = -math.inf, hi: float = math.inf, *,
               above: float | None = None) -> float:
        """A finite number in ``lo..hi`` (``above``: strictly greater than it)."""
        value = self.value(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"got {value!r}; must be a number")
        if not math.isfinite(value):
            self.fail(key, f"got {value}; must be finite")
        if above is not None and not value > above:
            self.fail(key, f"got {value!r}; must be > {above:g}")
        if not lo <= value <= hi:
            bound = (f"in {lo:g}..{hi:g}" if math.isfinite(lo) and math.isfinite(hi)
                     else f">= {lo:g}" if math.isfinite(lo) else f"<= {hi:g}")
            self.fail(key, f"got {value!r}; must be {bound}")
        return float(value)

    def integer(self, key: str, lo: int, hi: int) -> int:
        value = self.value(key)
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            self.fail(key, f"got {value!r}; must be an integer in {lo}..{hi}")
        return value
