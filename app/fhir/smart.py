"""SMART Backend Services: client registration and ``POST /fhir/token``.

A client registers its public key (a PEM file or a JWK Set) or the URL of its JWK Set, and the
system scopes it may ask for. To get an access token it posts ``grant_type=client_credentials``
with a ``private_key_jwt`` assertion (RFC 7523): a JWT signed RS384 or ES384 with its private
key, ``iss`` = ``sub`` = its client id, ``aud`` = the token endpoint's URL, ``exp`` at most five
minutes ahead, a ``jti`` never used before, and ``kid`` naming the key. Signatures are checked
by PyJWT (with cryptography); nothing here signs or verifies by hand. Every refusal is an
:class:`OAuthError`: RFC 6749 section 5.2 ``{"error", "error_description"}``.
"""

from __future__ import annotations

import base64
import hashlib
import json
import time
import uuid
from urllib.parse import urlparse

import jwt
from cryptography.hazmat.primitives.asymmetric import ec, rsa
from cryptography.hazmat.primitives.serialization import load_pem_public_key
from jwt.algorithms import ECAlgorithm, RSAAlgorithm

from app.accounts.passwords import new_secret, secret_hash
from app.exceptions import ConsoleError, InvalidInput
from app.fhir.scopes import Grant, parse_scopes
from app.storage import fhir_clients as client_store
from app.storage import write_transaction

ASSERTION_TYPE = "urn:ietf:params:oauth:client-assertion-type:jwt-bearer"
ALGORITHM_OF_KEY = {"RSA": "RS384", "EC": "ES384"}
SIGNING_ALGORITHMS = tuple(ALGORITHM_OF_KEY.values())
MAX_ASSERTION_LIFETIME_S = 300.0          # SMART: exp no more than five minutes in the future
CLOCK_LEEWAY_S = 5.0
MIN_RSA_BITS = 2048
ACCESS_TOKEN_PREFIX = "smart_"


class OAuthError(ConsoleError):
    """A refused token request: HTTP status, OAuth ``error`` code and a description that says
    what would be accepted."""

    def __init__(self, status: int, error: str, description: str):
        self.status, self.error, self.description = status, error, description
        super().__init__(description)

    def body(self) -> dict:
        return {"error": self.error, "error_description": self.description}


# -- registration ---------------------------------------------------------------------------------
def jwks_from_text(text: str, *, field: str = "public_key") -> dict:
    """A JWK Set of the public key(s) in ``text``: a PEM public key, a JWK or a JWK Set. Each key
    gets its RFC 7638 thumbprint as ``kid`` when it has none; private keys are refused."""
    text = text.strip()
    if text.startswith("-----BEGIN"):
        if "PRIVATE" in text.split("\n", 1)[0]:
            raise InvalidInput(field, "a private key", "the PUBLIC key only (keep the private "
                                                       "key with the client)")
        keys = [_jwk_from_pem(text, field)]
    else:
        try:
            data = json.loads(text)
        except ValueError:
            raise InvalidInput(field, text[:40] + "...", "a PEM public key, a JWK or a JWK "
                                                         "Set (JSON)") from None
        keys = data.get("keys") if isinstance(data, dict) and "keys" in data else [data]
        if not isinstance(keys, list) or not keys:
            raise InvalidInput(field, "an empty JWK Set", "at least one public key")
    return {"keys": [_checked_public_jwk(k, field) for k in keys]}


def _jwk_from_pem(text: str, field: str) -> dict:
    try:
        key = load_pem_public_key(text.encode())
    except ValueError as exc:
        raise InvalidInput(field, "unreadable PEM", f"a PEM public key ({exc})") from None
    if isinstance(key, rsa.RSAPublicKey):
        return RSAAlgorithm.to_jwk(key, as_dict=True)
    if isinstance(key, ec.EllipticCurvePublicKey):
        return ECAlgorithm.to_jwk(key, as_dict=True)
    raise InvalidInput(field, type(key).__name__, "an RSA or EC P-384 public key")


def _checked_public_jwk(jwk: dict, field: str) -> dict:
    if not isinstance(jwk, dict) or jwk.get("kty") not in ALGORITHM_OF_KEY:
        raise InvalidInput(field, jwk.get("kty") if isinstance(jwk, dict) else jwk,
                           "kty RSA (RS384) or EC (ES384)")
    if "d" in jwk:
        raise InvalidInput(field, "a private JWK", "the public key only")
    if jwk["kty"] == "EC" and jwk.get("crv") != "P-384":
        raise InvalidInput(field, f"crv {jwk.get('crv')}", "P-384 (ES384)")
    try:
        key = jwt.PyJWK(jwk, ALGORITHM_OF_KEY[jwk["kty"]])
    except jwt.PyJWTError as exc:
        raise InvalidInput(field, "an unusable JWK", f"a valid public JWK ({exc})") from None
    if jwk["kty"] == "RSA" and key.key.key_size < MIN_RSA_BITS:
        raise InvalidInput(field, f"RSA {key.key.key_size} bits", f">= {MIN_RSA_BITS} bits")
    public = {k: v for k, v in jwk.items() if k in ("kty", "crv", "x", "y", "n", "e", "kid")}
    public.setdefault("kid", _thumbprint(public))
    return {**public, "alg": ALGORITHM_OF_KEY[jwk["kty"]], "use": "sig"}


def _thumbprint(jwk: dict) -> str:
    members = ("crv", "kty", "x", "y") if jwk["kty"] == "EC" else ("e", "kty", "n")
    canonical = json.dumps({k: jwk[k] for k in members}, separators=(",", ":"), sort_keys=True)
    digest = hashlib.sha256(canonical.encode()).digest()
    return base64.urlsafe_b64encode(digest).rstrip(b"=").decode()


def check_jwks_url(url: str) -> str:
    """https, or http to this machine (a local test or a sidecar)."""
    parsed = urlparse(url)
    local = parsed.hostname in ("localhost", "127.0.0.1", "::1")
    if not parsed.hostname or not (parsed.scheme == "https" or
                                   (parsed.scheme == "http" and local)):
        raise InvalidInput("jwks_url", url, "an https:// URL (http:// only to localhost)")
    return url


def register_client(db, *, name: str, scopes: list[str], resource_types, created_by: str,
                    public_key: str | None = None, jwks_url: str | None = None) -> dict:
    """A new client (call inside a write transaction); its ``client_id`` is generated."""
    if not scopes:
        raise InvalidInput("scopes", "none", "at least one system scope, e.g. system/*.rs")
    parse_scopes(scopes, resource_types=resource_types, field="scopes")
    if (public_key is None) == (jwks_url is None):
        raise InvalidInput("keys", "both" if public_key else "neither",
                           "exactly one of public_key or jwks_url")
    return client_store.create_client(
        db, client_id=str(uuid.uuid4()), name=name, scopes=scopes, created_by=created_by,
        jwks=jwks_from_text(public_key) if public_key is not None else None,
        jwks_url=check_jwks_url(jwks_url) if jwks_url is not None else None)


# -- the token endpoint ---------------------------------------------------------------------------
def _signing_key(client: dict, kid: str | None, alg: str):
    if client["jwks_url"]:
        try:
            return jwt.PyJWKClient(client["jwks_url"], cache_jwk_set=False,
                                   timeout=5).get_signing_key(kid)
        except jwt.PyJWKClientError as exc:
            raise OAuthError(401, "invalid_client", f"no key with kid {kid!r} at the "
                                                    f"client's JWKS URL: {exc}") from None
    for jwk in client["jwks"]["keys"]:
        if jwk.get("kid") == kid:
            return jwt.PyJWK(jwk, ALGORITHM_OF_KEY[jwk["kty"]])
    kids = ", ".join(k["kid"] for k in client["jwks"]["keys"])
    raise OAuthError(401, "invalid_client", f"the assertion's kid {kid!r} names no registered "
                                            f"key of this client; registered: {kids}")


def _verified_claims(assertion: str, client: dict, token_url: str, now: float) -> dict:
    header = jwt.get_unverified_header(assertion)
    alg, kid = header.get("alg"), header.get("kid")
    if alg not in SIGNING_ALGORITHMS:
        raise OAuthError(401, "invalid_client", f"alg {alg!r}: allowed "
                                                + ", ".join(SIGNING_ALGORITHMS))
    key = _signing_key(client, kid, alg)
    if ALGORITHM_OF_KEY[key.key_type] != alg:
        raise OAuthError(401, "invalid_client", f"alg {alg} does not fit the {key.key_type} "
                                                f"key {kid!r}; it signs "
                                                f"{ALGORITHM_OF_KEY[key.key_type]}")
    try:
        claims = jwt.decode(assertion, key.key, algorithms=[alg], audience=token_url,
                            issuer=client["client_id"], leeway=CLOCK_LEEWAY_S,
                            options={"require": ["iss", "sub", "aud", "exp", "jti"]})
    except jwt.ExpiredSignatureError:
        raise OAuthError(401, "invalid_client", "the assertion has expired (exp is past); "
                                                "sign a new one") from None
    except jwt.InvalidSignatureError:
        raise OAuthError(401, "invalid_client", f"the assertion's signature does not verify "
                                                f"with the registered key {kid!r}") from None
    except jwt.InvalidAudienceError:
        raise OAuthError(401, "invalid_client", f"aud must be the token endpoint, "
                                                f"{token_url}") from None
    except jwt.PyJWTError as exc:
        raise OAuthError(401, "invalid_client", f"the assertion is not valid: {exc}") from None
    if claims["sub"] != client["client_id"]:
        raise OAuthError(401, "invalid_client", "sub must equal iss, the client id")
    if not claims["exp"] - now <= MAX_ASSERTION_LIFETIME_S + CLOCK_LEEWAY_S:
        raise OAuthError(401, "invalid_client", f"exp is {claims['exp'] - now:.0f} s ahead; "
                                                f"allowed at most {MAX_ASSERTION_LIFETIME_S:g} s")
    if not isinstance(claims["jti"], str) or not 0 < len(claims["jti"]) <= 255:
        raise OAuthError(401, "invalid_client", "jti must be a string of 1 to 255 characters")
    return claims


def issue_token(db, form: dict, *, token_url: str, resource_types, lifetime_s: float,
                now: float | None = None) -> dict:
    """The token response for the form of ``POST /fhir/token``, or OAuthError."""
    now = time.time() if now is None else now
    if form.get("grant_type") != "client_credentials":
        raise OAuthError(400, "unsupported_grant_type", f"grant_type "
                         f"{form.get('grant_type')!r}: allowed client_credentials")
    if form.get("client_assertion_type") != ASSERTION_TYPE:
        raise OAuthError(400, "invalid_request", f"client_assertion_type must be "
                                                 f"{ASSERTION_TYPE}")
    assertion = form.get("client_assertion")
    if not assertion:
        raise OAuthError(400, "invalid_request", "client_assertion is missing: a JWT signed "
                                                 "with the client's private key")
    try:
        client_id = jwt.decode(assertion, options={"verify_signature": False}).get("iss")
    except jwt.PyJWTError as exc:
        raise OAuthError(400, "invalid_request", f"client_assertion is not a JWT: {exc}") \
            from None
    client = client_store.get_client(db, client_id) if isinstance(client_id, str) else None
    if client is None or client["revoked_at"] is not None:
        raise OAuthError(401, "invalid_client", f"iss {client_id!r} is no registered, "
                                                "unrevoked FHIR client")
    if form.get("client_id") not in (None, client_id):
        raise OAuthError(401, "invalid_client", "client_id differs from the assertion's iss")
    claims = _verified_claims(assertion, client, token_url, now)
    requested = (form.get("scope") or "").split()
    if not requested:
        raise OAuthError(400, "invalid_scope", "scope is missing; ask for system scopes "
                         "within the grant: " + " ".join(client["scopes"]))
    try:
        parse_scopes(requested, resource_types=resource_types)
    except InvalidInput as exc:
        raise OAuthError(400, "invalid_scope", str(exc)) from None
    granted: Grant = parse_scopes(client["scopes"], resource_types=resource_types)
    outside = [s for s in requested if not granted.covers(
        parse_scopes([s], resource_types=resource_types))]
    if outside:
        raise OAuthError(400, "invalid_scope", f"{', '.join(outside)} is outside this client's "
                         "grant: " + " ".join(client["scopes"]))
    secret = ACCESS_TOKEN_PREFIX + new_secret()
    with write_transaction(db):
        if not client_store.use_jti(db, client_id=client_id, jti=claims["jti"],
                                    expires_unix=float(claims["exp"]) + CLOCK_LEEWAY_S,
                                    now_unix=now):
            raise OAuthError(401, "invalid_client", f"jti {claims['jti']!r} was used before: "
                                                    "an assertion is good for one token")
        client_store.add_access_token(db, token_hash=secret_hash(secret), client_id=client_id,
                                      scopes=requested, issued_unix=now,
                                      expires_unix=now + lifetime_s)
    return {"access_token": secret, "token_type": "bearer", "expires_in": int(lifetime_s),
            "scope": " ".join(requested)}
