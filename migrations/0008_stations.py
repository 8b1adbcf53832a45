"""0008: stations. Several consoles (stations) may share one database (PostgreSQL).

``sessions.station`` is the station that runs the session (only it controls the motion; any
station reads it); ``audit_log.station`` the station whose console wrote the row. Rows written
before this migration keep NULL there: they were written by the one console that owned the file
(its start-up recovery still takes them as its own). Adding a column updates no row, so the
audit log's append-only triggers are untouched. ``patients.revision`` counts the saves of a
patient record (1 for every existing one): the ETag of ``GET/PATCH /patients/{pid}``, checked
by a conditional UPDATE, so two stations editing one record cannot lose an update.

On PostgreSQL the sample blocks also get a BRIN index on (session_id, t0_s): blocks are
appended in time order, so a few hundred bytes index millions of rows for time windows.
"""

STATEMENTS = [
    "ALTER TABLE sessions ADD COLUMN station TEXT",
    "CREATE INDEX sessions_station_status ON sessions(station, status)",
    "ALTER TABLE audit_log ADD COLUMN station TEXT",
    "ALTER TABLE patients ADD COLUMN revision INTEGER NOT NULL DEFAULT 1 CHECK (revision >= 1)",
]
POSTGRES_ONLY = [
    "CREATE INDEX sample_blocks_time ON sample_blocks USING brin (session_id, t0_s)",
]


def migrate(db) -> None:
    for statement in STATEMENTS:
        db.execute(statement)
    if getattr(db, "dialect", "sqlite") == "postgresql":
        for statement in POSTGRES_ONLY:
            db.execute(statement)
