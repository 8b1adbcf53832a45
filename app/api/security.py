"""Who is asking, and may they: principals, roles, scopes, session cookies and CSRF.

Users log in (``POST /api/v1/auth/login``) and get an HttpOnly, SameSite=Strict session cookie
that expires after ``session_idle_timeout_s`` without a request; every cookie-authenticated
POST, PUT, PATCH or DELETE must carry the session's CSRF token in ``X-CSRF-Token``. Systems send
``Authorization: Bearer TOKEN``; a token's scopes are ``read`` (default), ``write`` (implies
read) and ``fhir``. A user's role gives its scopes: viewer read and fhir; clinician also write;
admin also admin. Routes declare what they need with the ``Annotated`` aliases below.
Motion has its own rule: only a signed-in clinician or admin starts or resumes it
(:data:`MotionOperator`, never a token), and any authenticated caller may stop it.
"""

from __future__ import annotations

import hmac
import time
from dataclasses import dataclass, field
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from starlette.requests import HTTPConnection

from app.accounts.passwords import new_secret, secret_hash
from app.api.responses import request_data_version
from app.storage import users as user_store

COOKIE_NAME = "rehab_session"
CSRF_HEADER = "X-CSRF-Token"
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
ROLE_SCOPES = {"viewer": frozenset({"read", "fhir"}),
               "clinician": frozenset({"read", "write", "fhir"}),
               "admin": frozenset({"read", "write", "fhir", "admin"})}
_TOUCH_EVERY_S = 60.0

# For the OpenAPI document (``app.api.app`` puts them on every operation but log-in); the
# values are read from the request in :func:`authenticate`, which keeps the hot path to one
# dependency instead of four.
SECURITY_SCHEMES = {
    "bearer": {"type": "http", "scheme": "bearer",
               "description": "An API token (`rehab tokens add`); scopes read, write, fhir."},
    "session": {"type": "apiKey", "in": "cookie", "name": COOKIE_NAME,
                "description": "The session cookie set by POST /api/v1/auth/login."},
    "csrf": {"type": "apiKey", "in": "header", "name": CSRF_HEADER,
             "description": "The csrf_token from log-in; needed with the session cookie on "
                            "POST, PUT, PATCH and DELETE."},
}

# Starting and resuming motion: the cookie session alone (a route's ``openapi_extra``).
MOTION_SECURITY = {"security": [{"session": [], "csrf": []}]}


def security_requirement(method: str) -> list[dict]:
    """Bearer, or the cookie (with the CSRF header on unsafe methods)."""
    cookie = {"session": [], "csrf": []} if method.upper() in UNSAFE_METHODS else {"session": []}
    return [{"bearer": []}, cookie]


@dataclass(frozen=True)
class Principal:
    """An authenticated caller: kind 'user' or 'token', its name, the user's role (None for a
    token), its scopes and ids."""

    kind: str
    name: str
    role: str | None
    scopes: frozenset[str]
    user_id: int | None = None
    token_id: int | None = None
    web_session_id: int | None = field(default=None, repr=False)

    @property
    def label(self) -> str:
        """What the records say created something: ``user:alice``, ``token:ehr``."""
        return f"{self.kind}:{self.name}"


def token_scopes(stored: list[str]) -> frozenset[str]:
    scopes = set(stored)
    if "write" in scopes:
        scopes.add("read")
    return frozenset(scopes)


def _unauthorised(message: str) -> HTTPException:
    return HTTPException(401, message, headers={"WWW-Authenticate": "Bearer"})


async def authenticate(request: Request) -> Principal:
    """The caller, from a bearer token or else the session cookie; 401 without either, 403 for
    a cookie-authenticated unsafe request without the session's CSRF token."""
    principal, csrf_token = _resolve(request)
    csrf = request.headers.get(CSRF_HEADER)
    if principal is None:
        raise _unauthorised("log in (POST /api/v1/auth/login) or send Authorization: Bearer "
                            "TOKEN")
    if csrf_token is not None and request.method in UNSAFE_METHODS and not (
            csrf and hmac.compare_digest(csrf.encode(), csrf_token.encode())):
        raise HTTPException(403, f"a cookie-authenticated {request.method} needs the "
                                 f"session's CSRF token in the {CSRF_HEADER} header")
    return principal


def authenticate_connection(connection: HTTPConnection) -> Principal | None:
    """The caller of a request or a WebSocket (bearer token, else an unexpired session
    cookie), or None. No CSRF check: use it only where nothing is written (a WebSocket)."""
    return _resolve(connection)[0]


def _active_token(connection: HTTPConnection, db, token_hash: str) -> dict | None:
    """The unrevoked token with that hash. On PostgreSQL from a cache keyed by the data version
    that the request reads once for its other cached reads too: the event loop's change notices
    (no round trip), so a revocation at this console counts at once (its route also empties the
    cache) and one at another station or process as soon as its notice arrives
    (:mod:`app.storage.change_notices`). On SQLite a lookup: there the data version ignores
    this process's own commits."""
    if connection.app.state.storage.engine != "postgresql":
        return user_store.active_token(db, token_hash)
    cache, version = connection.app.state.tokens, request_data_version(connection, db)
    token = cache.get(db, (token_hash,), version=version)
    if token is None:
        token = user_store.active_token(db, token_hash)
        if token is not None:
            cache.put(db, (token_hash,), token, version=version)
    return token


def _resolve(connection: HTTPConnection) -> tuple[Principal | None, str | None]:
    """(principal, the session's CSRF token when authenticated by cookie)."""
    db = connection.app.state.storage.thread_db()
    scheme, _, credentials = connection.headers.get("authorization", "").partition(" ")
    if scheme.lower() == "bearer" and credentials.strip():
        token = _active_token(connection, db, secret_hash(credentials.strip()))
        if token is None:
            raise _unauthorised("the bearer token is unknown or revoked")
        return Principal("token", token["name"], None, token_scopes(token["scopes"]),
                         token_id=token["id"]), None
    cookie = connection.cookies.get(COOKIE_NAME)
    session = user_store.web_session(db, secret_hash(cookie)) if cookie else None
    if session is None:
        return None, None
    return _session_principal(connection, db, session), session["csrf_token"]


def _session_principal(connection: HTTPConnection, db, session: dict) -> Principal:
    timeout_s = connection.app.state.settings.session_idle_timeout_s
    now = time.time()
    idle = now - session["last_seen_unix"]
    if idle > timeout_s:
        user_store.end_web_session(db, session["id"])
        raise _unauthorised(f"the session expired after {timeout_s:g} s without a request; "
                            "log in again")
    if idle > min(_TOUCH_EVERY_S, timeout_s / 10):
        user_store.touch_web_session(db, session["id"], now)
    return Principal("user", session["username"], session["role"], ROLE_SCOPES[session["role"]],
                     user_id=session["user_id"], web_session_id=session["id"])


def start_web_session(db, user: dict) -> tuple[str, str]:
    """A new session for ``user``: (cookie value, CSRF token). Only the cookie's hash is kept."""
    cookie, csrf = new_secret(), new_secret()
    user_store.create_web_session(db, cookie_hash=secret_hash(cookie), user_id=user["id"],
                                  csrf_token=csrf, now_unix=time.time())
    return cookie, csrf


def _requires(scope: str, who: str):
    async def dependency(principal: Annotated[Principal, Depends(authenticate)]) -> Principal:
        if scope not in principal.scopes:
            have = principal.role if principal.kind == "user" else \
                "scopes " + ", ".join(sorted(principal.scopes))
            raise HTTPException(403, f"this needs {who}; {principal.label} has {have}")
        return principal
    dependency.__name__ = f"requires_{scope}"
    return dependency


async def _requires_clinician_at_console(
        principal: Annotated[Principal, Depends(authenticate)]) -> Principal:
    """Only a person signed in at the console moves the arm: a clinician or admin with a cookie
    session (whose writes carry the CSRF token). A bearer token is a system with nobody at the
    robot, so no scope lets it start or resume motion."""
    if principal.kind != "user" or "write" not in principal.scopes:
        have = f"the {principal.role} role" if principal.kind == "user" else \
            "a bearer token (no token may move the arm, whatever its scopes)"
        raise HTTPException(403, "starting or resuming motion needs a clinician or admin signed "
                                 f"in at the console (cookie session with its CSRF token); "
                                 f"{principal.label} has {have}")
    return principal


Authenticated = Annotated[Principal, Depends(authenticate)]
MotionOperator = Annotated[Principal, Depends(_requires_clinician_at_console)]
Reader = Annotated[Principal, Depends(_requires("read", "read access (any user, or a token "
                                                        "with scope read or write)"))]
ClinicianWriter = Annotated[Principal, Depends(_requires(
    "write", "the clinician or admin role, or a token with scope write"))]
Admin = Annotated[Principal, Depends(_requires("admin", "the admin role"))]
FhirReader = Annotated[Principal, Depends(_requires("fhir", "FHIR access (any user, or a token "
                                                            "with scope fhir)"))]


class RequireCredentials:
    """ASGI middleware: a request to the API without any credentials is answered 401 before its
    body is read, so an anonymous caller learns nothing else (not even that its body is bad).
    Only the presence is checked here; :func:`authenticate` checks the credentials."""

    PROTECTED = ("/api/", "/fhir", "/openapi.json", "/docs")
    # The FHIR discovery documents are public (CONTRACT.md); the SMART token endpoint
    # authenticates the client by the signed assertion in its body, not by a header.
    OPEN = ("/api/v1/auth/login", "/fhir/metadata", "/fhir/.well-known/smart-configuration",
            "/fhir/token")

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] == "http" and scope["path"].startswith(self.PROTECTED) \
                and scope["path"] not in self.OPEN and not _has_credentials(scope["headers"]):
            body, content_type = _NO_CREDENTIALS_FHIR if scope["path"].startswith("/fhir") \
                else _NO_CREDENTIALS
            await send({"type": "http.response.start", "status": 401, "headers": [
                (b"content-type", content_type), (b"www-authenticate", b"Bearer"),
                (b"content-length", str(len(body)).encode())]})
            await send({"type": "http.response.body", "body": body})
            return
        await self.app(scope, receive, send)


_NO_CREDENTIALS = (b'{"detail":"log in (POST /api/v1/auth/login) or send Authorization: '
                   b'Bearer TOKEN"}', b"application/json")
# FHIR clients get every error as an OperationOutcome, this one too.
_NO_CREDENTIALS_FHIR = (
    b'{"resourceType":"OperationOutcome","issue":[{"severity":"error","code":"login",'
    b'"diagnostics":"send Authorization: Bearer TOKEN: a SMART access token (POST /fhir/token)'
    b' or a console token with scope fhir"}]}', b"application/fhir+json")


def _has_credentials(headers) -> bool:
    cookie_name = COOKIE_NAME.encode() + b"="
    for name, value in headers:
        if name == b"authorization" and value[:7].lower() == b"bearer " and value[7:].strip():
            return True
        if name == b"cookie":
            for part in value.split(b";"):
                part = part.strip()
                if part.startswith(cookie_name) and len(part) > len(cookie_name):
                    return True
    return False
