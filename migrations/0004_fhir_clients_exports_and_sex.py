"""0004: SMART backend-services clients, their access tokens and used assertion ids, Bulk Data
export jobs, and the patient's optional ``sex`` (FHIR ``Patient.gender``).

Existing databases convert in place: ``patients`` gains a nullable ``sex`` column (every
existing patient reads as unknown-to-the-record, NULL, never a guessed value) and the new
tables start empty. ``fhir_assertion_jtis`` keeps each accepted assertion's ``jti`` until the
assertion expires, so a replay inside its lifetime is refused; ``fhir_access_tokens`` keeps only
token hashes.
"""

STATEMENTS = [
    """
    ALTER TABLE patients ADD COLUMN sex TEXT
        CHECK (sex IS NULL OR sex IN ('female', 'male', 'other', 'unknown'))""",
    """
    CREATE TABLE fhir_clients (
        id INTEGER PRIMARY KEY,
        client_id TEXT NOT NULL UNIQUE,
        name TEXT NOT NULL UNIQUE,
        jwks_url TEXT,
        jwks TEXT CHECK (jwks IS NULL OR json_valid(jwks)),
        scopes TEXT NOT NULL CHECK (json_valid(scopes)),
        created_by TEXT NOT NULL,
        created_at TEXT NOT NULL,
        revoked_at TEXT,
        CHECK ((jwks_url IS NULL) <> (jwks IS NULL))
    )""",
    """
    CREATE TABLE fhir_assertion_jtis (
        client_id TEXT NOT NULL,
        jti TEXT NOT NULL,
        expires_unix REAL NOT NULL,
        PRIMARY KEY (client_id, jti)
    ) WITHOUT ROWID""",
    """
    CREATE TABLE fhir_access_tokens (
        id INTEGER PRIMARY KEY,
        token_hash TEXT NOT NULL UNIQUE,
        client_id TEXT NOT NULL REFERENCES fhir_clients(client_id),
        scopes TEXT NOT NULL CHECK (json_valid(scopes)),
        issued_unix REAL NOT NULL,
        expires_unix REAL NOT NULL
    )""",
    "CREATE INDEX fhir_access_tokens_expiry ON fhir_access_tokens(expires_unix)",
    """
    CREATE TABLE fhir_exports (
        id TEXT PRIMARY KEY,
        level TEXT NOT NULL CHECK (level IN ('system', 'patient')),
        types TEXT NOT NULL CHECK (json_valid(types)),
        since TEXT,
        request_url TEXT NOT NULL,
        base_url TEXT NOT NULL,
        owner TEXT NOT NULL,
        status TEXT NOT NULL CHECK (status IN ('in-progress', 'completed', 'failed')),
        progress TEXT NOT NULL DEFAULT '',
        transaction_time TEXT NOT NULL,
        output TEXT CHECK (output IS NULL OR json_valid(output)),
        error TEXT,
        finished_unix REAL,
        expires_unix REAL
    )""",
]


def migrate(db) -> None:
    for statement in STATEMENTS:
        db.execute(statement)
