"""What every ``/fhir`` route shares: the FHIR JSON response, the route class that turns every
failure into an OperationOutcome, and who the caller is and what it may read.

Callers: a SMART backend-services client with an access token from ``POST /fhir/token``
(``smart_...``; its scopes are SMART ``system/`` scopes), a console bearer token with scope
``fhir``, or a signed-in user; the last two read like ``system/*.rs``. A SMART access token
opens ``/fhir`` only: the console API does not know it.
"""

from __future__ import annotations

import json
import logging
import time
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response
from fastapi.routing import APIRoute

from app.accounts.passwords import secret_hash
from app.api.security import Principal, authenticate
from app.exceptions import ConsoleError
from app.fhir.outcome import FhirError, operation_outcome
from app.fhir.scopes import FULL, NONE, Grant, needed_scope, parse_scopes
from app.fhir.service import READABLE
from app.fhir.smart import ACCESS_TOKEN_PREFIX
from app.storage import NotFound
from app.storage import fhir_clients as client_store

log = logging.getLogger(__name__)
FHIR_JSON = "application/fhir+json"
FHIR_NDJSON = "application/fhir+ndjson"


class FhirResponse(Response):
    media_type = FHIR_JSON

    def render(self, content) -> bytes:
        return json.dumps(content, ensure_ascii=False, allow_nan=False,
                          separators=(",", ":")).encode("utf-8")


def outcome_response(status: int, message: str, **kwargs) -> FhirResponse:
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    if status == 403:
        headers = {"WWW-Authenticate": 'Bearer error="insufficient_scope"'}
    return FhirResponse(operation_outcome(status, message, **kwargs), status_code=status,
                        headers=headers)


class FhirRoute(APIRoute):
    """Every failure of a FHIR route, including authentication and validation, becomes an
    OperationOutcome with the right status."""

    def get_route_handler(self):
        handler = super().get_route_handler()

        async def route(request: Request):
            try:
                return await handler(request)
            except FhirError as exc:
                return outcome_response(exc.status, exc.diagnostics, code=exc.code,
                                        expression=exc.expression)
            except HTTPException as exc:
                return outcome_response(exc.status_code, str(exc.detail))
            except RequestValidationError as exc:
                first = exc.errors()[0] if exc.errors() else {}
                where = ".".join(str(p) for p in first.get("loc", ()))
                return outcome_response(400, f"{where}: {first.get('msg', 'invalid request')}")
            except NotFound as exc:
                return outcome_response(404, str(exc))
            except ConsoleError as exc:
                return outcome_response(400, str(exc))
            except Exception:
                log.exception("unexpected error on %s %s", request.method, request.url.path)
                return outcome_response(500, "internal error; the console logged it")
        return route


async def fhir_principal(request: Request) -> Principal:
    """A SMART client (by its access token), else whoever :func:`authenticate` finds."""
    scheme, _, credentials = request.headers.get("authorization", "").partition(" ")
    credentials = credentials.strip()
    if scheme.lower() != "bearer" or not credentials.startswith(ACCESS_TOKEN_PREFIX):
        return await authenticate(request)
    token = client_store.access_token(request.app.state.storage.thread_db(),
                                      secret_hash(credentials))
    if token is None or token["revoked_at"] is not None:
        raise HTTPException(401, "the access token is unknown or its client is revoked; get "
                                 "one from POST /fhir/token")
    if not time.time() < token["expires_unix"]:
        raise HTTPException(401, "the access token has expired; get a new one from "
                                 "POST /fhir/token")
    return Principal("client", token["name"], None, frozenset(token["scopes"]))


FhirCaller = Annotated[Principal, Depends(fhir_principal)]


def grant_of(principal: Principal) -> Grant:
    if principal.kind == "client":
        return parse_scopes(principal.scopes, resource_types=READABLE)
    return FULL if "fhir" in principal.scopes else NONE


def require(principal: Principal, resource_type: str, permission: str) -> None:
    """FhirError 403 naming the SMART scope ``resource_type``/``permission`` needs."""
    if grant_of(principal).allows(resource_type, permission):
        return
    verb = {"r": "reading", "s": "searching"}[permission]
    have = principal.role if principal.kind == "user" else \
        "scopes " + ", ".join(sorted(principal.scopes))
    raise FhirError(403, f"{verb} {resource_type} needs SMART {needed_scope(resource_type, 'rs')}"
                         f" (the {permission!r} permission), or a console token with scope "
                         f"fhir; {principal.label} has {have}")


def require_some(principal: Principal) -> None:
    """FhirError 403 unless the caller holds some FHIR access (checked before anything else,
    so a caller without it learns nothing about what exists)."""
    if not grant_of(principal).pairs:
        require(principal, "*", "r")


def base_url(request: Request) -> str:
    return str(request.base_url).rstrip("/") + "/fhir"
