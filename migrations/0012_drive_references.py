"""0012: drive references, per station and axis (numbered 0012: 0009-0011 belong to other
branches; the migration set allows gaps).

Each row is one event of one axis (``station``, ``robot``, ``joint``, its CANopen node): the
axis referenced (``referenced`` 1: how, ``method`` ``confirmed_pose`` or ``homing`` with the
CiA 402 ``homing_method``; the pose ``q_ref_rad``; the resulting ``zero_offset_counts``; the
``power_marker`` written into the drive's RAM then, which tells a later start-up whether the
drive has kept its power since) or its reference lost (``referenced`` 0, ``reason``: the drive
lost power, a marker that does not match). Rows are appended, never changed: an axis's state is
its newest row.
"""

STATEMENTS = [
    """
    CREATE TABLE drive_references (
        id INTEGER PRIMARY KEY,
        station TEXT NOT NULL,
        robot TEXT NOT NULL,
        joint TEXT NOT NULL,
        node_id INTEGER NOT NULL,
        referenced INTEGER NOT NULL CHECK (referenced IN (0, 1)),
        method TEXT CHECK (method IS NULL OR method IN ('confirmed_pose', 'homing')),
        homing_method INTEGER,
        q_ref_rad REAL,
        zero_offset_counts BIGINT,
        power_marker BIGINT,
        reason TEXT,
        by_whom TEXT,
        at TEXT NOT NULL,
        CHECK (referenced = 0 OR (method IS NOT NULL AND zero_offset_counts IS NOT NULL))
    )""",
    "CREATE INDEX drive_references_axis ON drive_references(station, robot, joint, id)",
]


def migrate(db) -> None:
    for statement in STATEMENTS:
        db.execute(statement)
