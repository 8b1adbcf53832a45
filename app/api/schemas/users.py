"""Log-in, users and API tokens."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field

from app.accounts.passwords import MAX_PASSWORD_LENGTH, MIN_PASSWORD_LENGTH
from app.api.schemas.common import Input, Text
from app.storage.users import USERNAME_PATTERN

Role = Literal["admin", "clinician", "viewer"]
Scope = Literal["read", "write", "fhir"]
Username = Text(64, pattern=USERNAME_PATTERN)
Password = Annotated[str, Field(min_length=MIN_PASSWORD_LENGTH, max_length=MAX_PASSWORD_LENGTH)]


class LoginIn(Input):
    username: Text(64)
    password: Annotated[str, Field(min_length=1, max_length=MAX_PASSWORD_LENGTH)]

    model_config = {"json_schema_extra": {"examples": [
        {"username": "clinician1", "password": "correct horse battery"}]}}


class LoginOut(BaseModel):
    csrf_token: str = Field(description="send it as X-CSRF-Token on cookie-authenticated writes")
    username: str
    role: Role
    idle_timeout_s: float


class MeOut(BaseModel):
    kind: Literal["user", "token"]
    name: str
    role: Role | None
    scopes: list[str]


class UserCreate(Input):
    username: Username
    password: Password
    role: Role

    model_config = {"json_schema_extra": {"examples": [
        {"username": "clinician1", "password": "correct horse battery", "role": "clinician"}]}}


class UserUpdate(Input):
    role: Role | None = None
    password: Password | None = None
    disabled: bool | None = None


class UserOut(BaseModel):
    id: int
    username: str
    role: Role
    disabled: bool
    created_at: str


class UserList(BaseModel):
    users: list[UserOut]


class TokenCreate(Input):
    name: Text(100)
    scopes: Annotated[list[Scope], Field(min_length=1, max_length=3)] = ["read"]

    model_config = {"json_schema_extra": {"examples": [{"name": "ehr", "scopes": ["fhir"]}]}}


class TokenOut(BaseModel):
    id: int
    name: str
    scopes: list[Scope]
    created_by: str
    created_at: str
    revoked_at: str | None


class TokenCreated(TokenOut):
    token: str = Field(description="the bearer token: shown once, only its hash is kept")


class TokenList(BaseModel):
    tokens: list[TokenOut]
