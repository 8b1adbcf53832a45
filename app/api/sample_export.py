"""A session's recorded samples as JSON or CSV, encoded in a process of its own.

Why a process: a 30-minute session is 180 001 rows, about 130 MB of JSON. Encoding it in the
server held the GIL for seconds in C (fetching the rows, ``json.dumps``, float formatting): the
event loop and the heartbeat thread waited behind it, an e-stop took 11 s and a live session was
aborted by its missed heartbeat. Here the server only relays bytes (:func:`open_export`); the
encoder runs niced (``python -m app.api.sample_export DB SESSION FORMAT``, output on stdout), reads
the rows in bounded chunks up to the last sample stored when it starts (so the columns of a live
session agree), and at most ``settings.sample_exports_max`` run at once.

The output is the documented document: JSON ``{session_id, joints, t_s, phase, q_deg, q_cmd_deg,
qd_deg_s, qd_cmd_deg_s, tau_motor_nm, tau_interaction_nm, anatomical_deg}`` (a stored null stays
null), or CSV with ``k, t_s, phase`` and one column per channel and joint.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import io
import json
import math
import os
import subprocess
import sys
from typing import AsyncIterator, Callable

import numpy as np

CHUNK_ROWS = 2000            # rows per read and per encoded piece: a few ms of work each
RELAY_BYTES = 1 << 20        # bytes per relayed piece
EXPORT_NICE = 10             # behind the server's event loop and heartbeat for the CPU
CHANNELS = (("q", "q_deg", True), ("q_cmd", "q_cmd_deg", True),
            ("qd", "qd_deg_s", True), ("qd_cmd", "qd_cmd_deg_s", True),
            ("tau_motor", "tau_motor_nm", False),
            ("tau_interaction", "tau_interaction_nm", False))
FORMATS = ("json", "csv")


class ExportFailed(Exception):
    """The encoder process ended before it produced anything, with its reason."""


# -- the encoder (in its own process) -------------------------------------------------------------
def _chunks(db, sid: int, columns: str, k_last: int):
    """Raw rows ``(k, *columns)`` of the session up to ``k_last``, CHUNK_ROWS at a time."""
    last = -1
    while last < k_last:
        rows = db.execute(f"SELECT k, {columns} FROM samples WHERE session_id = ? AND k > ? "
                          "AND k <= ? ORDER BY k LIMIT ?",
                          (sid, last, k_last, CHUNK_ROWS)).fetchall()
        if not rows:
            return
        yield rows
        last = rows[-1][0]


def _arrays(texts: list[str]) -> np.ndarray:
    """Stored JSON arrays (n of them) -> (n, dof) float, a stored null as NaN."""
    return np.array(json.loads("[" + ",".join(texts) + "]"), dtype=float)


def _rows_json(values: np.ndarray) -> str:
    """(n, dof) -> the JSON rows, comma-separated, NaN as null."""
    rows = values.tolist()
    if not np.isfinite(values).all():
        rows = [[v if math.isfinite(v) else None for v in row] for row in rows]
    return json.dumps(rows, separators=(",", ":"))[1:-1]


def write_json(db, sid: int, robot, k_last: int, write: Callable[[str], None]) -> None:
    """The JSON document, one column at a time (one pass over the rows per column)."""
    write(json.dumps({"session_id": sid, "joints": list(robot.joint_names)},
                     ensure_ascii=False, separators=(",", ":"))[:-1])
    columns = [("t_s", "t_s", lambda rows: json.dumps([r[1] for r in rows])[1:-1]),
               ("phase", "phase", lambda rows: json.dumps([r[1] for r in rows],
                                                          ensure_ascii=False)[1:-1])]
    for column, name, angle in CHANNELS:
        if angle:
            columns.append((name, column,
                            lambda rows: _rows_json(np.degrees(_arrays([r[1] for r in rows])))))
        else:                 # stored as JSON already, in the unit served; only the spaces go
            columns.append((name, column, lambda rows: ",".join(r[1] for r in rows)
                            .replace(" ", "")))
    columns.append(("anatomical_deg", "q", lambda rows: _rows_json(np.degrees(
        robot.anatomical_from_q(_arrays([r[1] for r in rows]))))))
    for name, column, encode in columns:
        write(f',"{name}":[')
        first = True
        for rows in _chunks(db, sid, column, k_last):
            write(("" if first else ",") + encode(rows))
            first = False
        write("]")
    write("}")


def write_csv(db, sid: int, robot, k_last: int, write: Callable[[str], None]) -> None:
    out = io.StringIO()
    writer = csv.writer(out)
    header = ["k", "t_s", "phase"]
    for _, name, _ in CHANNELS:
        header += [f"{name}[{j}]" for j in robot.joint_names]
    writer.writerow(header)
    columns = ", ".join(["t_s", "phase", *(c for c, _, _ in CHANNELS)])
    for rows in _chunks(db, sid, columns, k_last):
        blocks = []
        for i, (_, _, angle) in enumerate(CHANNELS):
            values = _arrays([r[3 + i] for r in rows])
            blocks.append(np.degrees(values) if angle else values)
        table = np.hstack(blocks)
        cells = table.tolist()
        if not np.isfinite(table).all():
            cells = [[v if math.isfinite(v) else None for v in line] for line in cells]
        writer.writerows([r[0], r[1], r[2], *line] for r, line in zip(rows, cells))
        write(out.getvalue())
        out.seek(0)
        out.truncate()
    write(out.getvalue())


def export(db_path: str, sid: int, fmt: str, out) -> None:
    """Write session ``sid``'s samples in ``fmt`` to the binary stream ``out``."""
    from app.prescribing.robots import fitted_robot
    from app.storage import Storage
    from app.storage import prescriptions as prescription_store
    from app.storage import sessions as store

    db = Storage(db_path).connect()
    try:
        session = store.require_session(db, sid)
        prescription = prescription_store.require_prescription(db, session["prescription_id"])
        robot = fitted_robot(prescription["robot"], prescription["segments_m"])
        k_last = db.execute("SELECT max(k) FROM samples WHERE session_id = ?",
                            (sid,)).fetchone()[0]
        k_last = -1 if k_last is None else k_last
        encode = out.write
        (write_json if fmt == "json" else write_csv)(
            db, sid, robot, k_last, lambda text: encode(text.encode("utf-8")))
        out.flush()
    finally:
        db.close()


def main(argv: list[str]) -> int:
    db_path, sid, fmt = argv
    if fmt not in FORMATS:
        print(f"format {fmt!r}: one of {', '.join(FORMATS)}", file=sys.stderr)
        return 2
    with contextlib.suppress(OSError):
        os.nice(EXPORT_NICE)
    try:
        export(db_path, int(sid), fmt, sys.stdout.buffer)
    except BrokenPipeError:                       # the client went away: nothing to say
        return 1
    return 0


# -- the relay (in the server) ---------------------------------------------------------------------
async def open_export(db_path, sid: int, fmt: str, slots: asyncio.Semaphore
                      ) -> AsyncIterator[bytes]:
    """Start the encoder for session ``sid`` and return its output as an async iterator of
    bytes, its first piece already read (:class:`ExportFailed` when it produced none). Waits for
    one of ``slots``; the iterator frees it, and ends the process, when done or abandoned."""
    await slots.acquire()
    process = None
    try:
        process = await asyncio.to_thread(
            subprocess.Popen, [sys.executable, "-m", "app.api.sample_export", str(db_path),
                               str(sid), fmt],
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
