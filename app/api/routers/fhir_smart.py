"""SMART Backend Services on ``/fhir``: the discovery document and the token endpoint.

``GET /fhir/.well-known/smart-configuration`` is public (SMART App Launch 2.x, section
"Conformance"). ``POST /fhir/token`` takes an ``application/x-www-form-urlencoded``
client-credentials request with a ``private_key_jwt`` assertion (:mod:`app.fhir.smart`); its
errors are OAuth error bodies (RFC 6749 section 5.2), not OperationOutcomes, as OAuth clients
expect.
"""

from __future__ import annotations

from urllib.parse import parse_qsl

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from app.api.context import in_thread
from app.api.fhir_access import FhirRoute, base_url
from app.fhir.service import READABLE
from app.fhir.smart import SIGNING_ALGORITHMS, OAuthError, issue_token

router = APIRouter(route_class=FhirRoute)
FORM = "application/x-www-form-urlencoded"
NO_STORE = {"Cache-Control": "no-store", "Pragma": "no-cache"}
_TOKEN_RESPONSES = {
    200: {"description": "access_token, token_type bearer, expires_in [s], scope"},
    400: {"description": "OAuth error: invalid_request, unsupported_grant_type, invalid_scope"},
    401: {"description": "OAuth error invalid_client: unknown client, bad signature, expired "
                         "or replayed assertion"}}


def smart_configuration(base: str) -> dict:
    return {"issuer": base, "token_endpoint": f"{base}/token",
            "token_endpoint_auth_methods_supported": ["private_key_jwt"],
            "token_endpoint_auth_signing_alg_values_supported": list(SIGNING_ALGORITHMS),
            "grant_types_supported": ["client_credentials"],
            "scopes_supported": ["system/*.rs", "system/*.read",
                                 *(f"system/{t}.rs" for t in READABLE)],
            "capabilities": ["client-confidential-asymmetric", "permission-v1",
                             "permission-v2"]}


@router.get("/.well-known/smart-configuration", summary="SMART configuration (public)",
            responses={200: {"description": "the SMART discovery document"}})
async def smart_config(request: Request):
    return JSONResponse(smart_configuration(base_url(request)))


@router.post("/token", summary="SMART backend services: an access token for a signed "
             "client assertion (client_credentials, private_key_jwt)",
             responses=_TOKEN_RESPONSES)
async def token(request: Request):
    content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if content_type != FORM:
        return _oauth_error(OAuthError(400, "invalid_request", f"Content-Type "
                                       f"{content_type or 'none'!r}: allowed {FORM}"))
    try:
        form = dict(parse_qsl((await request.body()).decode("utf-8"), keep_blank_values=True))
    except UnicodeDecodeError:
        return _oauth_error(OAuthError(400, "invalid_request", "the form is not UTF-8"))
    settings = request.app.state.settings
    token_url = base_url(request) + "/token"
    try:
        answer = await in_thread(lambda: issue_token(
            request.app.state.storage.thread_db(), form, token_url=token_url,
            resource_types=READABLE, lifetime_s=settings.fhir_access_token_lifetime_s))
    except OAuthError as exc:
        return _oauth_error(exc)
    return JSONResponse(answer, headers=NO_STORE)


def _oauth_error(exc: OAuthError) -> JSONResponse:
    headers = dict(NO_STORE)
    if exc.status == 401:
        headers["WWW-Authenticate"] = 'Bearer error="invalid_client"'
    return JSONResponse(exc.body(), status_code=exc.status, headers=headers)
