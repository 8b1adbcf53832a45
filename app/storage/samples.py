"""A session's recorded samples, stored as blocks of binary float arrays (``sample_blocks``).

One row per block of consecutive samples ``k0 .. k0 + n - 1``: ``t_s`` (n float64), ``phase``
(n uint8 codes into the row's ``phases`` names), and ``data``: every channel of the row's
``channels`` list, (channels, n, dof) float64, little-endian, C order; SI units
(:mod:`app.motion.samples`). A non-finite value is stored as NaN (what a stored null meant
before migration 0005). Blocks of a session never overlap; a block that could not be saved
leaves a gap in k (and a ``recording_lost`` safety event, :mod:`app.sessions.recorder`).
``t0_s`` and ``t1_s`` (first and last t_s) let a window be read without decoding the rest.
``mode`` (n uint8 codes into the row's ``modes`` names, migration 0010) is the interaction mode
in effect per sample; NULL in a block stored before it: every sample passive. A channel a block
lacks (stored before it existed) reads as that channel's ``fill``
(:func:`app.motion.samples.filled`).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator

import numpy as np

from app.exceptions import InvalidInput
from app.motion.samples import CHANNEL_NAMES, MODES, PHASES, SampleBlock, filled
from app.storage.database import write_transaction

FLOAT = np.dtype("<f8")
READ_BATCH = 512                  # blocks per query when reading a session
_COLUMNS = "k0, n, dof, channels, phases, t_s, phase, data, modes, mode"


def encode(block: SampleBlock) -> tuple:
    """(k0, n, dof, t0_s, t1_s, channels, phases, t_s, phase, data, modes, mode) of a block."""
    names = tuple(block.values)
    data = np.stack([np.asarray(block.values[name], dtype=FLOAT) for name in names])
    data = np.where(np.isfinite(data), data, np.nan).astype(FLOAT)
    t_s = np.asarray(block.t_s, dtype=FLOAT)
    return (int(block.k0), block.n, block.dof, float(t_s[0]), float(t_s[-1]),
            json.dumps(names), json.dumps(list(block.phases)), t_s.tobytes(),
            np.asarray(block.phase, dtype=np.uint8).tobytes(), data.tobytes(),
            json.dumps(list(MODES)), np.asarray(block.mode, dtype=np.uint8).tobytes())


def decode(k0, n, dof, channels, phases, t_s, phase, data, modes=None,
           mode=None) -> SampleBlock:
    names = json.loads(channels)
    values = np.frombuffer(data, dtype=FLOAT).reshape(len(names), n, dof)
    codes = None
    if mode is not None:              # stored names onto MODES (an unknown one fails loudly)
        remap = np.array([MODES.index(name) for name in json.loads(modes)], dtype=np.uint8)
        codes = remap[np.frombuffer(mode, dtype=np.uint8)]
    return SampleBlock(int(k0), np.frombuffer(t_s, dtype=FLOAT),
                       np.frombuffer(phase, dtype=np.uint8),
                       filled({name: values[i] for i, name in enumerate(names)}, n, dof),
                       tuple(json.loads(phases)), codes)


def next_k(db, sid: int) -> int:
    """The k the session's next sample gets (0 when none is stored)."""
    row = db.execute("SELECT max(k0 + n) FROM sample_blocks WHERE session_id = ?",
                     (sid,)).fetchone()
    return 0 if row[0] is None else int(row[0])


def append_blocks(db, sid: int, blocks: Iterable[SampleBlock]) -> int:
    """Store blocks (in k order, after every stored one) in one transaction; how many samples.
    Consecutive blocks are merged, so a flush of many small messages is one row."""
    blocks = [b for b in blocks if b.n]
    if not blocks:
        return 0
    with write_transaction(db):          # the lock first: the k check holds until the commit
        after = next_k(db, sid)
        rows = []
        for run in _contiguous(blocks):
            if not run[0].k0 >= after:
                raise InvalidInput("samples.k", run[0].k0,
                                   f"k >= {after} (session {sid} has samples up to {after - 1})")
            merged = run[0] if len(run) == 1 else SampleBlock.concatenate(run, run[0].dof)
            rows.append((sid, *encode(merged)))
            after = merged.k0 + merged.n
        db.conn.executemany("INSERT INTO sample_blocks (session_id, k0, n, dof, t0_s, t1_s, "
                            "channels, phases, t_s, phase, data, modes, mode) VALUES "
                            "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
    return sum(b.n for b in blocks)


def _contiguous(blocks: list[SampleBlock]) -> list[list[SampleBlock]]:
    runs: list[list[SampleBlock]] = []
    for block in blocks:
        last = runs[-1][-1] if runs else None
        if (last is not None and block.k0 == last.k0 + last.n and block.dof == last.dof
                and tuple(block.values) == tuple(last.values)):
            runs[-1].append(block)
        else:
            runs.append([block])
    return runs


def iter_blocks(db, sid: int, *, k_last: int | None = None, start_s: float | None = None,
                end_s: float | None = None, batch: int = READ_BATCH) -> Iterator[SampleBlock]:
    """The session's blocks in k order: up to sample ``k_last``, and only those with a sample
    in [start_s, end_s] (the blocks whole: the caller cuts them)."""
    where, params = ["session_id = ?"], [sid]
    if k_last is not None:
        where.append("k0 <= ?")
        params.append(k_last)
    if start_s is not None:
        where.append("t1_s >= ?")
        params.append(start_s)
    if end_s is not None:
        where.append("t0_s <= ?")
        params.append(end_s)
    last = -1
    while True:
        rows = db.execute(f"SELECT {_COLUMNS} FROM sample_blocks WHERE {' AND '.join(where)} "
                          "AND k0 > ? ORDER BY k0 LIMIT ?", (*params, last, batch)).fetchall()
        for row in rows:
            block = decode(*row)
            if k_last is not None and block.k0 + block.n - 1 > k_last:
                block = block.head(k_last - block.k0 + 1)
            yield block
        if len(rows) < batch:
            return
        last = rows[-1][0]


def read_samples(db, sid: int, dof: int) -> SampleBlock:
    """All the session's samples as one block (k of the first; gaps in k are not kept)."""
    return SampleBlock.concatenate(list(iter_blocks(db, sid)), dof)


def count_samples(db, sid: int) -> int:
    return db.execute("SELECT coalesce(sum(n), 0) FROM sample_blocks WHERE session_id = ?",
                      (sid,)).fetchone()[0]


def last_k(db, sid: int) -> int:
    """The last stored k (-1: none)."""
    return next_k(db, sid) - 1


# -- rows: a sample at a time (tests, small tools) -------------------------------------------
def append_samples(db, sid: int, rows: Iterable[tuple]) -> int:
    """Store rows ``(k, t_s, phase, q, q_cmd, qd, qd_cmd, tau_motor, tau_interaction, …)``
    (arrays as lists in :data:`CHANNEL_NAMES` order, phase a name; channels left off at their
    fill, the mode passive) in one transaction, as blocks of consecutive k; how many."""
    rows = list(rows)
    if not rows:
        return 0
    blocks, start = [], 0
    for i in range(1, len(rows) + 1):
        if i == len(rows) or int(rows[i][0]) != int(rows[i - 1][0]) + 1:
            blocks.append(_rows_block(rows[start:i]))
            start = i
    return append_blocks(db, sid, blocks)


def _rows_block(rows: list[tuple]) -> SampleBlock:
    phases = list(PHASES)
    for row in rows:
        if str(row[2]) not in phases:
            phases.append(str(row[2]))
    given = CHANNEL_NAMES[:len(rows[0]) - 3]
    values = {name: np.array([[np.nan if v is None else v for v in row[3 + i]] for row in rows],
                             dtype=float) for i, name in enumerate(given)}
    return SampleBlock(int(rows[0][0]), np.array([float(r[1]) for r in rows]),
                       np.array([phases.index(str(r[2])) for r in rows], dtype=np.uint8),
                       filled(values, len(rows), len(rows[0][3])), tuple(phases))


def iter_samples(db, sid: int) -> Iterator[dict]:
    """The session's samples in k order as dicts ``{k, t_s, phase, mode, <channel>: list}``
    (SI; a non-finite value as None)."""
    for block in iter_blocks(db, sid):
        names, modes = block.phase_names(), block.mode_names()
        lists = {name: [[None if v != v else v for v in row] for row in values.tolist()]
                 for name, values in block.values.items()}
        for i in range(block.n):
            yield {"k": block.k0 + i, "t_s": float(block.t_s[i]), "phase": str(names[i]),
                   "mode": str(modes[i]),
                   **{name: rows[i] for name, rows in lists.items()}}
