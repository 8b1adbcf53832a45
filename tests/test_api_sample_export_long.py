"""Exports of a 30-minute session (180 001 samples) over HTTP from ``rehab serve`` in a process
of its own: four at once (CSV, JSON, Parquet, CSV) grow the server's memory by at most 100 MB,
and each is the whole session: the Parquet file reads in pyarrow with the CSV's rows and values.
The times are printed here and checked by ``rehab bench --only recording``."""

import csv
import io
import json
import subprocess
import sys
import threading
import time

import httpx
import numpy as np
import pyarrow.parquet as pq
import pytest

from app.api.embedded import free_port
from app.storage import Storage
from tests.api_server import seed_accounts
from tests.long_session import ROWS, seed_long_session
from tests.storage_fixtures import new_session

GROWTH_MAX_BYTES = 100e6


def _rss_bytes(pid: int) -> int:
    with open(f"/proc/{pid}/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    db_path = tmp_path_factory.mktemp("export") / "console.db"
    storage = Storage(db_path)
    tokens = seed_accounts(storage)
    db = storage.connect()
    seed = new_session(db)
    db.conn.commit()
    db.close()
    sid = seed_long_session(storage, patient_id=seed["patient_id"],
                            prescription_id=seed["prescription_id"])
    port = free_port()
    process = subprocess.Popen([sys.executable, "-m", "app", "serve", "--db", str(db_path),
                                "--port", str(port), "--viewer-port", str(free_port())],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            httpx.get(url + "/api/v1/controller", timeout=1)
            break
        except httpx.TransportError:
            assert time.monotonic() < deadline, "rehab serve did not start"
            time.sleep(0.1)
    client = httpx.Client(base_url=url, timeout=120,
                          headers={"Authorization": f"Bearer {tokens['read_token']}"})
    try:
        yield client, process.pid, sid
    finally:
        client.close()
        process.terminate()
        process.wait(timeout=30)


def _get(client, sid, fmt, out: dict) -> None:
    start = time.perf_counter()
    reply = client.get(f"/api/v1/sessions/{sid}/samples", params={"format": fmt})
    out[fmt if fmt not in out else fmt + "2"] = (reply, time.perf_counter() - start)


def test_four_concurrent_exports_of_30_minutes_stay_within_100_mb_and_agree(served):
    client, pid, sid = served
    client.get(f"/api/v1/sessions/{sid}/samples", params={"format": "csv", "end_s": 1})
    before, peak, replies = _rss_bytes(pid), 0, {}
    threads = [threading.Thread(target=_get, args=(client, sid, fmt, replies))
               for fmt in ("csv", "json", "parquet", "csv")]
    for thread in threads:
        thread.start()
    while any(t.is_alive() for t in threads):
        peak = max(peak, _rss_bytes(pid))
        time.sleep(0.02)
    print(f"\nserver RSS {before / 1e6:.0f} MB, growth {(peak - before) / 1e6:.1f} MB; "
          + ", ".join(f"{fmt} {len(r.content) / 1e6:.0f} MB in {s:.2f} s"
                      for fmt, (r, s) in replies.items()))
    assert all(r.status_code == 200 for r, _ in replies.values())
    assert peak - before <= GROWTH_MAX_BYTES
    table = pq.read_table(io.BytesIO(replies["parquet"][0].content))
    rows = list(csv.reader(io.StringIO(replies["csv"][0].text)))
    doc = json.loads(replies["json"][0].content)
    assert table.num_rows == len(rows) - 1 == len(doc["t_s"]) == ROWS
    assert table.column_names == rows[0]
    assert replies["csv"][0].content == replies["csv2"][0].content
    column = "q_deg[elbow_flexion]"
    from_csv = np.array([float(r[rows[0].index(column)]) for r in rows[1:]])
    assert np.array_equal(table.column(column).to_numpy(), from_csv)
    assert np.array_equal(np.array(doc["q_deg"])[:, 3], from_csv)
    assert replies["parquet"][0].headers["content-type"] == "application/vnd.apache.parquet"


@pytest.mark.parametrize("query, field", [({"format": "xml"}, "format"),
                                          ({"start_s": "nan"}, "start_s"),
                                          ({"end_s": "inf"}, "end_s"),
                                          ({"start_s": 5, "end_s": 1}, "end_s"),
                                          ({"every_n": 0}, "every_n")])
def test_a_bad_export_query_is_a_422_naming_the_field(served, query, field):
    client, _, sid = served
    reply = client.get(f"/api/v1/sessions/{sid}/samples", params=query)
    assert reply.status_code == 422 and field in reply.text, reply.text
