"""The recording path: samples written per second by the recorder (blocks of 100 ms at 100 Hz
into a real SQLite file, as :class:`app.sessions.recorder.PendingWrites` writes them), and the
export of a 30-minute session (180 001 samples) over HTTP per format (targets from issue 15:
CSV <= 1.5 s, JSON <= 3 s, Parquet <= 1.5 s end to end). A console is served from this process
without the controller; the exports are encoded in their own processes as always."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from app.bench import Timing

ROWS = 180_001
TARGETS_S = {"csv": 1.5, "json": 3.0, "parquet": 1.5}


def run(*, quick: bool) -> list[Timing]:
    rows = 18_001 if quick else ROWS
    with tempfile.TemporaryDirectory(prefix="rehab-bench-recording-") as folder:
        path = Path(folder) / "console.db"
        timings = [recorder_writes(path, 6_000 if quick else 60_000)]
        timings += _exports(path, rows, quick)
    return timings


def _session(storage) -> tuple[int, int, int]:
    from app.storage import patients, prescriptions, sessions
    db = storage.connect()
    patient = patients.create_patient(db, {"mrn": f"B-{time.time_ns()}", "name": "Bench",
                                           "side": "right"})
    rom = patients.add_rom_version(db, patient["id"], robot="exo6", joints={},
                                   max_velocity_deg_s=20, max_acceleration_deg_s2=40,
                                   created_by="bench")
    rx = prescriptions.create_prescription(
        db, patient_id=patient["id"], robot="exo6", exercise="elbow_lift", parameters={},
        rom_profile_id=rom["id"], rom={}, segments_m={}, plan={}, notes=None, created_by="bench")
    sid = sessions.create_session(db, prescription_id=rx["id"], patient_id=patient["id"],
                                  driver="twin", realtime=False, created_by="bench")["id"]
    db.conn.commit()
    db.close()
    return sid, patient["id"], rx["id"]


def _blocks(rows: int, per_block: int):
    from app.motion.samples import CHANNEL_NAMES, SampleBlock
    for k0 in range(0, rows, per_block):
        k = np.arange(k0, min(rows, k0 + per_block))
        t = k * 0.01
        q = 0.8 + 0.6 * np.sin(0.3 * t[:, None] + np.arange(6))
        yield SampleBlock(k0, t, np.ones(k.size, np.uint8),
                          {name: q + i for i, name in enumerate(CHANNEL_NAMES)})


def recorder_writes(path: Path | str, samples: int) -> Timing:
    """Samples written per second by the recorder into the database ``path`` (a SQLite file
    or a PostgreSQL URL)."""
    from app.sessions.recorder import PendingWrites
    from app.storage import Storage
    storage = Storage(path)
    storage.migrate()
    sid = _session(storage)[0]
    db = storage.connect()
    pending = PendingWrites()
    start = time.perf_counter()
    for block in _blocks(samples, 10):          # one flush per 100 ms of samples
        pending.add_samples(sid, block)
        pending.write(db)
    elapsed = time.perf_counter() - start
    db.close()
    return Timing("recording", "recorder writes (10-sample flushes)", samples, "sample",
                  elapsed / samples)


def _exports(path: Path, rows: int, quick: bool) -> list[Timing]:
    import httpx

    from app.api.embedded import serve_in_thread
    from app.api.settings import Settings
    from app.bench.clinician import bench_token
    from app.storage import Storage
    from app.storage import samples as sample_store
    storage = Storage(path)
    sid = _session(storage)[0]
    db = storage.connect()
    sample_store.append_blocks(db, sid, list(_blocks(rows, 6_000)))
    token = bench_token(db)
    db.conn.commit()
    db.close()
    server = serve_in_thread(Settings(db_path=path, start_controller=False, start_viewer=False))
    timings = []
    try:
        client = httpx.Client(base_url=server.url, timeout=600,
                              headers={"Authorization": f"Bearer {token}"})
        for fmt in ("csv", "json", "parquet"):
            best, size = float("inf"), 0
            for _ in range(1 if quick else 3):
                start = time.perf_counter()
                reply = client.get(f"/api/v1/sessions/{sid}/samples", params={"format": fmt})
                reply.raise_for_status()
                best, size = min(best, time.perf_counter() - start), len(reply.content)
            timings.append(Timing("recording", f"export {fmt}, {rows} rows "
                                  f"({size / 1e6:.0f} MB, {best:.2f} s)", rows, "row",
                                  best / rows, None if quick else TARGETS_S[fmt] / ROWS))
        client.close()
    finally:
        server.stop()
    return timings
