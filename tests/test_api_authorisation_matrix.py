"""The authorisation matrix: EVERY route of the app x every kind of principal.

Routes are read from the running app, so a route added without an entry in ``ACCESS`` fails
here. Levels: ``public`` (no credentials), ``any`` (any principal), ``read``, ``write``,
``admin``, ``fhir``, and ``motion`` (a clinician or admin signed in at the console: no token moves
the arm, whatever its scopes), while stopping motion is ``any``. Allowed means neither 401 nor
403 (nor a 500; motion routes answer 503 here, where the server runs without its controller);
not allowed means exactly 401
for the anonymous caller and 403 for the others. Path ids point at nothing (999999) and bodies
are empty, so allowed writes fail validation and change nothing. A WebSocket handshake cannot
say why it was refused: there, anonymous and unauthorised callers must simply not get in.
"""

import re
import socket
from urllib.parse import urlparse

import pytest
from fastapi.routing import iter_route_contexts
from starlette.routing import Mount

from tests.api_server import PRINCIPALS, client_for

USERS = {"admin", "clinician", "viewer"}
ALLOWED = {
    "public": set(PRINCIPALS),
    "any": set(PRINCIPALS) - {"anonymous"},
    "read": USERS | {"read_token", "write_token"},
    "write": {"admin", "clinician", "write_token"},
    "admin": {"admin"},
    "fhir": USERS | {"fhir_token"},
    "motion": {"admin", "clinician"},
}
ACCESS = {
    ("POST", "/api/v1/auth/login"): "public",
    ("POST", "/api/v1/auth/logout"): "any",
    ("GET", "/api/v1/auth/me"): "any",
    ("GET", "/api/v1/robots"): "read",
    ("GET", "/api/v1/robots/{}"): "read",
    ("POST", "/api/v1/robots/{}/fk"): "read",
    ("POST", "/api/v1/robots/{}/ik"): "read",
    ("POST", "/api/v1/robots/{}/error-analysis"): "read",
    ("GET", "/api/v1/exercises"): "read",
    ("GET", "/api/v1/viewer/scene"): "read",
    ("POST", "/api/v1/viewer/postures"): "write",
    ("PUT", "/api/v1/viewer/postures/{}"): "write",
    ("POST", "/api/v1/patients"): "write",
    ("GET", "/api/v1/patients"): "read",
    ("GET", "/api/v1/patients/{}"): "read",
    ("PATCH", "/api/v1/patients/{}"): "write",
    ("GET", "/api/v1/patients/{}/sessions"): "read",
    ("PUT", "/api/v1/patients/{}/rom"): "write",
    ("GET", "/api/v1/patients/{}/rom"): "read",
    ("GET", "/api/v1/patients/{}/rom/history"): "read",
    # ROM assessment proposals, confirmed by a clinician (issue 18).
    ("POST", "/api/v1/patients/{}/rom/proposals"): "write",
    ("GET", "/api/v1/patients/{}/rom/proposals"): "read",
    ("GET", "/api/v1/patients/{}/rom/proposals/{}"): "read",
    ("POST", "/api/v1/patients/{}/rom/proposals/{}/confirm"): "write",
    ("POST", "/api/v1/patients/{}/prescriptions"): "write",
    ("GET", "/api/v1/patients/{}/prescriptions"): "read",
    ("GET", "/api/v1/prescriptions/{}"): "read",
    ("GET", "/api/v1/prescriptions/{}/trajectory"): "read",
    ("POST", "/api/v1/patients/{}/exercises"): "write",
    ("POST", "/api/v1/patients/{}/exercises/demonstrations"): "write",
    ("GET", "/api/v1/patients/{}/exercises"): "read",
    ("GET", "/api/v1/exercises/{}"): "read",
    ("GET", "/api/v1/users"): "admin",
    ("POST", "/api/v1/users"): "admin",
    ("PATCH", "/api/v1/users/{}"): "admin",
    ("GET", "/api/v1/tokens"): "admin",
    ("POST", "/api/v1/tokens"): "admin",
    ("DELETE", "/api/v1/tokens/{}"): "admin",
    ("GET", "/api/v1/settings"): "admin",
    ("GET", "/openapi.json"): "read",
    ("GET", "/docs"): "read",
    # The session runtime (app/api/routers/sessions.py), CONTRACT.md.
    ("POST", "/api/v1/prescriptions/{}/sessions"): "motion",
    ("GET", "/api/v1/sessions/{}"): "read",
    ("POST", "/api/v1/sessions/{}/stop"): "any",
    ("POST", "/api/v1/estop"): "any",
    ("GET", "/api/v1/sessions/{}/samples"): "read",
    ("GET", "/api/v1/sessions/{}/report.pdf"): "read",
    ("GET", "/api/v1/controller"): "read",
    ("POST", "/api/v1/controller/resume"): "motion",
    ("WS", "/api/v1/sessions/{}/live"): "read",
    # Reports, exports and the FHIR push (app/api/routers/reports.py); the FHIR facade.
    ("GET", "/api/v1/sessions/{}/metrics"): "read",
    ("POST", "/api/v1/sessions/{}/fhir-push"): "write",
    ("GET", "/api/v1/sessions/{}/fhir-pushes"): "read",
    ("GET", "/fhir/metadata"): "public",
    # SMART backend services and Bulk Data (issue 22): discovery and the token endpoint are
    # public (the token endpoint authenticates the signed assertion in its body).
    ("GET", "/fhir/.well-known/smart-configuration"): "public",
    ("POST", "/fhir/token"): "public",
    ("GET", "/fhir/$export"): "fhir",
    ("GET", "/fhir/Patient/$export"): "fhir",
    ("GET", "/fhir/$export-status/{}"): "fhir",
    ("DELETE", "/fhir/$export-status/{}"): "fhir",
    ("GET", "/fhir/bulk-files/{}/{}"): "fhir",
    ("GET", "/api/v1/fhir-clients"): "admin",
    ("POST", "/api/v1/fhir-clients"): "admin",
    ("DELETE", "/api/v1/fhir-clients/{}"): "admin",
    ("GET", "/fhir/Patient/{}/$everything"): "fhir",
    ("GET", "/fhir/Binary/{}"): "fhir",
    ("GET", "/fhir/{}"): "fhir",
    ("GET", "/fhir/{}/{}"): "fhir",
}
PUBLIC_MOUNTS = {"/": "the dashboard's static files (no patient data; its login page)"}
_PARAM = re.compile(r"\{[^}]*\}")


def _routes(app) -> list[tuple[str, str, str]]:
    """(method, path pattern, concrete path) of every route; mounts must be known public."""
    routes = []
    for context in iter_route_contexts(app.routes):
        route = context.original_route if hasattr(context, "original_route") else context
        path = context.path
        if isinstance(route, Mount):                        # Starlette keeps "/" as ""
            assert (path or "/") in PUBLIC_MOUNTS, f"mount {path!r} is not in PUBLIC_MOUNTS"
            continue
        concrete = _PARAM.sub(lambda m: "exo6" if m.group(0) == "{robot}" else "999999", path)
        methods = getattr(context, "methods", None) or getattr(route, "methods", None)
        for method in sorted(methods or {"WS"}):
            if method != "HEAD":
                routes.append((method, _PARAM.sub("{}", path), concrete))
    return routes


def _ws_status(base_url: str, path: str, headers: dict) -> int:
    url = urlparse(base_url)
    lines = [f"GET {path} HTTP/1.1", f"Host: {url.netloc}", "Upgrade: websocket",
             "Connection: Upgrade", "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
             "Sec-WebSocket-Version: 13", *(f"{k}: {v}" for k, v in headers.items())]
    with socket.create_connection((url.hostname, url.port), timeout=10) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        return int(sock.recv(4096).split(b" ", 2)[1])


@pytest.fixture(scope="module")
def routes(api_server):
    return _routes(api_server.server.config.app)


def test_every_route_has_an_entry(routes):
    missing = sorted({(m, p) for m, p, _ in routes} - set(ACCESS))
    assert missing == [], "add these routes to ACCESS with who may call them"


def test_the_matrix_sees_every_documented_operation(api_server, routes):
    documented = {(method.upper(), _PARAM.sub("{}", path))
                  for path, operations in api_server.server.config.app.openapi()["paths"].items()
                  for method in operations}
    assert len(documented) >= 28 and documented <= {(m, p) for m, p, _ in routes}


def test_only_login_and_the_fhir_discovery_answer_without_credentials(routes):
    assert sorted((m, p) for m, p, _ in routes if ACCESS.get((m, p)) == "public") == [
        ("GET", "/fhir/.well-known/smart-configuration"), ("GET", "/fhir/metadata"),
        ("POST", "/api/v1/auth/login"), ("POST", "/fhir/token")]


@pytest.mark.parametrize("principal", PRINCIPALS)
def test_each_principal_gets_exactly_its_rights(api, api_server, routes, principal):
    wrong = []
    for method, pattern, path in routes:
        allowed = principal in ALLOWED[ACCESS[(method, pattern)]]
        client = api[principal]
        if pattern == "/api/v1/auth/logout":                 # keep the shared sessions alive
            client = client_for(api_server, principal)
        if method == "WS":
            cookies = "; ".join(f"{k}={v}" for k, v in client.cookies.items())
            headers = {**({"Cookie": cookies} if cookies else {}),
                       **{k: v for k, v in client.headers.items() if k == "authorization"}}
            status = _ws_status(api_server.url, path, headers)
            if not allowed and status == 101:
                wrong.append((method, pattern, status))
            continue
        body = {} if method in ("POST", "PUT", "PATCH") else None
        status = client.request(method, path, json=body).status_code
        expected_refusal = 401 if principal == "anonymous" else 403
        if (allowed and status in (401, 403, 500)) or \
                (not allowed and status != expected_refusal):
            wrong.append((method, pattern, status))
    assert wrong == []
