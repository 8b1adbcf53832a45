"""Migration 0005 converts a database made by the schema before it (every migration below 0005
that exists) without loss: each sample's floats bit for bit, a stored null as NaN, phases and
k as they were; the recorder's old timestamps in the one format, the same instant."""

import datetime
import json

import numpy as np
from sqlite_utils import Migrations

from app.motion.samples import CHANNEL_NAMES
from app.storage import Storage
from app.storage import samples as sample_store
from app.storage.schema import MIGRATION_SET, migration_set
from tests.storage_fixtures import session_in_first_schema


def _previous_schema(path) -> Storage:
    """The file as the console made it before 0005: the same migrations, under the same set
    name, so that ``Storage.migrate`` then applies only what is new."""
    storage = Storage(path)
    before = Migrations(MIGRATION_SET)
    for migration in migration_set()._migrations:
        if int(migration.name[:4]) < 5:
            before(name=migration.name)(migration.fn)
    db = storage.connect()
    before.apply(db)
    db.close()
    return storage


def _old_rows(rng, n: int, gap_at: int) -> list[tuple]:
    """Rows as the old ``append_samples`` wrote them: k, t_s, phase, one JSON text per array
    (json.dumps of the floats, null for a non-finite value); k jumps once at ``gap_at``."""
    rows = []
    for i in range(n):
        k = i if i < gap_at else i + 5
        arrays = rng.normal(0, 1.3, size=(6, 6)) * 10.0 ** rng.integers(-12, 4, size=(6, 6))
        texts = [json.dumps(a.tolist()) for a in arrays]
        if i == 3:
            texts[0] = json.dumps([None, *arrays[0, 1:].tolist()])
        rows.append((k, k * 0.01 + rng.uniform(0, 1e-3),
                     ("approach", "motion", "stop", "run")[i % 4], *texts))
    return rows


def test_samples_of_the_previous_schema_convert_bit_for_bit(tmp_path, rng):
    storage = _previous_schema(tmp_path / "old.db")
    db = storage.connect()
    sid = session_in_first_schema(db)["id"]
    other = session_in_first_schema(db, mrn="S-2")["id"]
    rows = _old_rows(rng, 2345, gap_at=1500)
    db.conn.executemany("INSERT INTO samples VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                        [(sid, *r) for r in rows] + [(other, *rows[0])])
    db.execute("UPDATE sessions SET started_at = '2026-12-17T09:30:01.250Z', ended_at = "
               "'2026-12-17T09:31:00.004Z' WHERE id = ?", (sid,))
    db.conn.commit()
    db.close()

    assert storage.migrate()[0] == "0005_sample_blocks"            # and any later ones
    db = storage.connect()
    assert "samples" not in db.table_names()
    block = sample_store.read_samples(db, sid, 6)
    assert block.n == len(rows) and sample_store.count_samples(db, other) == 1
    stored = list(sample_store.iter_blocks(db, sid))
    assert [int(k) for b in stored for k in b.k] == [r[0] for r in rows]     # the gap kept
    assert np.array_equal(block.t_s.view(np.uint64),
                          np.array([r[1] for r in rows]).view(np.uint64))
    assert block.phase_names().tolist() == [r[2] for r in rows]
    for i, name in enumerate(CHANNEL_NAMES[:6]):      # the channels of 0005's time
        old = np.array([[np.nan if v is None else v for v in json.loads(r[3 + i])]
                        for r in rows])
        assert np.array_equal(block.values[name].view(np.uint64), old.view(np.uint64)), name
    assert np.isnan(block.values["q"][3, 0])
    started, ended = db.execute("SELECT started_at, ended_at FROM sessions WHERE id = ?",
                                (sid,)).fetchone()
    assert started == "2026-12-17T09:30:01.250000+00:00"
    assert datetime.datetime.fromisoformat(ended) == datetime.datetime(
        2026, 12, 17, 9, 31, 0, 4000, tzinfo=datetime.UTC)
