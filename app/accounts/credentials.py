"""Creating users and issuing API tokens: the one place either happens, each with its audit row
in the same transaction. The REST routes, the command line and the benchmarks call it."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, TypeAlias

import sqlite_utils

from app.accounts.passwords import hash_password, new_bearer_token, secret_hash
from app.storage import users as user_store
from app.storage import write_transaction
from app.storage.audit import record_audit
from app.storage.postgres import PgDatabase

# A connection of either engine (:class:`app.storage.Storage` or its PostgreSQL twin).
Connection: TypeAlias = sqlite_utils.Database | PgDatabase
# A stored row as the storage layer returns it (JSON-ready values by column name).
Row: TypeAlias = dict[str, Any]


@dataclass(frozen=True)
class Actor:
    """Who makes a change and through what, as its audit row records it.

    ``kind``, ``name``, ``role``: the principal (``user``/``token`` with the caller's name and
    role, ``cli``/``console`` on the command line, ``bench`` for the benchmarks); ``method`` and
    ``path``: the HTTP method and route, or ``CLI`` and the command; ``station``: the console's
    station (None where the change is not made by a running console)."""

    kind: str
    name: str
    role: str | None
    method: str
    path: str
    station: str | None = None

    @property
    def label(self) -> str:
        """What a record's ``created_by`` says: ``user:alice``, ``cli:console``."""
        return f"{self.kind}:{self.name}"

    def record(self, db: Connection, action: str, *, patient_id: int | None = None, before: object = None,
               after: object = None) -> int:
        """The change's audit row (call inside the change's transaction)."""
        return record_audit(db, principal=self, action=action, method=self.method,
                            path=self.path, patient_id=patient_id, before=before, after=after,
                            station=self.station)


def command_line(command: str) -> Actor:
    """The actor of a change made by ``rehab <command>``."""
    return Actor(kind="cli", name="console", role=None, method="CLI", path=f"rehab {command}")


def create_user(db: Connection, *, username: str, password: str, role: str, actor: Actor) -> Row:
    """A new enabled user and its ``user.create`` audit row; returns the stored user (no hash).
    :class:`~app.exceptions.InvalidInput` naming ``password``, ``username`` or ``role``.
    Hashing (argon2id, the slow part) runs before the write lock is taken."""
    password_hash = hash_password(password)
    # write_transaction takes either engine; its annotation names SQLite's alone until
    # app.storage is annotated
    with write_transaction(db):  # type: ignore[arg-type]
        user = user_store.create_user(db, username=username, password_hash=password_hash,
                                      role=role)
        actor.record(db, "user.create", after=user)
    return user


def issue_token(db: Connection, *, name: str, scopes: Iterable[str], actor: Actor) -> Row:
    """A new API token and its ``token.create`` audit row; returns the stored token with its
    secret under ``token``: the only time it is shown (only its hash is kept)."""
    secret = new_bearer_token()
    with write_transaction(db):  # type: ignore[arg-type]  # either engine, as above
        token = user_store.create_token(db, name=name, token_hash=secret_hash(secret),
                                        scopes=list(scopes), created_by=actor.label)
        actor.record(db, "token.create", after=token)
    return {**token, "token": secret}
