"""Password hashing (argon2id, argon2-cffi's defaults) and the secrets the console hands out."""

from __future__ import annotations

import hashlib
import secrets

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError

from app.exceptions import InvalidInput

MIN_PASSWORD_LENGTH = 10
MAX_PASSWORD_LENGTH = 1024
TOKEN_PREFIX = "rehab_"
_hasher = PasswordHasher()              # argon2id; time_cost 3, memory 64 MiB, parallelism 4
_DUMMY_HASH = _hasher.hash("not a password of anyone")


def check_password(password: str, field: str = "password") -> str:
    if not isinstance(password, str) or not MIN_PASSWORD_LENGTH <= len(password) \
            <= MAX_PASSWORD_LENGTH:
        raise InvalidInput(field, f"{len(password) if isinstance(password, str) else '?'} "
                           "characters", f"{MIN_PASSWORD_LENGTH} to {MAX_PASSWORD_LENGTH} "
                           "characters")
    return password


def hash_password(password: str) -> str:
    return _hasher.hash(check_password(password))


def verify_password(password_hash: str | None, password: str) -> bool:
    """True when ``password`` matches; an unknown user (None) costs the same time."""
    try:
        return _hasher.verify(password_hash or _DUMMY_HASH, password) and password_hash is not None
    except (VerificationError, InvalidHashError):
        return False


def new_bearer_token() -> str:
    return TOKEN_PREFIX + secrets.token_urlsafe(32)


def new_secret() -> str:
    """A random value for a cookie or a CSRF token (256 bits)."""
    return secrets.token_urlsafe(32)


def new_one_time_password() -> str:
    return secrets.token_urlsafe(15)


def secret_hash(value: str) -> str:
    """What is stored for a token or a cookie: SHA-256 (they are random, so no stretching)."""
    return hashlib.sha256(value.encode("utf-8", "surrogatepass")).hexdigest()
