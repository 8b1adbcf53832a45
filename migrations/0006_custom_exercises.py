"""0006: a patient's custom exercises (from motion capture, or composed from postures).

Each save is a new row: ``version`` counts the saves of one ``name`` for one patient, and
triggers abort any UPDATE or DELETE, so a prescription's exercise never changes under it. A row
keeps what it was made from: the source (``mocap`` file name and SHA-256, or ``composed``), the
marker map, the captured anatomical angles, the fitted segment lengths, and the keyframes
(anatomical degrees) the planner takes.
"""

STATEMENTS = [
    """
    CREATE TABLE custom_exercises (
        id INTEGER PRIMARY KEY,
        patient_id INTEGER NOT NULL REFERENCES patients(id),
        name TEXT NOT NULL,
        version INTEGER NOT NULL CHECK (version >= 1),
        robot TEXT NOT NULL,
        source_kind TEXT NOT NULL,
        source_name TEXT,
        source_sha256 TEXT,
        marker_map TEXT CHECK (marker_map IS NULL OR json_valid(marker_map)),
        segments_m TEXT CHECK (segments_m IS NULL OR json_valid(segments_m)),
        captured TEXT CHECK (captured IS NULL OR json_valid(captured)),
        keyframes TEXT NOT NULL CHECK (json_valid(keyframes)),
        created_by TEXT NOT NULL,
        created_at TEXT NOT NULL,
        UNIQUE (patient_id, name, version)
    )""",
    "CREATE INDEX custom_exercises_patient ON custom_exercises(patient_id)",
    """
    CREATE TRIGGER custom_exercises_no_update BEFORE UPDATE ON custom_exercises
    BEGIN SELECT RAISE(ABORT, 'custom exercise versions are immutable; save a new version'); END
    """,
    """
    CREATE TRIGGER custom_exercises_no_delete BEFORE DELETE ON custom_exercises
    BEGIN SELECT RAISE(ABORT, 'custom exercise versions are immutable'); END
    """,
]


def migrate(db) -> None:
    for statement in STATEMENTS:
        db.execute(statement)
