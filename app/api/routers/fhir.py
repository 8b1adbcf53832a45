"""``/fhir``: the read-only FHIR R4 facade (``application/fhir+json``; errors as
OperationOutcome). ``/fhir/metadata`` and the SMART configuration are public; every other route
needs FHIR access for the resource type and interaction (:mod:`app.api.fhir_access`): a SMART
client whose scopes grant it, a console token with scope ``fhir``, or a user. The SMART token
endpoint and Bulk Data export are in :mod:`app.api.routers.fhir_smart` and
:mod:`app.api.routers.fhir_bulk`, included first so their paths win over ``/{type}/{id}``.
"""

from __future__ import annotations

import base64
import hashlib
import json

from fastapi import APIRouter, Request
from fastapi.responses import Response

from app.api.context import in_thread
from app.api.fhir_access import (FHIR_JSON, FhirCaller, FhirResponse, FhirRoute, base_url,
                                 require, require_some)
from app.api.routers import fhir_bulk, fhir_smart
from app.fhir import bundles
from app.fhir.capability import capability_statement
from app.fhir.outcome import FhirError
from app.fhir.scopes import READ, SEARCH
from app.fhir.search import patient_id
from app.api.routers.reports import report_pdf_of
from app.fhir.service import READABLE, SEARCHABLE, PatientResources, read, report_session, search
from app.reports.renderer import ReportUnavailable

FORMATS = ("json", "application/json", "application/fhir+json")
DEFAULT_COUNT, MAX_COUNT = 100, 1000
PAGING = ("_count", "_offset", "_summary", "_format")

router = APIRouter(prefix="/fhir", tags=["fhir"], route_class=FhirRoute)
router.include_router(fhir_smart.router)
router.include_router(fhir_bulk.router)
_RESPONSES = {200: {"content": {FHIR_JSON: {}}, "description": "the resource or Bundle"},
              304: {"description": "If-None-Match names the current ETag: not modified"},
              400: {"description": "OperationOutcome: a bad search parameter"},
              401: {"description": "no or unknown credentials"},
              403: {"description": "OperationOutcome: no FHIR access for this resource type"},
              404: {"description": "OperationOutcome: no such resource"},
              405: {"description": "OperationOutcome: that interaction is not supported"},
              406: {"description": "OperationOutcome: an unsupported _format"}}


def _whole(name: str, value: str, lo: int, hi: int) -> int:
    if not value.isdigit() or not lo <= int(value) <= hi:
        raise FhirError(400, f"{name}: got {value!r}; allowed: a whole number {lo}..{hi}",
                        expression=name)
    return int(value)


def _params(request: Request, resource_type: str) -> tuple[dict[str, list[str]], dict]:
    """(search parameters, paging: count, offset, summary)."""
    allowed = SEARCHABLE[resource_type]
    params: dict[str, list[str]] = {}
    paging = {"count": DEFAULT_COUNT, "offset": 0, "summary": None}
    for name, value in request.query_params.multi_items():
        if name == "_format":
            if value not in FORMATS:
                raise FhirError(406, f"_format: got {value!r}; allowed: " + ", ".join(FORMATS),
                                code="not-supported", expression="_format")
        elif name == "_count":
            paging["count"] = _whole("_count", value, 0, MAX_COUNT)
        elif name == "_offset":
            paging["offset"] = _whole("_offset", value, 0, 10**9)
        elif name == "_summary":
            if value != "count":
                raise FhirError(400, f"_summary: got {value!r}; allowed: count",
                                code="not-supported", expression="_summary")
            paging["summary"] = value
        elif name not in allowed:
            raise FhirError(400, f"{resource_type} search: unknown parameter {name!r}; "
                                 f"allowed: {', '.join(allowed + PAGING)}",
                            code="not-supported", expression=name)
        else:
            params.setdefault(name, []).append(value)
    if len(params.get("patient", [])) > 1:
        raise FhirError(400, f"{resource_type} search: give at most one patient parameter "
                             "(patient=12); without it, every patient's", code="invalid",
                        expression="patient")
    return params, paging


def _storage_db(request: Request):
    return request.app.state.storage.thread_db()


@router.get("/metadata", summary="The CapabilityStatement (public)", responses=_RESPONSES)
async def metadata(request: Request):
    return FhirResponse(capability_statement(base_url(request)))


@router.get("/Patient/{pid}/$everything", summary="Everything about a patient: a Bundle",
            responses=_RESPONSES)
async def everything(pid: str, request: Request, principal: FhirCaller):
    for resource_type in ("Patient", *SEARCHABLE):
        require(principal, resource_type, READ)
    key = patient_id(pid, name="id")

    def build():              # reports by reference: no PDF is drawn here (bounded time)
        return PatientResources(_storage_db(request), key, base_url=base_url(request)).everything()

    return FhirResponse(bundles.searchset(base_url(request), await in_thread(build),
                                          str(request.url)))


@router.get("/{resource_type}", summary="Search: Observation (patient, date, code, "
            "_lastUpdated), Procedure, DiagnosticReport (patient, date, _lastUpdated), "
            "ServiceRequest (patient, _lastUpdated); _count, _summary=count",
            responses=_RESPONSES)
async def search_type(resource_type: str, request: Request, principal: FhirCaller):
    if resource_type not in SEARCHABLE:
        require_some(principal)
        raise FhirError(404 if resource_type not in READABLE else 405,
                        f"searching {resource_type!r} is not supported; searchable: "
                        + ", ".join(SEARCHABLE), code="not-supported")
    require(principal, resource_type, SEARCH)
    params, paging = _params(request, resource_type)
    key = patient_id(params.pop("patient")[0]) if "patient" in params else None
    found = await in_thread(lambda: search(_storage_db(request), resource_type, params,
                                           patient=key, base_url=base_url(request)))
    if paging["summary"] == "count":
        return FhirResponse(bundles.searchset(base_url(request), [], str(request.url),
                                              total=len(found)))
    count, offset = paging["count"], paging["offset"]
    links = {}
    if offset + count < len(found) and count > 0:
        links["next"] = str(request.url.include_query_params(_count=count,
                                                             _offset=offset + count))
    if offset > 0:
        links["previous"] = str(request.url.include_query_params(
            _count=count, _offset=max(0, offset - count)))
    return FhirResponse(bundles.searchset(base_url(request), found[offset:offset + count],
                                          str(request.url), total=len(found), links=links))


def etag(resource: dict) -> str:
    """A weak ETag of the resource's content: it changes exactly when the resource does."""
    text = json.dumps(resource, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return 'W/"' + hashlib.sha256(text.encode()).hexdigest()[:32] + '"'


@router.get("/Binary/{rid}", summary="A session report's PDF (Binary/{sid}-report, its "
            "DiagnosticReport's presentedForm.url): the PDF, or a Binary resource when Accept "
            "or _format asks for FHIR JSON", responses={
                **_RESPONSES, 200: {"content": {"application/pdf": {}, FHIR_JSON: {}},
                                    "description": "the PDF, or the Binary resource"},
                503: {"description": "OperationOutcome: the report could not be made now"}})
async def read_binary(rid: str, request: Request, principal: FhirCaller):
    # The PDF is the content of DiagnosticReport/{sid}: reading either needs the same scope.
    require(principal, "DiagnosticReport", READ)
    fmt = request.query_params.get("_format")
    if fmt not in (None, *FORMATS, "application/pdf"):
        raise FhirError(406, f"_format: got {fmt!r}; allowed: "
                             + ", ".join((*FORMATS, "application/pdf")), code="not-supported",
                        expression="_format")
    accept = request.headers.get("accept", "")
    as_resource = fmt in FORMATS or (fmt is None and any(
        kind in accept for kind in ("application/fhir+json", "application/json")))
    sid = await in_thread(lambda: report_session(_storage_db(request), rid))
    try:
        pdf = await report_pdf_of(request, sid)
    except ReportUnavailable as exc:
        raise FhirError(503, f"{exc}; try again later", code="transient") from None
    if as_resource:
        return FhirResponse({"resourceType": "Binary", "id": rid, "contentType": "application/pdf",
                             "data": base64.b64encode(pdf).decode("ascii")})
    return Response(pdf, media_type="application/pdf", headers={
        "Content-Disposition": f'inline; filename="session-{sid}-report.pdf"'})


@router.get("/{resource_type}/{rid}", summary="Read a resource: " + ", ".join(READABLE),
            responses=_RESPONSES)
async def read_resource(resource_type: str, rid: str, request: Request,
                        principal: FhirCaller):
    require(principal, resource_type if resource_type in READABLE else "*", READ)
    resource = await in_thread(lambda: read(_storage_db(request), resource_type, rid,
                                            base_url=base_url(request)))
    tag = etag(resource)
    wanted = [t.strip() for t in request.headers.get("if-none-match", "").split(",")]
    if tag in wanted or "*" in wanted:
        return Response(status_code=304, headers={"ETag": tag})
    return FhirResponse(resource, headers={"ETag": tag})
