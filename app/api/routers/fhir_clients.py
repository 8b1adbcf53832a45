"""Administration of SMART backend-services clients (the admin role only)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Request

from app.api.context import Db, audit
from app.api.responses import json_response
from app.api.schemas.fhir_clients import FhirClientCreate, FhirClientList, FhirClientOut
from app.api.security import Admin
from app.fhir.service import READABLE
from app.fhir.smart import register_client
from app.storage import fhir_clients as store
from app.storage import write_transaction

router = APIRouter(tags=["administration"])
ClientId = Annotated[str, Path(min_length=1, max_length=64, description="the client_id")]


@router.get("/fhir-clients", response_model=FhirClientList, summary="Every SMART client")
async def list_clients(db: Db, principal: Admin):
    return json_response({"clients": store.list_clients(db)})


@router.post("/fhir-clients", status_code=201, response_model=FhirClientOut,
             summary="Register a SMART backend-services client")
async def create_client(body: FhirClientCreate, request: Request, db: Db, principal: Admin):
    with write_transaction(db):
        client = register_client(db, name=body.name, scopes=body.scopes,
                                 resource_types=READABLE, created_by=principal.label,
                                 public_key=body.public_key, jwks_url=body.jwks_url)
        audit(request, db, principal, "fhir_client.create", after=client)
    return json_response(client, 201)


@router.delete("/fhir-clients/{client_id}", response_model=FhirClientOut,
               summary="Revoke a SMART client and end its access tokens")
async def revoke_client(client_id: ClientId, request: Request, db: Db, principal: Admin):
    with write_transaction(db):
        before = store.get_client(db, client_id)
        after = store.revoke_client(db, client_id)
        audit(request, db, principal, "fhir_client.revoke", before=before, after=after)
    return json_response(after)
