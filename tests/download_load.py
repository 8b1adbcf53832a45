"""Load for the stop-path test: one client downloading a session's samples again and again until
its deadline or SIGTERM, reading and discarding the bytes. Run in a process of its own (a
hospital system is not in the console's process):
``python -m tests.download_load URL TOKEN SID SECONDS FORMAT PROGRESS``; prints
``{"downloads": n, "bytes": b, "errors": [...]}`` at the end, and keeps the bytes received so far
in the file PROGRESS (replaced whole after every piece), so the test can see that the load is
there while it measures."""

import json
import os
import signal
import sys
import time
from pathlib import Path

import httpx


def main(url: str, token: str, sid: str, seconds: str, fmt: str, progress: str) -> None:
    os.nice(10)                  # on this shared 2-core machine it stands for a remote client
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    deadline = time.monotonic() + float(seconds)
    done = {"downloads": 0, "bytes": 0, "errors": []}
    try:
        _load(url, token, sid, fmt, deadline, done, Path(progress))
    finally:
        print(json.dumps(done), flush=True)


def received(progress: Path) -> int:
    """The bytes a client has received so far (0 before its first piece)."""
    try:
        return int(progress.read_text())
    except (FileNotFoundError, ValueError):
        return 0


def _report(progress: Path, n: int) -> None:
    partial = progress.with_suffix(".partial")
    partial.write_text(str(n))
    os.replace(partial, progress)


def _load(url, token, sid, fmt, deadline, done, progress: Path) -> None:
    with httpx.Client(base_url=url, timeout=120,
                      headers={"Authorization": f"Bearer {token}"}) as client:
        while time.monotonic() < deadline:
            try:
                with client.stream("GET", f"/api/v1/sessions/{sid}/samples",
                                   params={"format": fmt}) as reply:
                    if reply.status_code != 200:
                        done["errors"].append(reply.status_code)
                        continue
                    for piece in reply.iter_raw(1 << 20):
                        done["bytes"] += len(piece)
                        _report(progress, done["bytes"])
                        if time.monotonic() > deadline:
                            break
                    else:
                        done["downloads"] += 1
            except httpx.HTTPError as exc:
                done["errors"].append(repr(exc))


if __name__ == "__main__":
    main(*sys.argv[1:])
