"""Storage: one SQLite file through sqlite-utils (or a shared PostgreSQL database), numbered
migrations, rows as dicts.

``Storage(path)`` migrates and connects; the modules hold the functions per table group:
:mod:`users` (users, API tokens, web sessions), :mod:`patients` (patients, ROM versions),
:mod:`prescriptions`, :mod:`sessions` (sessions, safety events), :mod:`samples` (binary
sample blocks) and :mod:`audit`.
"""

from app.storage.database import (NotFound, PostgresStorage, Storage, StorageUnavailable,
                                  data_version, iso_utc, utc_now, write_transaction)

__all__ = ["NotFound", "PostgresStorage", "Storage", "StorageUnavailable", "data_version",
           "iso_utc", "utc_now", "write_transaction"]
