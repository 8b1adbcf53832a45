"""Pre-serialised JSON: routes on hot paths answer bytes, skipping response-model validation.

The route still declares its ``response_model`` (for the OpenAPI document); what it returns
is built from stored rows of the same shape, which the end-to-end tests check against it.
"""

from __future__ import annotations

import json

from fastapi.responses import Response

from app.storage import data_version


class JsonBytes(Response):
    media_type = "application/json"


def json_response(content: object, status_code: int = 200) -> JsonBytes:
    """Strict, compact JSON (no NaN: a non-finite number is a bug upstream and fails here)."""
    return JsonBytes(json.dumps(content, ensure_ascii=False, allow_nan=False,
                                separators=(",", ":")).encode("utf-8"), status_code=status_code)


class ResponseCache:
    """Serialised responses of one read, valid while the data under it is unchanged.

    An entry is keyed by the request's parameters, this process's write counter (bumped by
    :meth:`invalidate` in every route that writes the data) and the connection's
    data version (:func:`app.storage.data_version`: SQLite's ``PRAGMA data_version``; on
    PostgreSQL the change notices the event loop's connection has received), which changes
    whenever another connection (any thread, process or console) commits: on SQLite at once,
    on PostgreSQL when that commit's notice arrives (:mod:`app.storage.change_notices`). Use
    it from one connection (the event loop's); entries of another connection are never served.
    """

    def __init__(self, max_entries: int = 256):
        self.max_entries = max_entries
        self._version = 0
        self._entries: dict[tuple, bytes] = {}

    def invalidate(self) -> None:
        self._version += 1
        self._entries.clear()

    def _key(self, db, params: tuple, version) -> tuple:
        return (id(db.conn), self._version, data_version(db) if version is None else version,
                params)

    def get(self, db, params: tuple, *, version=None):
        """The entry, if the data is unchanged; ``version``: the request's data version
        (:func:`request_data_version`), else read now."""
        return self._entries.get(self._key(db, params, version))

    def put(self, db, params: tuple, body, *, version=None) -> None:
        if len(self._entries) >= self.max_entries:
            self._entries.clear()
        self._entries[self._key(db, params, version)] = body


def request_data_version(connection, db):
    """The database's data version as this request first read it (read once per request, so
    the request's cached reads agree with each other)."""
    state = connection.state
    if getattr(state, "data_version", None) is None:
        state.data_version = data_version(db)
    return state.data_version
