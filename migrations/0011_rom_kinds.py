"""0011: active and passive ROM apart, and ROM proposals awaiting the clinician.

``rom_profiles.kind`` says who moved the arm when the range was measured: ``passive`` (the
clinician; the range that bounds every motion) or ``active`` (the patient's own). Every version
saved before this migration was the one bounding motion: they read ``passive``. Versions of
both kinds share one version count per patient and robot. Adding a column updates no row, so
the versions' never-updated triggers are untouched.

``rom_proposals`` holds what a ROM assessment proposes (a ``PUT /rom`` document, and per joint
what was reached) until the clinician confirms it: ``rom_profile_id`` is then the version the
confirmation saved (NULL while only proposed).
"""

STATEMENTS = [
    "ALTER TABLE rom_profiles ADD COLUMN kind TEXT NOT NULL DEFAULT 'passive' "
    "CHECK (kind IN ('passive', 'active'))",
    """
    CREATE TABLE rom_proposals (
        id INTEGER PRIMARY KEY,
        patient_id INTEGER NOT NULL REFERENCES patients(id),
        robot TEXT NOT NULL,
        kind TEXT NOT NULL CHECK (kind IN ('passive', 'active')),
        source TEXT NOT NULL,
        session_id INTEGER REFERENCES sessions(id),
        document TEXT NOT NULL CHECK (json_valid(document)),
        reached TEXT NOT NULL CHECK (json_valid(reached)),
        created_by TEXT NOT NULL,
        created_at TEXT NOT NULL,
        rom_profile_id INTEGER REFERENCES rom_profiles(id),
        confirmed_by TEXT,
        confirmed_at TEXT
    )""",
    "CREATE INDEX rom_proposals_patient ON rom_proposals(patient_id)",
]


def migrate(db) -> None:
    for statement in STATEMENTS:
        db.execute(statement)
