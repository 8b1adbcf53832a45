"""The one place that maps errors to HTTP status codes and bodies.

Body: ``{"detail": message, "field", "value", "allowed"}`` where known (plus ``t_s`` for a
trajectory refused at a time, ``errors`` for every validation problem). Domain errors:
:class:`InvalidInput`, request validation, :class:`TrajectoryRefused`, ``MotionRefused`` -> 422;
unknown ids (``LookupError``) -> 404, but an unknown robot or exercise named in a request body
is bad input (422); ``ResumeRefused``, ``Conflict`` (another station's session, a stale
If-Match) -> 409; a database that cannot be reached -> 503; any other :class:`ConsoleError` -> 400.
"""

from __future__ import annotations

import json
import logging
import sqlite3

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from app.exceptions import (Conflict, ConsoleError, InvalidInput, JointLimitViolation, LimitViolation,
                            MotionRefused, RateLimitViolation, TrajectoryRefused)
from app.fhir.outcome import operation_outcome
from app.storage import StorageUnavailable
from app.storage.audit import SECRET_MARKERS

log = logging.getLogger(__name__)
_MAX_VALUE_CHARS = 300
_LOCATIONS = ("body", "query", "path", "header", "cookie")


class ErrorResponse(JSONResponse):
    """ASCII-escaped JSON, so any echoed input (even a lone surrogate) renders."""

    def render(self, content) -> bytes:
        return json.dumps(content, ensure_ascii=True, allow_nan=False, default=str).encode()


def _safe_value(field: str, value: object) -> object:
    if any(marker in field.lower() for marker in SECRET_MARKERS):
        return "***"
    try:
        text = json.dumps(value, ensure_ascii=True, allow_nan=False)
    except (TypeError, ValueError):
        return repr(value)[:_MAX_VALUE_CHARS]
    return value if len(text) <= _MAX_VALUE_CHARS else text[:_MAX_VALUE_CHARS] + "..."


def _allowed(error: dict) -> str:
    kind, ctx = error.get("type", ""), error.get("ctx") or {}
    bounds = {"greater_than": "> {gt}", "greater_than_equal": ">= {ge}",
              "less_than": "< {lt}", "less_than_equal": "<= {le}",
              "string_too_short": "at least {min_length} characters",
              "string_too_long": "at most {max_length} characters",
              "too_short": "at least {min_length} items", "too_long": "at most {max_length} items",
              "literal_error": "one of {expected}", "enum": "one of {expected}",
              "string_pattern_mismatch": "text matching {pattern}",
              "finite_number": "a finite number"}
    if kind == "missing":
        return "a value: this field is required"
    if kind == "json_invalid":
        return f"a JSON document ({ctx.get('error', 'not valid JSON')})"
    if kind == "extra_forbidden":
        return "only the documented fields"
    if kind in bounds:
        try:
            return bounds[kind].format(**ctx)
        except (KeyError, IndexError):
            pass
    return error.get("msg", "a valid value")


def _validation_body(exc: RequestValidationError) -> dict:
    problems = []
    for error in exc.errors():
        loc = [str(part) for part in error.get("loc", ())]
        where = loc[0] if loc and loc[0] in _LOCATIONS else None
        field = ".".join(loc[1:] if where else loc) or (where or "request")
        if error.get("type") == "json_invalid":
            field = "body"
        value = None if error.get("type") == "missing" else _safe_value(field, error.get("input"))
        problems.append({"field": field, "in": where, "value": value,
                         "allowed": _allowed(error), "message": error.get("msg", "")})
    first = problems[0] if problems else {"field": "request", "value": None,
                                          "allowed": "a valid request"}
    detail = f"{first['field']}: got {first['value']!r}; allowed: {first['allowed']}"
    if len(problems) > 1:
        detail += f" (and {len(problems) - 1} more)"
    return {"detail": detail, "field": first["field"], "value": first["value"],
            "allowed": first["allowed"], "errors": problems}


def _status(request: Request, exc: ConsoleError) -> int:
    from app.safety.supervisor import ResumeRefused
    if isinstance(exc, (ResumeRefused, Conflict)):
        return 409
    if isinstance(exc, StorageUnavailable):
        return 503
    if isinstance(exc, LookupError):
        named_in_path = isinstance(exc, InvalidInput) and exc.field in request.path_params
        return 404 if named_in_path or not isinstance(exc, InvalidInput) else 422
    if isinstance(exc, (InvalidInput, TrajectoryRefused, JointLimitViolation, MotionRefused)):
        return 422
    return 400


def _console_body(exc: ConsoleError) -> dict:
    from app.safety.supervisor import ResumeRefused
    body: dict = {"detail": str(exc)}
    if isinstance(exc, LimitViolation):
        body.update(field=exc.field, value=exc.value, allowed=exc.allowed, t_s=exc.t_s,
                    quantity=exc.quantity)
    elif isinstance(exc, (InvalidInput, ResumeRefused, Conflict)):
        body.update(field=exc.field, value=_safe_value(exc.field, exc.value),
                    allowed=exc.allowed)
    elif isinstance(exc, TrajectoryRefused) and exc.field is not None:
        body.update(field=exc.field, value=_safe_value(exc.field, exc.value),
                    allowed=exc.allowed, t_s=exc.t_s)
    elif isinstance(exc, JointLimitViolation):
        body.update(field=exc.joint, value=exc.angle_deg, t_s=exc.t_s,
                    allowed=f"{exc.lo_deg:.2f}..{exc.hi_deg:.2f} deg")
    elif isinstance(exc, RateLimitViolation):
        body.update(field=exc.joint, value=exc.value, t_s=exc.t_s, quantity=exc.quantity,
                    allowed=f"<= {exc.cap:.3f}")
    return body


def _fhir_outcome(request: Request, exc: HTTPException) -> JSONResponse:
    """An error under ``/fhir`` that no FHIR route answered (no such route, a method it does
    not take): an OperationOutcome too, as FHIR clients expect of every error."""
    headers = dict(getattr(exc, "headers", None) or {})
    if exc.status_code == 404:
        message = (f"no FHIR interaction at {request.url.path}; what this server serves is "
                   "listed in /fhir/metadata")
    elif exc.status_code == 405:
        message = (f"{request.method} {request.url.path}: not supported; allowed: "
                   f"{headers.get('Allow', 'GET')} (this FHIR facade is read-only)")
    else:
        message = str(exc.detail)
    return JSONResponse(operation_outcome(exc.status_code, message), status_code=exc.status_code,
                        headers=headers or None, media_type="application/fhir+json")


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError):
        return ErrorResponse(_validation_body(exc), status_code=422)

    @app.exception_handler(ConsoleError)
    async def _console(request: Request, exc: ConsoleError):
        return ErrorResponse(_console_body(exc), status_code=_status(request, exc))

    @app.exception_handler(HTTPException)
    async def _http(request: Request, exc: HTTPException):
        if request.url.path == "/fhir" or request.url.path.startswith("/fhir/"):
            return _fhir_outcome(request, exc)
        return ErrorResponse({"detail": exc.detail}, status_code=exc.status_code,
                             headers=getattr(exc, "headers", None))

    @app.exception_handler(sqlite3.OperationalError)
    async def _busy(request: Request, exc: sqlite3.OperationalError):
        log.error("database error on %s %s: %s", request.method, request.url.path, exc)
        return ErrorResponse({"detail": "the database is busy; try again"}, status_code=503,
                             headers={"Retry-After": "1"})

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception):
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        return ErrorResponse({"detail": "internal error; the console logged it"},
                             status_code=500)
