"""0005: samples as blocks of binary float arrays; session timestamps in one format.

``samples`` held one row per sample with a JSON text per array (a 30-minute session: 180 001
rows, about 130 MB). ``sample_blocks`` holds one row per block of consecutive samples: ``t_s``
(float64), ``phase`` (uint8 codes into the row's ``phases`` names), ``data`` (every channel of
``channels``, (channels, n, dof) float64, little-endian); the format of app/storage/samples.py,
written out here so that this migration never changes with the code. Every stored sample is
converted without loss: each JSON number is the float64 it was written from (bit for bit), a
stored null (a non-finite value) becomes NaN; a run of consecutive k becomes blocks of at most
BLOCK samples. Then ``samples`` is dropped.

Session ``started_at`` / ``ended_at`` written by the recorder as ``…T…:SS.mmmZ`` are rewritten
in the format of every other timestamp (``…T…:SS.mmm000+00:00``, the same instant).
"""

import json

import numpy as np

BLOCK = 1000
CHANNELS = ("q", "q_cmd", "qd", "qd_cmd", "tau_motor", "tau_interaction")
PHASES = ("approach", "motion", "stop", "back_off")

STATEMENTS = [
    """
    CREATE TABLE sample_blocks (
        id INTEGER PRIMARY KEY,
        session_id INTEGER NOT NULL REFERENCES sessions(id),
        k0 INTEGER NOT NULL CHECK (k0 >= 0),
        n INTEGER NOT NULL CHECK (n >= 1),
        dof INTEGER NOT NULL CHECK (dof >= 1),
        t0_s REAL NOT NULL,
        t1_s REAL NOT NULL,
        channels TEXT NOT NULL CHECK (json_valid(channels)),
        phases TEXT NOT NULL CHECK (json_valid(phases)),
        t_s BLOB NOT NULL,
        phase BLOB NOT NULL,
        data BLOB NOT NULL,
        UNIQUE (session_id, k0)
    )""",
]


def _block(sid, rows):
    phases = list(PHASES)
    for row in rows:
        if row[2] not in phases:
            phases.append(row[2])
    arrays = [np.array([[np.nan if v is None else v for v in json.loads(row[3 + i])]
                        for row in rows], dtype="<f8") for i in range(len(CHANNELS))]
    t_s = np.array([row[1] for row in rows], dtype="<f8")
    return (sid, rows[0][0], len(rows), arrays[0].shape[1], float(t_s[0]), float(t_s[-1]),
            json.dumps(list(CHANNELS)), json.dumps(phases), t_s.tobytes(),
            np.array([phases.index(row[2]) for row in rows], dtype=np.uint8).tobytes(),
            np.stack(arrays).tobytes())


def _runs(rows):
    """Consecutive k with one dof, at most BLOCK long."""
    run = []
    for row in rows:
        if run and (row[0] != run[-1][0] + 1 or len(run) >= BLOCK
                    or len(json.loads(row[3])) != len(json.loads(run[-1][3]))):
            yield run
            run = []
        run.append(row)
    if run:
        yield run


def migrate(db) -> None:
    for statement in STATEMENTS:
        db.execute(statement)
    sessions = [r[0] for r in db.execute("SELECT DISTINCT session_id FROM samples ORDER BY 1")]
    for sid in sessions:
        rows = db.execute("SELECT k, t_s, phase, q, q_cmd, qd, qd_cmd, tau_motor, "
                          "tau_interaction FROM samples WHERE session_id = ? ORDER BY k",
                          (sid,)).fetchall()
        db.conn.executemany("INSERT INTO sample_blocks (session_id, k0, n, dof, t0_s, t1_s, "
                            "channels, phases, t_s, phase, data) VALUES "
                            "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            [_block(sid, run) for run in _runs(rows)])
    db.execute("DROP TABLE samples")
    for column in ("started_at", "ended_at"):
        db.execute(f"UPDATE sessions SET {column} = substr({column}, 1, 23) || '000+00:00' "
                   f"WHERE {column} GLOB '????-??-??T??:??:??.???Z'")
