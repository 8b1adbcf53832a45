"""The sample export process gives the documented JSON, CSV and Parquet, value for value what a
plain per-row conversion gives (degrees, the anatomical angles, a non-finite value is null),
over more stored blocks than one read batch, and the window (start_s, end_s, every_n)."""

import csv
import io
import json
import math

import numpy as np
import pyarrow.parquet as pq

from app.api.sample_export import BATCH_BLOCKS, Window, export
from app.kinematics import load_robot
from app.storage import sessions as store
from tests.storage_fixtures import new_session

PER_BLOCK = 5
ROWS = PER_BLOCK * (BATCH_BLOCKS + 20) + 3     # stored as more blocks than one read batch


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
    for start in range(0, ROWS, PER_BLOCK):
        store.append_samples(db, session["id"], rows[start:start + PER_BLOCK])
    return db, session["id"], list(store.iter_samples(db, session["id"]))


def _export(storage, sid, fmt, window=Window()) -> bytes:
    out = io.BytesIO()
    export(str(storage.path), sid, fmt, out, window)
    return out.getvalue()


def _deg(v):
    return None if v is None else math.degrees(v)


def test_the_json_document_is_the_per_row_conversion_with_nulls_kept(migrated_storage):
    db, sid, rows = _stored(migrated_storage)
    robot = load_robot("exo6")
    doc = json.loads(_export(migrated_storage, sid, "json"))
    assert list(doc) == ["session_id", "joints", "window", "k", "t_s", "phase", "mode", "q_deg",
                         "q_cmd_deg",
                         "qd_deg_s", "qd_cmd_deg_s", "tau_motor_nm", "tau_interaction_nm",
                         "tau_cmd_nm", "assistance", "tau_patient_nm", "anatomical_deg"]
    assert doc["mode"] == ["passive"] * len(rows)          # rows stored without a mode
    assert doc["assistance"] == [[1.0] * 6] * len(rows) and doc["tau_cmd_nm"][0] == [None] * 6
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
    table = list(csv.reader(io.StringIO(_export(migrated_storage, sid, "csv").decode())))
    assert table[0][:4] == ["k", "t_s", "phase", "q_deg[shoulder_abduction]"]
    assert len(table) == ROWS + 1 and len(table[1]) == 3 + 9 * 6 + 1      # 9 channels, mode
    assert table[0][-1] == "mode" and table[1][-1] == "passive"
    assert float(table[ROWS][3]) == math.degrees(rows[-1]["q"][0])
    assert table[6][3 + 2] == "" and float(table[6][3 + 4 * 6]) == rows[5]["tau_motor"][0]


def test_an_empty_session_gives_empty_columns(migrated_storage):
    db = migrated_storage.connect()
    sid = new_session(db)["id"]
    doc = json.loads(_export(migrated_storage, sid, "json"))
    assert doc["t_s"] == [] and doc["anatomical_deg"] == []


def test_the_parquet_file_has_the_csv_columns_and_the_same_values(migrated_storage):
    db, sid, rows = _stored(migrated_storage)
    table = pq.read_table(io.BytesIO(_export(migrated_storage, sid, "parquet")))
    text = list(csv.reader(io.StringIO(_export(migrated_storage, sid, "csv").decode())))
    assert table.column_names == text[0] and table.num_rows == ROWS
    assert table.column("k").to_pylist() == list(range(ROWS))
    q0 = table.column("q_deg[shoulder_abduction]").to_pylist()
    assert q0 == [math.degrees(r["q"][0]) for r in rows]
    assert table.column("q_deg[shoulder_rotation]")[5].as_py() is None      # NaN -> null
    assert table.column("phase").to_pylist()[:2] == ["approach", "run"]


def test_a_window_gives_every_nth_sample_between_start_and_end(migrated_storage):
    db, sid, rows = _stored(migrated_storage)
    doc = json.loads(_export(migrated_storage, sid, "json", Window(1.0, 12.345, 7)))
    inside = [r for r in rows if 1.0 <= r["t_s"] <= 12.345][::7]
    assert doc["k"] == [r["k"] for r in inside] and doc["t_s"] == [r["t_s"] for r in inside]
    assert doc["window"] == {"start_s": 1.0, "end_s": 12.345, "every_n": 7}
    table = pq.read_table(io.BytesIO(_export(migrated_storage, sid, "parquet",
                                             Window(None, 0.5, 3))))
    assert table.column("k").to_pylist() == list(range(0, 51, 3))
    assert np.array_equal(table.column("t_s").to_numpy(),
                          [rows[k]["t_s"] for k in range(0, 51, 3)])
