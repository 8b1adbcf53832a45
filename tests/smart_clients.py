"""SMART backend-services clients for the tests: a PEM of a key's public half, a signed client
assertion (PyJWT) and the token request that carries it."""

import time
import uuid

import httpx
import jwt
from cryptography.hazmat.primitives import serialization

SCOPES = ["system/Patient.rs", "system/Observation.rs"]


def pem(private_key) -> str:
    return private_key.public_key().public_bytes(
        serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo).decode()


def assertion(client_id: str, key, kid: str, token_url: str, *, alg: str = "RS384",
              exp_in_s: float = 240, jti: str | None = None) -> str:
    now = time.time()
    return jwt.encode({"iss": client_id, "sub": client_id, "aud": token_url,
                       "exp": int(now + exp_in_s), "iat": int(now),
                       "jti": jti or uuid.uuid4().hex}, key, algorithm=alg,
                      headers={"kid": kid})


def ask(server, signed: str, scope: str = " ".join(SCOPES)) -> httpx.Response:
    return httpx.post(server.url + "/fhir/token", data={
        "grant_type": "client_credentials", "scope": scope,
        "client_assertion_type": "urn:ietf:params:oauth:client-assertion-type:jwt-bearer",
        "client_assertion": signed})


def token_url(server) -> str:
    return server.url + "/fhir/token"
