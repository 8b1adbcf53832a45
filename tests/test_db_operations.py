"""``rehab db copy|migrate|check`` and the pg_dump backup, on the real engines: a SQLite console
with sessions moves into a shared PostgreSQL store that already holds another station's rows,
and everything is there after (ids remapped, samples and PDFs byte for byte, same reports)."""

import contextlib
import io
import json
import subprocess

import pytest

from app.cli import main
from app.reports.content import build_content
from app.reports.record import load_record
from app.reports.service import history_of
from app.storage import Storage
from app.storage import patients, sessions
from app.storage.audit import record_audit
from app.storage.copy import NOT_COPIED, TABLES
from tests.api_server import client_for, seed_accounts
from tests.report_sessions import twin_sessions
from tests.storage_fixtures import new_session


def _cli(*argv) -> tuple[int, dict | str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([*argv, "--json"])
    return code, (json.loads(out.getvalue()) if code == 0 else err.getvalue())


def _rows(db, table: str, order: str = "id") -> list[tuple]:
    return db.execute(f"SELECT * FROM {table} ORDER BY {order}").fetchall()


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    """A stopped SQLite console with two finished sessions and their stored reports."""
    made = twin_sessions(tmp_path_factory.mktemp("copy-source"), runs=2)
    clinician = client_for(made.server, "clinician")
    for sid in made.sessions:
        assert clinician.get(f"/api/v1/sessions/{sid}/report.pdf", timeout=120).status_code == 200
    clinician.close()
    made.server.stop()
    return made


def test_db_copy_moves_a_sqlite_console_into_a_shared_store_without_loss(console,
                                                                          postgres_cluster):
    url = postgres_cluster.new_database()
    seed_accounts(Storage(url))                          # the same user names: accounts shared
    shared = Storage(url).connect()
    new_session(shared, mrn="OTHER-STATION")             # so that every id must move
    source = Storage(console.server.settings.db_path).connect()
    code, copied = _cli("db", "copy", "--from", str(console.server.settings.db_path),
                        "--to", url, "--station", "ward-3")
    assert code == 0, copied
    for table in TABLES:
        n = len(_rows(source, table.name, table.key or "session_id"))
        assert copied["copied"][table.name] + copied["skipped"][table.name] == n, table.name
    assert copied["skipped"]["users"] == 3 and copied["copied"]["sessions"] == 2
    ids = {t: {int(k): v for k, v in m.items()} for t, m in copied["ids"].items()}
    assert all(old != new for old, new in ids["sessions"].items())
    for old, new in ids["sessions"].items():
        blocks = "SELECT k0, n, dof, t0_s, t1_s, channels, phases, t_s, phase, data FROM " \
                 "sample_blocks WHERE session_id = ? ORDER BY k0"
        before = [tuple(bytes(v) if isinstance(v, (bytes, memoryview)) else v for v in row)
                  for row in source.execute(blocks, (old,)).fetchall()]
        assert before and shared.execute(blocks, (new,)).fetchall() == before
        pdf = "SELECT pdf, sha256 FROM session_reports WHERE session_id = ?"
        stored = source.execute(pdf, (old,)).fetchone()
        assert shared.execute(pdf, (new,)).fetchone() == (bytes(stored[0]), stored[1])
        a, b = load_record(source, old), load_record(shared, new)
        want, got = build_content(source, a, history_of(source, a)), \
            build_content(shared, b, history_of(shared, b))
        header, *rows = want.tables["progress"]           # its first column: session ids
        want.tables["progress"] = [header, *([str(ids["sessions"][int(r[0])]), *r[1:]]
                                             for r in rows)]
        assert got.tables == want.tables and got.blocks[0] == want.blocks[0]
        del got.figures["progress"], want.figures["progress"]  # its axis: the session ids
        assert got.figures == want.figures and len(got.figures) >= 2
        assert got.title == want.title.replace(f"session {old},", f"session {new},")
        assert sessions.get_session(shared, new)["station"] == \
            sessions.get_session(source, old)["station"]
    audit = "SELECT at, principal_kind, principal_name, role, action, method, path, before, " \
            "after, station FROM audit_log ORDER BY id"      # the target had none before
    kept, *added = shared.execute(audit).fetchall()[::-1]
    assert kept[4] == "database.copy" and json.loads(kept[8])["ids"]["sessions"] == \
        copied["ids"]["sessions"]
    assert added[::-1] == source.execute(audit).fetchall()
    assert set(NOT_COPIED).isdisjoint(t.name for t in TABLES)
    again, why = _cli("db", "copy", "--from", str(console.server.settings.db_path), "--to", url)
    assert again == 2 and "patients.mrn" in why and "merge" in why      # nothing doubled
    assert patients.list_patients(shared)[1] == 2
    source.close()
    shared.close()


def test_db_migrate_then_check_reports_a_current_schema_on_each_engine(tmp_path,
                                                                       postgres_cluster):
    for target in (str(tmp_path / "new.db"), postgres_cluster.new_database(migrated=False)):
        code, behind = _cli("db", "check", "--db", target)
        assert code == 2 and "rehab db migrate" in behind
        code, migrated = _cli("db", "migrate", "--db", target)
        assert code == 0 and migrated["applied"][0] == "0001_initial"
        code, checked = _cli("db", "check", "--db", target)
        assert code == 0 and checked["ok"] and checked["pending"] == []
        assert checked["applied"] == migrated["applied"]
        assert _cli("db", "migrate", "--db", target)[1]["applied"] == []


def test_a_schema_newer_than_the_code_is_refused_at_start_naming_the_migration(
        postgres_cluster, tmp_path):
    url = postgres_cluster.new_database()
    db = Storage(url).connect()
    db.execute("INSERT INTO schema_migrations (name, applied_at) VALUES ('0099_future', 'now')")
    db.close()
    code, why = _cli("db", "check", "--db", url)
    assert code == 2 and "newer than this console" in why and "0099_future" in why
    code, why = _cli("tokens", "add", "ehr", "--db", url)     # what every command migrates first
    assert code == 2 and "0099_future" in why


def test_an_unreachable_server_is_a_clear_error_not_a_traceback(postgres_cluster):
    url = f"postgresql://rehab@127.0.0.1:{postgres_cluster.port + 1}/nothing"
    code, why = _cli("db", "check", "--db", url)
    assert code == 2 and "cannot connect" in why and str(postgres_cluster.port + 1) in why


def test_pg_dump_and_pg_restore_bring_back_every_row(postgres_cluster, tmp_path):
    url = postgres_cluster.new_database()
    db = Storage(url).connect()
    session = new_session(db, mrn="BACKUP-1")
    record_audit(db, principal=None, action="backup.test", method="TEST", path="-",
                 station="A")
    db.close()
    dump = tmp_path / "console.dump"
    subprocess.run(["pg_dump", "--format=custom", f"--file={dump}", url], check=True)
    restored = postgres_cluster.new_database(migrated=False)
    subprocess.run(["pg_restore", "--no-owner", f"--dbname={restored}", str(dump)], check=True)
    code, checked = _cli("db", "check", "--db", restored)
    assert code == 0 and checked["rows"]["sessions"] == 1, checked
    back = Storage(restored).connect()
    assert sessions.get_session(back, session["id"]) == session
    with pytest.raises(Exception, match="append-only"):            # the triggers came back too
        back.execute("DELETE FROM audit_log")
    back.close()
