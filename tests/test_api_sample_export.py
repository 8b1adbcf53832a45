"""The sample export process gives the documented JSON and CSV, value for value what a plain
per-row conversion gives (degrees, the anatomical angles, a stored null stays null), with the
columns cut at the last sample present when it starts; the route relays it."""

import csv
import io
import json
import math

from app.api.sample_export import CHUNK_ROWS, export
from app.kinematics import load_robot
from app.storage import sessions as store
from tests.storage_fixtures import new_session

ROWS = CHUNK_ROWS + 7                 # more than one chunk


def _stored(migrated_storage):
    db = migrated_storage.connect()
    session = new_session(db)
    rows = []
    for k in range(ROWS):
        q = [0.1 * j + 1e-4 * k for j in range(6)]
        tau = [0.01 * k - j for j in range(6)]
        if k == 5:
            q[2], tau[4] = float("nan"), float("inf")         # stored as null
        rows.append((k, k * 0.01, "run" if k else "approach", q, q, q, q, tau, tau))
    store.append_samples(db, session["id"], rows)
    return db, session["id"], list(store.iter_samples(db, session["id"]))


def _export(storage, sid, fmt) -> str:
    out = io.BytesIO()
    export(str(storage.path), sid, fmt, out)
    return out.getvalue().decode()


def _deg(v):
    return None if v is None else math.degrees(v)


def test_the_json_document_is_the_per_row_conversion_with_nulls_kept(migrated_storage):
    db, sid, rows = _stored(migrated_storage)
    robot = load_robot("exo6")
    doc = json.loads(_export(migrated_storage, sid, "json"))
    assert list(doc) == ["session_id", "joints", "t_s", "phase", "q_deg", "q_cmd_deg",
                         "qd_deg_s", "qd_cmd_deg_s", "tau_motor_nm", "tau_interaction_nm",
                         "anatomical_deg"]
    assert doc["session_id"] == sid and doc["joints"] == list(robot.joint_names)
    assert doc["t_s"] == [r["t_s"] for r in rows] and doc["phase"][:2] == ["approach", "run"]
    assert doc["q_deg"] == [[_deg(v) for v in r["q"]] for r in rows]
    assert doc["q_deg"][5][2] is None and doc["tau_motor_nm"][5][4] is None
    assert doc["tau_interaction_nm"] == [r["tau_interaction"] for r in rows]
    expected = [[None if v is None else math.degrees(a) for v, a in
                 zip(r["q"], robot.anatomical_from_q([math.nan if v is None else v
                                                      for v in r["q"]]))] for r in rows]
    assert doc["anatomical_deg"] == expected


def test_the_csv_is_one_row_a_sample_in_degrees(migrated_storage):
    db, sid, rows = _stored(migrated_storage)
    table = list(csv.reader(io.StringIO(_export(migrated_storage, sid, "csv"))))
    assert table[0][:4] == ["k", "t_s", "phase", "q_deg[shoulder_abduction]"]
    assert len(table) == ROWS + 1 and len(table[1]) == 3 + 6 * 6
    assert float(table[ROWS][3]) == math.degrees(rows[-1]["q"][0])
    assert table[6][3 + 2] == "" and float(table[6][3 + 4 * 6]) == rows[5]["tau_motor"][0]


def test_an_empty_session_gives_empty_columns(migrated_storage):
    db = migrated_storage.connect()
    sid = new_session(db)["id"]
    doc = json.loads(_export(migrated_storage, sid, "json"))
    assert doc["t_s"] == [] and doc["anatomical_deg"] == []
