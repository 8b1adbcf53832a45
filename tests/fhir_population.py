"""A population for the Bulk Data and paging tests: 20 patients with sessions on a real console.

Two elbow-flexion sessions run on the MuJoCo twin (fast mode) for the first patient; every
other patient gets its own ROM profile and prescription through the API, and copies of those
recorded sessions (session rows, samples, safety events and their stored outcome metrics) in
the same SQLite file, so 60 sessions cost two runs. Patients' sex cycles through the four
values and none; every third patient's record is corrected to the left arm after its
sessions (both robots are right-armed, so no left-armed patient can be prescribed for: this is
how a left laterality reaches FHIR); every fourth patient's prescription is in the assist mode
(the patient moves with the robot: "active" measurements).
"""

from __future__ import annotations

from contextlib import closing
from dataclasses import dataclass

import pytest

from tests.api_server import LiveServer, client_for
from tests.report_sessions import new_patient, prescribe, twin_sessions

PATIENTS, SESSIONS_EACH = 20, 3
SEXES = ("female", "male", "other", "unknown", None)
ASSIST = {"mode": "assist", "assist_max": 0.6, "assist_initial": 0.5}


@dataclass
class Population:
    server: LiveServer
    patients: list[int]
    sex: dict[int, str | None]
    side: dict[int, str]
    mode: dict[int, str]                  # the interaction mode of the patient's prescription


def _copy_sessions(db, templates: list[int], *, patient_id: int, prescription_id: int,
                   copies: int) -> None:
    for n in range(copies):
        source = templates[n % len(templates)]
        sid = db.execute(
            "INSERT INTO sessions (prescription_id, patient_id, driver, realtime, status, "
            "stop_reason, started_at, ended_at, metrics, dry_run, created_by, created_at) "
            "SELECT ?, ?, driver, realtime, status, stop_reason, started_at, ended_at, metrics,"
            " dry_run, created_by, created_at FROM sessions WHERE id = ?",
            (prescription_id, patient_id, source)).lastrowid
        db.execute("INSERT INTO sample_blocks (session_id, k0, n, dof, t0_s, t1_s, channels, "
                   "phases, t_s, phase, data) SELECT ?, k0, n, dof, t0_s, t1_s, channels, "
                   "phases, t_s, phase, data FROM sample_blocks WHERE session_id = ?",
                   (sid, source))
        db.execute("INSERT INTO safety_events (session_id, t_s, kind, joint, value, "
                   "limit_value, message) SELECT ?, t_s, kind, joint, value, limit_value, "
                   "message FROM safety_events WHERE session_id = ?", (sid, source))
        db.execute("INSERT INTO session_outcomes SELECT ?, version, metrics, computed_at "
                   "FROM session_outcomes WHERE session_id = ?", (sid, source))


@pytest.fixture(scope="session")
def population(tmp_path_factory):
    made = twin_sessions(tmp_path_factory.mktemp("population"), runs=2)
    server = made.server
    patients, sex = [made.patient_id], {made.patient_id: None}
    side, mode = {made.patient_id: "right"}, {made.patient_id: "passive"}
    with closing(client_for(server, "viewer")) as viewer:     # stores the templates' outcomes
        for sid in made.sessions:
            assert viewer.get(f"/api/v1/sessions/{sid}/metrics").status_code == 200
    db = server.storage.connect()
    with closing(client_for(server, "clinician")) as clinician:
        for n in range(1, PATIENTS):
            pid = new_patient(clinician, name=f"Population {n}")
            if SEXES[n % len(SEXES)] is not None:
                assert clinician.patch(f"/api/v1/patients/{pid}",
                                       json={"sex": SEXES[n % len(SEXES)]}).status_code == 200
            interaction = ASSIST if n % 4 == 0 else None
            rx = prescribe(clinician, pid, repetitions=1, duration_s=2,
                           **({"interaction": interaction} if interaction else {}))
            mode[pid] = interaction["mode"] if interaction else "passive"
            with db.conn:
                _copy_sessions(db, made.sessions, patient_id=pid, prescription_id=rx,
                               copies=SESSIONS_EACH)
            patients.append(pid)
            sex[pid] = SEXES[n % len(SEXES)]
            side[pid] = "left" if n % 3 == 0 else "right"
            if side[pid] == "left":    # both robots are right-armed: the record is corrected
                assert clinician.patch(f"/api/v1/patients/{pid}",
                                       json={"side": "left"}).status_code == 200
    db.close()
    yield Population(server, patients, sex, side, mode)
    server.stop()
