"""A finished 30-minute session (180 001 samples at 100 Hz) stored as the recorder stores it
(binary blocks, through ``append_blocks``), in a second or so instead of a 30-minute run."""

import numpy as np

from app.motion.samples import CHANNEL_NAMES, PHASES, SampleBlock
from app.storage import samples as sample_store
from app.storage import sessions as store

ROWS = 180_001                      # 30 minutes at 100 Hz, both ends included
BLOCK = 6_000                       # one minute a block


def seed_long_session(storage, *, patient_id: int, prescription_id: int,
                      rows: int = ROWS) -> int:
    db = storage.connect()
    try:
        sid = store.create_session(db, prescription_id=prescription_id, patient_id=patient_id,
                                   driver="twin", realtime=False, created_by="test")["id"]
        blocks = []
        for k0 in range(0, rows, BLOCK):
            k = np.arange(k0, min(rows, k0 + BLOCK))
            t = k * 0.01
            q = np.radians(50) + 0.6 * np.sin(0.3 * t[:, None] + np.arange(6))
            tau = 0.5 * np.cos(0.3 * t[:, None] + np.arange(6))
            values = {name: (tau if name.startswith("tau") else q) for name in CHANNEL_NAMES}
            blocks.append(SampleBlock(k0, t, np.full(k.size, PHASES.index("motion"), np.uint8),
                                      values))
        sample_store.append_blocks(db, sid, blocks)
        store.update_session(db, sid, status="completed")
        db.conn.commit()
        assert store.count_samples(db, sid) == rows
    finally:
        db.close()
    return sid
