"""0010: the interaction mode per recorded sample.

``sample_blocks.mode`` holds one uint8 code per sample into the row's ``modes`` names (JSON:
passive, transparent, assist, resist): the control in effect at that sample (passive wherever
the robot is position-controlled). Both NULL in a block stored before this migration: every
session recorded then ran passive, so a NULL reads as passive for every sample. The new
channels (``tau_cmd``, ``assistance``, ``tau_patient``) need no column: a block lists its own
channels, and one stored before them reads them at their fill value (app/motion/samples.py).
Adding columns updates no row. Plain SQL (``BLOB`` is ``BYTEA`` on PostgreSQL).
"""

STATEMENTS = [
    "ALTER TABLE sample_blocks ADD COLUMN modes TEXT CHECK (modes IS NULL OR json_valid(modes))",
    "ALTER TABLE sample_blocks ADD COLUMN mode BLOB",
]


def migrate(db) -> None:
    for statement in STATEMENTS:
        db.execute(statement)
