"""SMART backend-services clients, the access tokens issued to them, and the assertion ids
(``jti``) already used. Only hashes of access tokens are stored."""

from __future__ import annotations

import json
import re
import sqlite3

from app.exceptions import InvalidInput
from app.storage.database import NotFound, utc_now
from app.storage.records import fetch_all, fetch_one, insert, is_unique_violation

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._@-]{0,63}$"
_COLUMNS = "id, client_id, name, jwks_url, jwks, scopes, created_by, created_at, revoked_at"


def _client(row: dict | None) -> dict | None:
    if row is not None:
        row["scopes"] = json.loads(row["scopes"])
        row["jwks"] = json.loads(row["jwks"]) if row["jwks"] is not None else None
    return row


def create_client(db, *, client_id: str, name: str, scopes: list[str], created_by: str,
                  jwks: dict | None = None, jwks_url: str | None = None) -> dict:
    """A client with either its public keys (a JWK Set) or the URL it publishes them at."""
    if not isinstance(name, str) or not re.match(NAME_PATTERN, name):
        raise InvalidInput("name", name, "1 to 64 letters, digits, '.', '_', '@' or '-', "
                                         "starting with a letter or digit")
    if (jwks is None) == (jwks_url is None):
        raise InvalidInput("keys", "both" if jwks else "neither",
                           "exactly one of a public key (JWK Set) or a JWKS URL")
    try:
        insert(db, "fhir_clients", {
            "client_id": client_id, "name": name, "jwks_url": jwks_url,
            "jwks": json.dumps(jwks) if jwks is not None else None,
            "scopes": json.dumps(sorted(set(scopes))), "created_by": created_by,
            "created_at": utc_now()})
    except sqlite3.IntegrityError as exc:
        if is_unique_violation(exc, "name"):
            raise InvalidInput("name", name, "a name no other FHIR client has") from None
        raise
    return get_client(db, client_id)


def get_client(db, client_id: str) -> dict | None:
    return _client(fetch_one(db, f"SELECT {_COLUMNS} FROM fhir_clients WHERE client_id = ?",
                             (client_id,)))


def list_clients(db) -> list[dict]:
    return [_client(r) for r in fetch_all(db, f"SELECT {_COLUMNS} FROM fhir_clients "
                                              "ORDER BY id")]


def revoke_client(db, client_id: str) -> dict:
    """Revoke a client and end its access tokens (idempotent)."""
    if get_client(db, client_id) is None:
        raise NotFound("FHIR client", client_id)
    db.execute("UPDATE fhir_clients SET revoked_at = ? WHERE client_id = ? AND revoked_at IS "
               "NULL", (utc_now(), client_id))
    db.execute("DELETE FROM fhir_access_tokens WHERE client_id = ?", (client_id,))
    return get_client(db, client_id)


def use_jti(db, *, client_id: str, jti: str, expires_unix: float, now_unix: float) -> bool:
    """Record an assertion id; False when this client used it before (a replay). Ids of
    assertions that have expired are forgotten: an expired assertion is refused anyway."""
    db.execute("DELETE FROM fhir_assertion_jtis WHERE expires_unix < ?", (now_unix,))
    try:
        insert(db, "fhir_assertion_jtis", {"client_id": client_id, "jti": jti,
                                           "expires_unix": expires_unix})
    except sqlite3.IntegrityError:
        return False
    return True


def add_access_token(db, *, token_hash: str, client_id: str, scopes: list[str],
                     issued_unix: float, expires_unix: float) -> None:
    db.execute("DELETE FROM fhir_access_tokens WHERE expires_unix < ?", (issued_unix,))
    insert(db, "fhir_access_tokens", {"token_hash": token_hash, "client_id": client_id,
                                      "scopes": json.dumps(scopes), "issued_unix": issued_unix,
                                      "expires_unix": expires_unix})


def access_token(db, token_hash: str) -> dict | None:
    """The access token with that hash, its client's name, and whether the client is revoked."""
    row = fetch_one(db, "SELECT t.id, t.client_id, t.scopes, t.expires_unix, c.name, "
                        "c.revoked_at FROM fhir_access_tokens t JOIN fhir_clients c "
                        "ON c.client_id = t.client_id WHERE t.token_hash = ?", (token_hash,))
    if row is not None:
        row["scopes"] = json.loads(row["scopes"])
    return row
