"""``rehab report SESSION_ID --out FILE``: a session's report (PDF), metrics (CSV) or full export
(JSON: session, metrics, samples), from the stored data of a console database; with
``--samples`` (or ``--format parquet``) its recorded samples, the bytes that
``GET /sessions/{sid}/samples`` serves (CSV, JSON or Parquet; ``--start-s``, ``--end-s``,
``--every-n`` as its window)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from app.cli.command import Result, add_command
from app.cli.server import _add_db, _storage
from app.exceptions import InvalidInput

FORMATS = ("pdf", "csv", "json", "parquet")


def register(commands) -> None:
    report = add_command(commands, "report", help="write a session's report (PDF), metrics "
                         "(CSV) or export (JSON) from the stored data", run=_report)
    report.add_argument("session_id", type=int, metavar="SESSION_ID", help="the session's id")
    report.add_argument("--out", type=Path, required=True, metavar="FILE",
                        help="file to write (its suffix picks the format unless --format)")
    report.add_argument("--format", choices=FORMATS, default=None,
                        help="pdf (report), csv (metrics), json (session, metrics, samples), "
                        "parquet (samples)")
    report.add_argument("--samples", action="store_true",
                        help="the recorded samples as the API serves them (csv, json, parquet)")
    report.add_argument("--start-s", type=float, default=None, help="samples from this time")
    report.add_argument("--end-s", type=float, default=None, help="samples up to this time")
    report.add_argument("--every-n", type=int, default=1, help="every n-th sample")
    _add_db(report)


def _report(args: argparse.Namespace) -> Result:
    from app.reports import load_record, outcomes, session_report
    from app.reports.exports import metrics_csv, session_export
    fmt = args.format or args.out.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise InvalidInput("--out", str(args.out), "a .pdf, .csv, .json or .parquet file, or "
                           "--format " + "|".join(FORMATS))
    if args.samples or fmt == "parquet":
        return _samples(args, fmt)
    db = _storage(args).connect()
    try:
        record = load_record(db, args.session_id)
        if fmt == "pdf":
            content = session_report(db, args.session_id)
        elif fmt == "csv":
            content = metrics_csv(args.session_id, outcomes(db, record)).encode()
        else:
            content = json.dumps(session_export(db, record, outcomes(db, record)),
                                 allow_nan=False).encode()
    finally:
        db.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(content)
    return Result(text=f"wrote {args.out} ({fmt}, {len(content)} bytes) for session "
                       f"{args.session_id}",
                  data={"session_id": args.session_id, "format": fmt, "out": str(args.out),
                        "bytes": len(content)})


def _samples(args: argparse.Namespace, fmt: str) -> Result:
    from app.api.sample_export import EVERY_N_MAX, Window, export
    from app.storage import sessions as store
    if fmt == "pdf":
        raise InvalidInput("--format", fmt, "csv, json or parquet with --samples")
    for name, value in (("--start-s", args.start_s), ("--end-s", args.end_s)):
        if value is not None and not math.isfinite(value):
            raise InvalidInput(name, value, "a finite time [s]")
    if args.start_s is not None and args.end_s is not None and not args.end_s >= args.start_s:
        raise InvalidInput("--end-s", args.end_s, f">= --start-s ({args.start_s})")
    if not 1 <= args.every_n <= EVERY_N_MAX:
        raise InvalidInput("--every-n", args.every_n, f"an integer from 1 to {EVERY_N_MAX}")
    storage = _storage(args)
    db = storage.connect()
    try:
        store.require_session(db, args.session_id)
    finally:
        db.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "wb") as out:
        export(str(storage.path), args.session_id, fmt, out,
               Window(args.start_s, args.end_s, args.every_n))
    size = args.out.stat().st_size
    return Result(text=f"wrote {args.out} (samples, {fmt}, {size} bytes) for session "
                       f"{args.session_id}",
                  data={"session_id": args.session_id, "format": fmt, "samples": True,
                        "out": str(args.out), "bytes": size})
