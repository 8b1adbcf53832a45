"""Rehearsal ahead of motion, end to end: a real server, its controller process and rehearsal
process, the MuJoCo twin. A 30-minute session runs within 1.5 s of its request; a spastic arm's
30-minute session is stopped at rest before the real arm reaches the dry run's tripping point,
or refused when the trip comes before the lead; no set-point the rehearsal has not run clean."""

import time
import uuid


from tests.api_server import clinician, server, wait_for_session  # noqa: F401  (fixtures)

FINAL = ("completed", "stopped", "aborted", "interrupted")
SPASTIC = {"driver": "twin", "realtime": True, "patient_model": "spastic"}


def _prescription(client, rom=None, **params) -> int:
    pid = client.post("/api/v1/patients", json={
        "mrn": f"A-{uuid.uuid4().hex[:10]}", "name": "Ahead Patient",
        "side": "right"}).json()["id"]
    rom = rom or {"max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}
    assert client.put(f"/api/v1/patients/{pid}/rom",
                      json={"robot": "exo6", "joints": {}, **rom}).status_code == 200
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions",
                        json={"robot": "exo6", "exercise": "elbow_lift", **params})
    assert reply.status_code == 201, reply.text
    return reply.json()["id"]


def _wait(client, sid, statuses, timeout_s=60.0) -> dict:
    return wait_for_session(client, sid, statuses, timeout_s, poll_s=0.01)


def _start_latency(client, repetitions: int) -> tuple[int, float]:
    """(session id, seconds from POST .../sessions to ``running``)."""
    rx = _prescription(client, repetitions=repetitions)
    start = time.perf_counter()
    reply = client.post(f"/api/v1/prescriptions/{rx}/sessions",
                        json={"driver": "twin", "realtime": True})
    assert reply.status_code == 202, reply.text
    sid = reply.json()["id"]
    session = _wait(client, sid, ("running", *FINAL))
    assert session["status"] == "running", session["stop_reason"]
    return sid, time.perf_counter() - start


def test_a_30_minute_realtime_session_starts_as_soon_as_a_20_s_one(clinician):
    """POST to ``running`` does not grow with the prescription's length (37 s for 30 minutes
    before): the request checks segments, not samples, and the real run starts once the
    rehearsal is a lead ahead. The 1.5 s target is measured by ``rehab bench --only sessions``;
    here a generous bound on this shared machine."""
    short_sid, short_s = _start_latency(clinician, 1)          # 20 s
    clinician.post(f"/api/v1/sessions/{short_sid}/stop", json={"reason": "measured"})
    _wait(clinician, short_sid, FINAL, timeout_s=10)
    sid, long_s = _start_latency(clinician, 90)                # 90 x 20 s: 30 minutes
    assert long_s < 5.0 and long_s < short_s + 2.0, (short_s, long_s)
    session = clinician.get(f"/api/v1/sessions/{sid}").json()
    assert session["dry_run"] is None                 # the rehearsal is still ahead of it
    clinician.post(f"/api/v1/sessions/{sid}/stop", json={"reason": "latency measured"})
    stopped = _wait(clinician, sid, FINAL, timeout_s=10)
    assert (stopped["status"], stopped["stop_reason"]) == ("stopped", "latency measured")
    assert stopped["dry_run"]["status"] == "cancelled"         # the stop ended it too
    ahead = stopped["metrics"]["rehearsal_ahead"]
    assert ahead["lead_s"] >= 0.4 and ahead["lead_after_ms"] < 5000


def test_a_prescription_outside_the_current_rom_is_refused_at_the_start_naming_joint_and_time(
        clinician):
    """The start checks segments by their exact extremes, with the same 422 as the check of
    every 1 kHz sample: field, value, allowed and time."""
    rx = _prescription(clinician, repetitions=90)
    pid = clinician.get(f"/api/v1/prescriptions/{rx}").json()["patient_id"]
    assert clinician.put(f"/api/v1/patients/{pid}/rom", json={
        "robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 40, "max_deg": 100}},
        "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}).status_code == 200
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                           json={"driver": "twin", "realtime": True})
    assert reply.status_code == 422, reply.text
    body = reply.json()           # the first 1 kHz sample below 40°: the stroke 90° -> 30°
    assert (body["field"], body["quantity"], body["allowed"], body["t_s"]) == (
        "elbow_flexion", "angle", "40.00..100.00 deg", 6.974)
    assert body["detail"] == ("elbow_flexion reaches 39.99° at t=6.974 s; ROM limits allow "
                              "40.00°..100.00°")


def _motion_samples(client, sid) -> tuple[list, list]:
    samples = client.get(f"/api/v1/sessions/{sid}/samples").json()
    return samples["t_s"], samples


def test_a_spastic_arms_30_minute_session_stops_at_rest_before_the_dry_runs_trip(clinician):
    """The spastic elbow trips the twin 2.8 s into the first stroke: the real run, a lead
    behind, brakes to a measured rest before the real arm gets there."""
    rx = _prescription(clinician, repetitions=90)
    sid = clinician.post(f"/api/v1/prescriptions/{rx}/sessions", json=SPASTIC).json()["id"]
    session = _wait(clinician, sid, FINAL)
    dry_run = session["dry_run"]
    assert dry_run["status"] == "aborted" and dry_run["event"]["kind"] == "interaction_torque"
    trip_s = dry_run["event"]["t_s"]
    assert 2.0 < trip_s < 4.0
    assert session["status"] == "aborted"
    assert session["stop_reason"].startswith("stopped at t=")
    assert f"ahead of the twin dry run, which aborted at t={trip_s:.3f} s: elbow_flexion " \
           "resistance" in session["stop_reason"]
    assert not session["events"]                  # the real supervisor never had to trip
    t_s, samples = _motion_samples(clinician, sid)
    assert samples["phase"][-1] == "stop" and "motion" in samples["phase"]
    # The tripping point is a place on the path, the elbow extending 90° -> 30° in the 10 s
    # stroke: the real arm ends at rest short of it. (Its clock is no measure: a loaded machine
    # makes a real-time loop miss deadlines, and the arm's time runs on while set-points wait.)
    s = trip_s / 10.0
    elbow_at_trip_deg = 90.0 - 60.0 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    elbow = samples["joints"].index("elbow_flexion")
    assert samples["anatomical_deg"][-1][elbow] > elbow_at_trip_deg + 1.0
    assert max(abs(v) for v in samples["qd_deg_s"][-1]) <= 0.5          # at rest
    ahead = session["metrics"]["rehearsal_ahead"]
    assert ahead["cause"] == "short"
    assert ahead["stopped_at_s"] <= trip_s - ahead["lead_s"] + 1e-9     # by set-point index


def test_a_spastic_arm_tripping_within_the_lead_is_refused_and_never_moves(clinician):
    """Fast strokes (90°/s cap) trip the twin 0.13 s in, before the 0.8 s lead: no real run."""
    rx = _prescription(clinician, rom={"max_velocity_deg_s": 90,
                                       "max_acceleration_deg_s2": 400},
                       repetitions=90, duration_s=1)
    sid = clinician.post(f"/api/v1/prescriptions/{rx}/sessions", json=SPASTIC).json()["id"]
    session = _wait(clinician, sid, FINAL)
    assert session["status"] == "aborted"
    assert session["stop_reason"].startswith("refused by the twin dry run: elbow_flexion "
                                             "resistance")
    assert session["samples"] == 0 and session["started_at"] is None      # it never moved
    assert session["dry_run"]["event"]["t_s"] < 0.5


# -- in the controller process's worker, without the server -------------------------------------

def _worker_run(sid, *, real_realtime, patient, **plan):
    from app.kinematics import load_robot
    from app.safety import limits_for
    from app.safety.interaction import interaction_limits_nm
    from app.control.motion_source import PlannedMotion
    from app.sessions.runs import DriverSpec, RunRequest
    from app.trajectory import RomProfile, plan_exercise

    robot = load_robot("exo6")
    rom = RomProfile.for_robot(robot)
    trajectory = plan_exercise(robot, "elbow_lift", rom=rom, **plan).trajectory
    # the console's heartbeat timeout (1 s): this test's beat thread shares a loaded machine
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names),
                        heartbeat_timeout_s=1.0)
    real = DriverSpec(kind="twin", robot_id="exo6", realtime=real_realtime, patient_model=patient)
    fast = DriverSpec(kind="twin", robot_id="exo6", realtime=False, patient_model=patient)
    return RunRequest(session_id=sid, motion=PlannedMotion(trajectory, 0.001), limits=limits,
                      driver=real, dry_run=fast, record_every=10)


def test_a_trip_late_in_a_30_minute_session_stops_the_real_run_a_lead_before_it(monkeypatch):
    """Warm-up cycles keep the spastic elbow below its catch until 24 s into a 30-minute
    session (85 repetitions and 5 warm-up cycles): the real run (a fast twin here, so the
    test takes seconds; its loop waits on the
    rehearsal) moves all that way on rehearsed set-points and stops a lead before the trip.
    Every set-point it commanded had the rehearsal L ticks past it (the gate's reading, per
    tick)."""
    from app.sessions import rehearsal_ahead
    from tests.test_sessions_no_lost_stop import _finish, _worker

    passed: list[tuple[int, int, int]] = []            # (tick, horizon, lead) let through
    gate_call = rehearsal_ahead.LeadGate.__call__

    def watched(gate, tick, t_s):
        gate_call(gate, tick, t_s)
        if gate.stopped_at is None and not gate.controller.stopping:
            assert not gate.clear                     # a 30-minute rehearsal never completes
            passed.append((tick, gate.horizon, gate.ahead.lead))
    monkeypatch.setattr(rehearsal_ahead.LeadGate, "__call__", watched)

    worker, events, serving, beating = _worker()
    serving.start()
    worker.handle(("run", _worker_run(21, real_realtime=False, patient="spastic",
                                      repetitions=85, warm_up_cycles=5,
                                      warm_up_start_deg=25)))
    done = events.done(21, timeout_s=180)
    dry_run = next(m.payload for m in events.items if m.kind == "dry_run" and m.session_id == 21)
    assert dry_run["status"] == "aborted", (dry_run, done)
    trip_s = dry_run["event"]["t_s"]
    assert 20 < trip_s < 30
    ahead = done["rehearsal_ahead"]
    assert done["status"] == "aborted" and ahead["cause"] == "short"
    assert trip_s - ahead["lead_s"] - 0.1 < ahead["stopped_at_s"] <= trip_s - ahead["lead_s"]
    assert done["duration_s"] < trip_s                # a fast twin's clock is its set-points'
    assert done["event"] is None                      # the real supervisor never tripped
    # the invariant, tick by tick: set-point i only with i + L rehearsed clean
    assert len(passed) > 15000
    assert all(horizon >= tick + lead for tick, horizon, lead in passed)
    assert [t for t, _, _ in passed] == list(range(len(passed)))
    _finish(worker, serving, beating)


def test_a_rehearsal_that_falls_behind_stops_the_real_time_run_a_lead_before_its_horizon():
    """The rehearsal process frozen (SIGSTOP) while a session runs in real time: the real run
    stops at the first set-point it would lack the lead for."""
    import os
    import signal

    from tests.test_sessions_no_lost_stop import _finish, _worker

    worker, events, serving, beating = _worker()
    serving.start()
    worker.handle(("run", _worker_run(22, real_realtime=True, patient="relaxed",
                                      repetitions=3)))
    deadline = time.monotonic() + 30
    while not any(m.kind == "status" and m.session_id == 22 for m in events.items):
        assert time.monotonic() < deadline, events.items
        time.sleep(0.005)
    os.kill(worker.rehearsals.pid, signal.SIGSTOP)
    try:
        done = events.done(22, timeout_s=60)
    finally:
        os.kill(worker.rehearsals.pid, signal.SIGCONT)
    ahead = done["rehearsal_ahead"]
    assert done["status"] == "aborted" and ahead["cause"] == "behind"
    assert done["stop_reason"].startswith("the twin dry run fell behind: rehearsed to t=")
    # the stop starts at the first set-point short of the lead (that one is never commanded)
    assert ahead["stopped_at_s"] <= ahead["rehearsed_to_s"] - ahead["lead_s"] + 0.001 + 1e-9
    assert ahead["stopped_at_s"] > ahead["rehearsed_to_s"] - ahead["lead_s"] - 0.05
    assert done["event"] is None and done["stop_time_s"] is not None     # a supervised stop
    _finish(worker, serving, beating)
