"""SMART backend-services clients: registration and listing (never a private key)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, Field, model_validator

from app.api.schemas.common import Input, Text
from app.storage.fhir_clients import NAME_PATTERN

SmartScope = Annotated[str, Field(min_length=8, max_length=80,
                                  pattern=r"^system/[A-Za-z*]+\.[a-z]+$")]


class FhirClientCreate(Input):
    """A client: its name, the system scopes it may ask for, and either its public key (PEM,
    JWK or JWK Set) or the https URL of its JWK Set."""

    name: Text(64, pattern=NAME_PATTERN)
    scopes: Annotated[list[SmartScope], Field(min_length=1, max_length=20)]
    public_key: Annotated[str | None, Field(max_length=20000)] = None
    jwks_url: Annotated[str | None, Field(max_length=2000)] = None

    @model_validator(mode="after")
    def _one_key_source(self) -> FhirClientCreate:
        if (self.public_key is None) == (self.jwks_url is None):
            raise ValueError("give exactly one of public_key or jwks_url")
        return self

    model_config = {"json_schema_extra": {"examples": [
        {"name": "analytics", "scopes": ["system/Observation.rs", "system/Patient.rs"],
         "jwks_url": "https://analytics.example.org/.well-known/jwks.json"}]}}


class FhirClientOut(BaseModel):
    id: int
    client_id: str = Field(description="the assertion's iss and sub")
    name: str
    jwks_url: str | None
    jwks: dict | None = Field(description="the registered public keys, with their kid")
    scopes: list[str]
    created_by: str
    created_at: str
    revoked_at: str | None


class FhirClientList(BaseModel):
    clients: list[FhirClientOut]
