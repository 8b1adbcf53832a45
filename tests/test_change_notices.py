"""PostgreSQL's change notices (app/storage/change_notices.py): every table notifies, the event
loop's data version counts the notices without a round trip, at once for its own commits and
when the notice arrives for anyone else's; without the triggers, or after a break, it reads the
snapshot; a cached GET /patients asks the server nothing."""

import asyncio
import sqlite3
import time

import httpx
import pytest

from app.storage import Storage, data_version, patients, write_transaction
from app.storage.change_notices import TRIGGER, tables_without_notices
from tests.api_server import seeded_server

NOTICE_WAIT_S = 5.0          # a generous bound for a loaded machine; the README has the measure


@pytest.fixture
def storage(postgres_cluster):
    storage = Storage(postgres_cluster.new_database())
    yield storage
    storage.close()


def _until_changed(db, version) -> float:
    """Seconds until ``db``'s data version leaves ``version``; fails after NOTICE_WAIT_S."""
    start = time.monotonic()
    while data_version(db) == version:
        if time.monotonic() - start > NOTICE_WAIT_S:
            pytest.fail(f"no change notice within {NOTICE_WAIT_S} s")
        time.sleep(0.0005)
    return time.monotonic() - start


def test_every_table_notifies_and_one_a_later_migration_adds_does_too(storage):
    db = storage.connect()
    tables = db.table_names()
    assert {"patients", "api_tokens", "audit_log", "sample_blocks"} <= set(tables)
    assert tables_without_notices(db._own) == []
    db.execute("CREATE TABLE later_table (id INTEGER PRIMARY KEY, v TEXT)")
    assert tables_without_notices(db._own) == ["later_table"]
    storage.migrate()                                 # nothing pending: the triggers still
    assert tables_without_notices(db._own) == []
    count = db.execute("SELECT count(*) FROM pg_trigger WHERE tgname = ?", (TRIGGER,))
    assert count.fetchone()[0] == len(tables) + 1     # one each, not one per migrate
    db.close()


def test_the_loops_version_counts_its_own_commit_at_once_and_anothers_when_noticed(storage):
    async def run():
        loop_db = storage.thread_db()                 # the event loop's: it listens
        other = storage.connect()
        before = data_version(loop_db)
        assert isinstance(before, tuple)              # the notices, not the snapshot
        assert data_version(loop_db) == before        # nothing committed: unchanged
        patients.create_patient(loop_db, {"mrn": "N-1", "name": "Own", "side": "left"})
        own = data_version(loop_db)
        assert own != before                          # at once: no wait at all
        patients.create_patient(other, {"mrn": "N-2", "name": "Other", "side": "left"})
        _until_changed(loop_db, own)
        other.close()

    asyncio.run(run())


def test_a_rolled_back_write_changes_nothing_and_a_pool_thread_reads_the_snapshot(storage):
    async def run():
        loop_db = storage.thread_db()
        other = storage.connect()
        version = data_version(loop_db)
        patients.create_patient(other, {"mrn": "R-1", "name": "Kept", "side": "left"})
        _until_changed(loop_db, version)
        settled = data_version(loop_db)
        with pytest.raises(sqlite3.DatabaseError, match="no_such_column"):
            with write_transaction(other):
                other.execute("UPDATE patients SET name = 'Lost' WHERE mrn = 'R-1'")
                other.execute("SELECT no_such_column FROM patients")
        time.sleep(0.2)                               # a notice would have come by now
        assert data_version(loop_db) == settled
        other.close()
        return await asyncio.to_thread(lambda: data_version(storage.thread_db()))

    snapshot = asyncio.run(run())
    assert isinstance(snapshot, str) and ":" in snapshot       # pg_current_snapshot(), pooled


def test_without_the_trigger_on_a_table_the_version_is_the_snapshot(storage):
    db = storage.connect()
    db.execute(f"DROP TRIGGER {TRIGGER} ON api_tokens")
    db.close()

    async def run():
        loop_db = storage.thread_db()
        first = data_version(loop_db)
        patients.create_patient(storage.connect(), {"mrn": "T-1", "name": "T", "side": "left"})
        return first, data_version(loop_db)

    first, second = asyncio.run(run())
    assert isinstance(first, str) and first != second    # round trips, as before the notices


def test_after_a_break_the_version_is_a_new_generation(storage, postgres_cluster):
    async def run():
        loop_db = storage.thread_db()
        before = data_version(loop_db)
        pid = loop_db.execute("SELECT pg_backend_pid()").fetchone()[0]
        with postgres_cluster.admin() as admin:
            admin.execute("SELECT pg_terminate_backend(%s, 5000)", (pid,))   # waits for it
        with pytest.raises(sqlite3.OperationalError, match="database unavailable"):
            data_version(loop_db)          # no notices now: the snapshot, which meets the break
        after = data_version(loop_db)      # reconnected, listening again
        assert loop_db.execute("SELECT pg_backend_pid()").fetchone()[0] != pid
        return before, after

    before, after = asyncio.run(run())
    assert isinstance(after, tuple) and after[0] != before[0]     # nothing cached before


def test_the_link_is_proved_by_a_round_trip_once_per_interval(storage):
    """A connection can break silently (no FATAL, no EOF: a cable pulled): a round trip at most
    every proof_every_s sees it; in between, reading the version asks the server nothing."""
    from app.storage.change_notices import ChangeNotices
    db, watcher = storage.connect(), storage.connect()
    notices = ChangeNotices(proof_every_s=0.2)
    notices.attach(db._own)
    pid = db.execute("SELECT pg_backend_pid()").fetchone()[0]

    def last_statement():
        return watcher.execute("SELECT query, query_start FROM pg_stat_activity WHERE pid = ?",
                               (pid,)).fetchone()

    first = last_statement()
    for _ in range(100):
        assert notices.version(db._own) is not None
    assert last_statement() == first                 # no round trip within the interval
    time.sleep(0.25)
    assert notices.version(db._own) is not None
    proof = last_statement()
    assert proof[0] == "SELECT 1" and proof[1] > first[1]
    db.close()
    watcher.close()


def test_a_cached_patient_list_asks_the_server_nothing(tmp_path, postgres_cluster):
    """The console's backends' last statements stay as they were over 20 cached reads."""
    server = seeded_server(tmp_path, db=postgres_cluster.new_database())
    try:
        client = httpx.Client(base_url=server.url, timeout=30,
                              headers={"Authorization": f"Bearer {server.tokens['read_token']}"})
        assert client.get("/api/v1/patients").status_code == 200          # fills the caches
        activity = ("SELECT pid, query_start FROM pg_stat_activity WHERE datname = "
                    "current_database() AND pid <> pg_backend_pid()")
        watcher = Storage(server.settings.db_path).connect()
        before = watcher.execute(activity).fetchall()
        replies = [client.get("/api/v1/patients") for _ in range(20)]
        after = watcher.execute(activity).fetchall()
        assert [r.status_code for r in replies] == [200] * 20
        assert sorted(after) == sorted(before), "a cached read made a round trip"
        patients.create_patient(watcher, {"mrn": "C-1", "name": "Cached", "side": "left"})
        deadline = time.monotonic() + NOTICE_WAIT_S
        while client.get("/api/v1/patients").json()["total"] != 1:
            assert time.monotonic() < deadline, "the list never showed another's commit"
            time.sleep(0.001)
        watcher.close()
        client.close()
    finally:
        server.stop()


def test_an_idle_console_keeps_reading_its_notices(tmp_path, postgres_cluster):
    """With no request at all, the event loop's listening connection still reads what the server
    sends (unread notices would pile up in the server's queue that every station shares): its
    backend's last statement, the link's proof, moves on while another station commits."""
    server = seeded_server(tmp_path, db=postgres_cluster.new_database())
    try:
        watcher = Storage(server.settings.db_path).connect()
        listening = ("SELECT pid FROM pg_stat_activity WHERE datname = current_database() AND "
                     "query LIKE 'LISTEN%'")
        deadline = time.monotonic() + NOTICE_WAIT_S
        while not (rows := watcher.execute(listening).fetchall()):
            assert time.monotonic() < deadline, "the console's loop never listened"
            time.sleep(0.05)
        [(pid,)] = rows
        last = "SELECT query, query_start FROM pg_stat_activity WHERE pid = ?"
        for i in range(20):
            patients.create_patient(watcher, {"mrn": f"I-{i}", "name": "Idle", "side": "left"})
        first = watcher.execute(last, (pid,)).fetchone()
        deadline = time.monotonic() + NOTICE_WAIT_S
        while (now := watcher.execute(last, (pid,)).fetchone())[1] == first[1]:
            assert time.monotonic() < deadline, f"an idle console read nothing: {first}"
            time.sleep(0.05)
        assert now[0] == "SELECT 1"                     # the proof, made by the idle reader
        watcher.close()
    finally:
        server.stop()
