"""What a route works with: its database connection, the audit helper, and a worker thread.

Routes are ``async``: database work runs on the event loop's own connection (short queries on a
local file), and CPU-heavy work (planning, IK, the error analysis, argon2) goes to a worker
thread through :func:`in_thread` so the loop keeps serving stops and reads meanwhile.
"""

from __future__ import annotations

import functools
from typing import Annotated, TypeVar
from collections.abc import Callable

import anyio.to_thread
import sqlite_utils
from fastapi import Depends, Request

from app.accounts.credentials import Actor
from app.storage.postgres import PgDatabase

T = TypeVar("T")


async def _db(request: Request) -> sqlite_utils.Database | PgDatabase:
    return request.app.state.storage.thread_db()


Db = Annotated[sqlite_utils.Database | PgDatabase, Depends(_db)]


async def in_thread(fn: Callable[..., T], *args, **kwargs) -> T:
    """Run ``fn`` in a worker thread (it must not use the route's connection)."""
    return await anyio.to_thread.run_sync(functools.partial(fn, *args, **kwargs))


def actor(request: Request, principal) -> Actor:
    """The authenticated caller of this request, as the audit log records it."""
    return Actor(kind=principal.kind, name=principal.name, role=principal.role,
                 method=request.method, path=request.url.path,
                 station=request.app.state.settings.station)


def audit(request: Request, db, principal, action: str, *, patient_id: int | None = None,
          before: object = None, after: object = None) -> int:
    """The request's one audit row (call inside the write's transaction)."""
    return actor(request, principal).record(db, action, patient_id=patient_id, before=before,
                                            after=after)
