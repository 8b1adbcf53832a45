"""A session's recorded samples as JSON, CSV or Parquet, encoded in a process of its own.

Why a process: a 30-minute session is 180 001 rows, about 130 MB of JSON. Encoding it in the
server held the GIL for seconds (an e-stop took 11 s and a live session was aborted by its missed
heartbeat). Here the server only relays bytes (:func:`open_export`); the encoder runs niced
(``python -m app.api.sample_export DB SESSION FORMAT [START_S END_S EVERY_N]``, output on stdout,
``-`` for a bound not given), reads the stored blocks a batch at a time up to the last sample
stored when it starts (so the columns of a live session agree), and at most
``settings.sample_exports_max`` run at once. Memory is bounded by a batch, whatever the length.

Numbers are formatted by Arrow's CSV writer (C++, shortest round-trip text, about ten times
``json.dumps``), for the JSON too: a batch's values as CSV lines become JSON rows by a byte
replacement; a batch holding a non-finite value is formatted in Python (it becomes null).

The documents (column names from :data:`app.motion.samples.CHANNELS`, the one converter to
degrees): JSON ``{session_id, joints, window, k, t_s, phase, mode, q_deg, q_cmd_deg, qd_deg_s,
qd_cmd_deg_s, tau_motor_nm, tau_interaction_nm, tau_cmd_nm, assistance, tau_patient_nm,
anatomical_deg}``; CSV and Parquet with the columns ``k, t_s, phase``, one per channel and
joint, ``q_deg[<joint>]``, then ``mode`` (last, so the older columns keep their places); a
non-finite value is JSON null, an empty CSV field, a Parquet null. The window: samples with start_s <= t_s <=
end_s, then every n-th of them (the first included).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import io
import json
import math
import os
import subprocess
import sys
import tempfile
from typing import NamedTuple
from collections.abc import AsyncIterator, Callable

import numpy as np

from app.motion.samples import CHANNELS, SampleBlock, edge_values

BATCH_BLOCKS = 256           # stored blocks per read: a few thousand samples
RELAY_BYTES = 1 << 20        # bytes per relayed piece
CSV_PIECE_ROWS = 16_384      # rows a CSV formatting thread takes at a time
EXPORT_NICE = 10             # behind the server's event loop and heartbeat for the CPU
FORMATS = ("json", "csv", "parquet")
MEDIA_TYPES = {"json": "application/json", "csv": "text/csv",
               "parquet": "application/vnd.apache.parquet"}
EVERY_N_MAX = 1_000_000


class ExportFailed(Exception):
    """The encoder process ended before it produced anything, with its reason."""


class Window(NamedTuple):
    """Which samples: t_s in [start_s, end_s] (None: unbounded), then every ``every_n``-th."""

    start_s: float | None = None
    end_s: float | None = None
    every_n: int = 1

    def args(self) -> list[str]:
        return ["-" if v is None else repr(v) for v in self]

    @classmethod
    def parse(cls, args: list[str]) -> Window:
        start, end, every = (args + ["-", "-", "1"])[:3]
        return cls(None if start == "-" else float(start), None if end == "-" else float(end),
                   int(every))


# -- the encoder (in its own process) -------------------------------------------------------------
class _Batches:
    """The session's samples in the window, as batches ``(k, SampleBlock)``; one pass each
    time it is iterated."""

    def __init__(self, db, sid: int, k_last: int, window: Window):
        self.db, self.sid, self.k_last, self.window = db, sid, k_last, window

    def __iter__(self):
        from app.storage import samples as sample_store
        w, seen, batch = self.window, 0, []
        blocks = sample_store.iter_blocks(self.db, self.sid, k_last=self.k_last,
                                          start_s=w.start_s, end_s=w.end_s)
        for block in blocks:
            batch.append(block)
            if len(batch) >= BATCH_BLOCKS:
                picked, seen = self._pick(batch, seen)
                if picked[0].size:
                    yield picked
                batch = []
        if batch:
            picked, seen = self._pick(batch, seen)
            if picked[0].size:
                yield picked

    def _pick(self, blocks: list[SampleBlock], seen: int):
        block = SampleBlock.concatenate(blocks, blocks[0].dof)
        w, t = self.window, block.t_s
        inside = np.ones(block.n, dtype=bool)
        if w.start_s is not None:
            inside &= t >= w.start_s
        if w.end_s is not None:
            inside &= t <= w.end_s
        order = seen + np.cumsum(inside) - 1           # index within the window
        keep = inside & (order % w.every_n == 0)
        seen += int(inside.sum())
        if keep.all():
            return (block.k, block), seen
        return block.select(keep), seen


def _csv_lines(columns: list[np.ndarray]) -> bytes:
    """Finite float columns (n,) each as CSV lines without header, by Arrow."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    out = io.BytesIO()
    table = pa.table({str(i): pa.array(c, type=pa.float64()) for i, c in enumerate(columns)})
    pacsv.write_csv(table, out, pacsv.WriteOptions(include_header=False))
    return out.getvalue()


def _json_rows(values: np.ndarray) -> str:
    """(n, dof) -> JSON rows, comma-separated; (n,) -> numbers; non-finite as null."""
    if not np.isfinite(values).all():
        rows = values.tolist()
        if values.ndim == 1:
            rows = [v if math.isfinite(v) else None for v in rows]
        else:
            rows = [[v if math.isfinite(v) else None for v in row] for row in rows]
        return json.dumps(rows, separators=(",", ":"))[1:-1]
    if values.ndim == 1:
        return _csv_lines([values]).rstrip(b"\n").replace(b"\n", b",").decode()
    text = _csv_lines(list(values.T)).rstrip(b"\n").replace(b"\n", b"],[")
    return "[" + text.decode() + "]"


def write_json(batches, sid: int, robot, window: Window, write: Callable[[str], None]) -> None:
    """The JSON document in one pass over the stored samples: each column's text goes to a
    temporary file of its own (memory stays one batch), then the columns are copied out in
    order. Columns are formatted in two threads (Arrow releases the GIL)."""
    from concurrent.futures import ThreadPoolExecutor
    write(json.dumps({"session_id": sid, "joints": list(robot.joint_names),
                      "window": window._asdict()}, separators=(",", ":"))[:-1])
    columns = [("k", lambda k, b: ",".join(map(str, k.tolist()))),
               ("t_s", lambda k, b: _json_rows(b.t_s)),
               ("phase", lambda k, b: json.dumps(b.phase_names().tolist())[1:-1]),
               ("mode", lambda k, b: json.dumps(b.mode_names().tolist())[1:-1])]
    for channel in CHANNELS:
        columns.append((channel.edge, lambda k, b, c=channel: _json_rows(
            edge_values(c, b.values[c.name]))))
    columns.append(("anatomical_deg", lambda k, b: _json_rows(np.degrees(
        robot.anatomical_from_q(b.values["q"])))))
    spools = [tempfile.TemporaryFile() for _ in columns]
    try:
        with ThreadPoolExecutor(2) as pool:
            first = True
            for k, block in batches:
                texts = pool.map(lambda column, k=k, block=block: column[1](k, block), columns)
                for spool, text in zip(spools, texts):
                    spool.write((("" if first else ",") + text).encode())
                first = False
        for (name, _), spool in zip(columns, spools):
            write(f',"{name}":[')
            spool.seek(0)
            while piece := spool.read(RELAY_BYTES):
                write(piece)                 # bytes: ASCII JSON, written as they are
            write("]")
        write("}")
    finally:
        for spool in spools:
            spool.close()


def table_names(robot) -> list[str]:
    """The CSV's and Parquet's columns."""
    return (["k", "t_s", "phase"] + [f"{c.edge}[{j}]" for c in CHANNELS
                                     for j in robot.joint_names] + ["mode"])


def _table(k, block: SampleBlock, names: list[str]):
    import pyarrow as pa
    arrays = [pa.array(k, type=pa.int64()), pa.array(block.t_s, type=pa.float64()),
              pa.array(block.phase_names().tolist(), type=pa.string())]
    for channel in CHANNELS:
        values = edge_values(channel, block.values[channel.name])
        for j in range(values.shape[1]):
            column = values[:, j]
            arrays.append(pa.array(column, type=pa.float64(), mask=~np.isfinite(column)))
    arrays.append(pa.array(block.mode_names().tolist(), type=pa.string()))
    return pa.Table.from_arrays(arrays, names=names)


def write_csv(batches, robot, out) -> None:
    """The CSV, its pieces formatted in two threads (Arrow's writer releases the GIL) and
    written in order; memory stays a few pieces."""
    from concurrent.futures import ThreadPoolExecutor

    import pyarrow.csv as pacsv
    names = table_names(robot)
    out.write((",".join(names) + "\n").encode())      # unquoted, as before
    options = pacsv.WriteOptions(include_header=False)

    def text(table) -> bytes:
        piece = io.BytesIO()
        pacsv.write_csv(table, piece, options)
        return piece.getvalue()

    pieces = (table.slice(i, CSV_PIECE_ROWS) for k, block in batches
              for table in [_table(k, block, names)]
              for i in range(0, table.num_rows, CSV_PIECE_ROWS))
    with ThreadPoolExecutor(2) as pool:
        for data in _in_order(pool, text, pieces, ahead=4):
            out.write(data)


def _in_order(pool, fn, items, *, ahead: int):
    """``fn`` of each item on the pool, the results in the items' order, at most ``ahead``
    items in flight."""
    pending = collections.deque()
    for item in items:
        pending.append(pool.submit(fn, item))
        if len(pending) >= ahead:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


class _Sink:
    """A pipe as Arrow wants a file (it asks where it is; a pipe cannot tell)."""

    def __init__(self, out):
        self.out, self.position, self.closed = out, 0, False

    def write(self, data) -> int:
        self.out.write(data)
        self.position += len(data)
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        self.out.flush()

    def writable(self) -> bool:
        return True

    def close(self) -> None:
        self.closed = True


def write_parquet(batches, robot, out) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    names = table_names(robot)
    schema = pa.schema([("k", pa.int64()), ("t_s", pa.float64()), ("phase", pa.string())]
                       + [(n, pa.float64()) for n in names[3:-1]] + [("mode", pa.string())])
    sink = pa.PythonFile(_Sink(out), mode="w")
    with pq.ParquetWriter(sink, schema) as writer:    # a row group per batch
        for k, block in batches:
            writer.write_table(_table(k, block, names))


def export(db_path: str, sid: int, fmt: str, out, window: Window = Window()) -> None:
    """Write session ``sid``'s samples in the window in ``fmt`` to the binary stream ``out``."""
    from app.kinematics import load_robot       # not app.prescribing: it would load the
    from app.storage import Storage             # planner and its compiled checks (0.35 s)
    from app.storage import prescriptions as prescription_store
    from app.storage import samples as sample_store
    from app.storage import sessions as store

    db = Storage(db_path).connect()
    try:
        session = store.require_session(db, sid)
        prescription = prescription_store.require_prescription(db, session["prescription_id"])
        robot = load_robot(prescription["robot"], **(prescription["segments_m"] or {}))
        batches = _Batches(db, sid, sample_store.last_k(db, sid), window)
        if fmt == "json":
            write_json(batches, sid, robot, window,
                       lambda text: out.write(text if isinstance(text, bytes) else text.encode()))
        elif fmt == "csv":
            write_csv(batches, robot, out)
        else:
            write_parquet(batches, robot, out)
        out.flush()
    finally:
        db.close()


def main(argv: list[str]) -> int:
    db_path, sid, fmt, *window = argv
    if fmt not in FORMATS:
        print(f"format {fmt!r}: one of {', '.join(FORMATS)}", file=sys.stderr)
        return 2
    with contextlib.suppress(OSError):
        os.nice(EXPORT_NICE)
    try:
        export(db_path, int(sid), fmt, sys.stdout.buffer, Window.parse(window))
    except BrokenPipeError:                       # the client went away: nothing to say
        return 1
    return 0


# -- the relay (in the server) ---------------------------------------------------------------------
async def open_export(db_path, sid: int, fmt: str, slots: asyncio.Semaphore,
                      window: Window = Window()) -> AsyncIterator[bytes]:
    """Start the encoder for session ``sid`` and return its output as an async iterator of
    bytes, its first piece already read (:class:`ExportFailed` when it produced none). Waits for
    one of ``slots``; the iterator frees it, and ends the process, when done or abandoned."""
    await slots.acquire()
    process = None
    try:
        process = await asyncio.to_thread(
            subprocess.Popen, [sys.executable, "-m", "app.api.sample_export", str(db_path),
                               str(sid), fmt, *window.args()],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        loop = asyncio.get_running_loop()
        reader = asyncio.StreamReader(limit=2 * RELAY_BYTES)
        transport, _ = await loop.connect_read_pipe(
            lambda: asyncio.StreamReaderProtocol(reader), process.stdout)
        first = await reader.read(RELAY_BYTES)
        if not first:
            code = await asyncio.to_thread(process.wait)
            reason = (await asyncio.to_thread(process.stderr.read)).decode(errors="replace")
            transport.close()
            last_line = (reason.strip().splitlines() or ["no output"])[-1]
            raise ExportFailed(f"the sample export of session {sid} failed (exit code {code}): "
                               f"{last_line}")
    except BaseException:
        if process is not None:
            await _end(process)
        slots.release()
        raise
    return _relay(first, reader, transport, process, slots)


async def _relay(first: bytes, reader, transport, process, slots) -> AsyncIterator[bytes]:
    try:
        piece = first
        while piece:
            yield piece
            piece = await reader.read(RELAY_BYTES)
    finally:
        transport.close()
        await _end(process)
        slots.release()


async def _end(process) -> None:
    if process.poll() is None:
        process.kill()                          # abandoned half-way (the client went away)
    await asyncio.to_thread(process.wait)
    for stream in (process.stdout, process.stderr):
        with contextlib.suppress(OSError):
            stream.close()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
