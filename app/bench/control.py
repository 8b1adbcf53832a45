"""Control timings: the dry run's speed (controller + supervisor + recording on the twin; exo6's and exo7's
against raw ``mj_step`` in :mod:`app.bench.dry_run`), the
stop (latency to the first braking tick on a real-time twin; time and travel to a measured rest
at the acceleration caps) and the controller process's real-time period error while the web
server is under load."""

from __future__ import annotations

import asyncio
import contextlib
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np

from app.bench import Timing, dry_run
from app.bench.clinician import bench_token, seed_clinician, signed_in
from app.control.controller import Controller, Heartbeat, Motion
from app.control.rehearsal import rehearse
from app.kinematics import load_robot
from app.safety import Supervisor, limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver


def run(*, quick: bool) -> list[Timing]:
    timings = dry_run.run(quick=quick)
    timings += [_dry_run(quick), *_supervisor_check(quick), _stop_latency(runs=2 if quick else 5)]
    timings += [_stop_at_cap(cap) for cap in (40.0, 1.0)]
    timings += _realtime_under_api_load(seconds=3.0 if quick else 8.0,
                                        concurrency=50 if quick else 200)
    return timings


def _dry_run(quick: bool) -> Timing:
    """A 7-DOF exercise in fast mode, 1 kHz physics, the full loop: target 50x = 20 µs/tick."""
    robot = load_robot("exo7")
    rom = RomProfile.for_robot(robot)
    samples = plan_exercise(robot, "elbow_flexion", rom=rom).sample(1000)
    n = 5000 if quick else 30000
    motion = Motion(samples.q[:n], samples.qd[:n], samples.qdd[:n])
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    best = float("inf")
    for _ in range(2 if quick else 3):
        twin = TwinDriver(robot, q0=motion.q[0])
        twin.enable()
        start = time.perf_counter()
        result = rehearse(twin, robot, limits, motion, arm_weight=ArmWeight(robot))
        best = min(best, (time.perf_counter() - start) / result["samples"])
        twin.close()
    return Timing("control", "exo7 dry-run tick (50x = 20 µs)", n, "tick", best, 20e-6)


def _supervisor_check(quick: bool) -> list[Timing]:
    """The supervisor on exo7 with the arm's weight and the humerus twist, as a real robot
    calls it (one tick; our target 100 µs, a tenth of the 1 ms period) and as the fast twin does
    (a block of 64 ticks; per tick)."""
    from app.control.driver import JointStates
    robot = load_robot("exo7")
    rom = RomProfile.for_robot(robot)
    samples = plan_exercise(robot, "elbow_flexion", rom=rom).sample(1000)
    limits = limits_for(robot, rom, interaction_max_nm=None)
    n, block = (2000, 64) if quick else (10000, 64)
    q, qd, qdd = samples.q[:n], samples.qd[:n], samples.qdd[:n]
    t = np.arange(n) * 1e-3
    zeros = np.zeros_like(q)
    states = JointStates(t, np.arange(n), q, qd, zeros, zeros, None)
    ages = np.zeros(n)

    def ticks():
        sup = Supervisor(limits, robot.joint_names, 1e-3, arm_weight=ArmWeight(robot))
        for k in range(n):
            assert sup.check(states.row(k), q[k], qd[k], qdd[k], 0.0) is None

    def blocks():
        sup = Supervisor(limits, robot.joint_names, 1e-3, arm_weight=ArmWeight(robot))
        for k in range(0, n, block):
            part = JointStates(*(a[k:k + block] for a in states[:6]))
            assert sup.check_block(part, q[k:k + block], qd[k:k + block], qdd[k:k + block],
                                   ages[k:k + block]) is None
    rounds = 2 if quick else 3
    one = min(_timed(ticks) for _ in range(rounds)) / n
    many = min(_timed(blocks) for _ in range(rounds)) / n
    return [Timing("control", "supervisor check, one tick (exo7, weight, twist)", n, "tick",
                   one, 100e-6),
            Timing("control", "supervisor check, blocks of 64 (per tick)", n, "tick", many,
                   5e-6)]


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _stop_at_cap(cap_deg_s2: float) -> Timing:
    """A clinician Stop at the fastest point of exo7's full shoulder flexion (20°/s cap): time
    from the request to every joint measured at rest, and the travel (targets 0.15 s, 1.5°)."""
    robot = load_robot("exo7")
    rom = RomProfile.for_robot(robot, max_acceleration_deg_s2=cap_deg_s2)
    samples = plan_exercise(robot, "shoulder_flexion", rom=rom, fraction=1.0).sample(1000)
    speed = np.abs(samples.qd).max(axis=1)
    k = int(np.argmax(speed[: len(speed) // 2]))            # the first stroke's top speed
    motion = Motion(samples.q[:k + 1000], samples.qd[:k + 1000], samples.qdd[:k + 1000])
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    twin = TwinDriver(robot, q0=motion.q[0])
    twin.enable()
    result = rehearse(twin, robot, limits, motion, arm_weight=ArmWeight(robot),
                      stop_at_s=float(samples.t_s[k]))
    twin.close()
    rest_s = result["stop_time_s"]
    return Timing("control", f"stop from {np.degrees(speed[k]):.1f}°/s at the {cap_deg_s2:g}°/s² "
                  f"cap: to measured rest, {result['stop_distance_deg']:.2f}° travel (target "
                  "1.5°)", 1, "stop", float("inf") if rest_s is None else rest_s, 0.15)


def _stop_latency(runs: int) -> Timing:
    """Stop requested from another thread while an exo7 motion runs on the real-time twin: the
    wall time to the loop's first braking tick, worst of ``runs`` (target: one 1 ms tick)."""
    robot = load_robot("exo7")
    rom = RomProfile.for_robot(robot)
    samples = plan_exercise(robot, "elbow_flexion", rom=rom).sample(1000)
    motion = Motion(samples.q[:3000], samples.qd[:3000], samples.qdd[:3000])
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    worst = 0.0
    for i in range(runs):
        twin = TwinDriver(robot, q0=motion.q[0], realtime=True)
        twin.enable()
        heartbeat = Heartbeat()
        controller = Controller(twin, Supervisor(limits, robot.joint_names, twin.period_s,
                                                 arm_weight=ArmWeight(robot)),
                                heartbeat=heartbeat)
        done: list = []
        worker = threading.Thread(target=lambda done=done, controller=controller:
                                  done.append(controller.run(motion)))
        worker.start()
        deadline = time.monotonic() + 0.8 + 0.137 * i        # off the tick grid
        while time.monotonic() < deadline:
            heartbeat.beat()
            time.sleep(0.01)
        controller.request_stop("bench stop")
        while worker.is_alive():
            heartbeat.beat()
            worker.join(0.01)
        twin.close()
        if done[0].stop_latency_s is None:
            raise RuntimeError(f"the bench stop was not seen: {done[0].status}")
        worst = max(worst, done[0].stop_latency_s)
    return Timing("control", f"stop latency: request -> first braking tick (real-time twin, "
                  f"worst of {runs})", runs, "stop", worst, 1e-3)


def _realtime_under_api_load(*, seconds: float, concurrency: int) -> list[Timing]:
    """A real-time exo6 session in the console's controller process while ``concurrency``
    clients in another process hammer the REST API of the same console; the twin's period error
    p50/p99. A request on a connection the server closed (keep-alive races under this load) is
    counted, not fatal."""
    from app.api.embedded import serve_in_thread
    from app.api.settings import Settings
    from app.storage import Storage

    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(db_path=Path(tmp) / "console.db", start_controller=True,
                            start_viewer=False)
        storage = Storage(settings.db_path)
        storage.migrate()
        db = storage.connect()
        token = bench_token(db, scopes=("write",))
        password = seed_clinician(db)          # no token may start motion
        db.close()
        server = serve_in_thread(settings)
        try:
            assert server.app.state.sessions.ready.wait(30)
            headers = {"Authorization": f"Bearer {token}"}
            with contextlib.closing(signed_in(server.url, password, timeout_s=30)) as client:
                sid = _start_session(client)
                served, errors, stop_http_s = _stop_under_load(client, server.url, headers,
                                                               seconds, concurrency, sid)
                session = _wait_final(client, sid)
        finally:
            server.stop()
    pacing = (session.get("metrics") or {}).get("pacing")
    if session["status"] != "stopped" or pacing is None:
        raise RuntimeError(f"the bench session ended {session['status']}: "
                           f"{session.get('stop_reason')}")
    label = f"exo6 session rt jitter, {concurrency} API clients"
    return [Timing("control", f"{label} p50", pacing["periods"], "period",
                   pacing["period_error_p50_ms"] / 1e3),
            Timing("control", f"{label} p99", pacing["periods"], "period",
                   pacing["period_error_p99_ms"] / 1e3, 1e-3),
            Timing("control", f"API under that load ({served / seconds:.0f} req/s, "
                   f"{errors} dropped connections)", served, "request",
                   seconds / max(served, 1)),
            Timing("control", "stop under that load: HTTP round trip", 1, "stop", stop_http_s),
            Timing("control", "stop: controller request -> loop", 1, "stop",
                   (session["metrics"].get("stop_latency_ms") or float("nan")) / 1e3, 1e-3)]


def _start_session(client) -> int:
    pid = client.post("/api/v1/patients", json={"mrn": f"BENCH-{uuid.uuid4().hex[:8]}",
                                                "name": "Bench", "side": "right"}).json()["id"]
    client.put(f"/api/v1/patients/{pid}/rom", json={"robot": "exo6", "joints": {}})
    for n in range(50):
        client.post("/api/v1/patients", json={"mrn": f"B{n}-{uuid.uuid4().hex[:6]}",
                                              "name": f"Load {n}", "side": "left"})
    rx = client.post(f"/api/v1/patients/{pid}/prescriptions",
                     json={"robot": "exo6", "exercise": "elbow_lift", "repetitions": 2}).json()
    sid = client.post(f"/api/v1/prescriptions/{rx['id']}/sessions",
                      json={"driver": "twin", "realtime": True}).json()["id"]
    deadline = time.monotonic() + 60
    while client.get(f"/api/v1/sessions/{sid}").json()["status"] != "running":
        if time.monotonic() > deadline:
            raise RuntimeError("the bench session did not start")
        time.sleep(0.05)
    return sid


def _load_process(url: str, headers: dict, seconds: float, concurrency: int, results) -> None:
    """The load generator, in its own process as a hospital's systems would be: ``concurrency``
    clients on GET /patients for ``seconds``; puts (requests served, dropped connections)."""
    results.put(asyncio.run(_hammer(url, headers, seconds, concurrency)))


async def _hammer(url: str, headers: dict, seconds: float, concurrency: int) -> tuple[int, int]:
    import httpx

    done = errors = 0
    stop_at = time.monotonic() + seconds
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    async with httpx.AsyncClient(base_url=url, headers=headers, limits=limits,
                                 timeout=60) as client:
        async def worker() -> None:
            nonlocal done, errors
            while time.monotonic() < stop_at:
                try:
                    reply = await client.get("/api/v1/patients")
                except httpx.TransportError:    # a keep-alive connection closed under us
                    errors += 1
                    continue
                reply.raise_for_status()
                done += 1

        await asyncio.gather(*(worker() for _ in range(concurrency)))
    return done, errors


def _stop_under_load(client, url: str, headers: dict, seconds: float, concurrency: int,
                     sid: int) -> tuple[int, int, float]:
    """The load from another process; in the middle of it, the Stop of session ``sid`` from
    here. Returns (requests served, dropped connections, the Stop's HTTP round trip [s])."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    load = ctx.Process(target=_load_process, args=(url, headers, seconds, concurrency, results),
                       daemon=True)
    load.start()
    time.sleep(1.0 + seconds / 2)               # the child's start-up, then half the load
    start = time.perf_counter()
    client.post(f"/api/v1/sessions/{sid}/stop",
                json={"reason": "bench stop under load"}).raise_for_status()
    stop_http_s = time.perf_counter() - start
    served, errors = results.get(timeout=seconds + 120)
    load.join(timeout=10)
    return served, errors, stop_http_s


def _wait_final(client, sid: int) -> dict:
    deadline = time.monotonic() + 30
    while True:
        session = client.get(f"/api/v1/sessions/{sid}").json()
        if session["status"] not in ("pending", "running") or time.monotonic() > deadline:
            return session
        time.sleep(0.05)
