"""Twin timings: fast-mode ticks of exo7 with a patient, in blocks (how the dry run runs: the
issue's >= 50x real time) and one at a time (how a real-time session runs), and the real-time
mode's period error at 1 kHz: alone, beside a CPU-bound Python thread, and beside it
under SCHED_FIFO (where the system permits; the row says when it did not)."""

from __future__ import annotations

import contextlib
import threading
import time

import numpy as np

from app.bench import Timing
from app.kinematics import load_robot
from app.twin import TwinDriver, realtime_priority


def run(*, quick: bool) -> list[Timing]:
    robot = load_robot("exo7")
    ticks = 2000 if quick else 10_000
    repeat = 2 if quick else 5
    timings = [Timing("twin", f"exo7 fast tick in blocks of 64, {patient}", ticks, "tick",
                      _block_tick_s(robot, patient, ticks, repeat=repeat), 20e-6)
               for patient in ("relaxed", "spastic")]
    timings += [Timing("twin", f"exo7 fast tick one at a time, {patient}", ticks, "tick",
                       _fast_tick_s(robot, patient, ticks, repeat=repeat))
                for patient in ("relaxed", "spastic")]
    seconds = 0.5 if quick else 2.0
    for loaded, fifo in ((False, False), (True, False), (True, True)):
        stats, granted = _realtime_stats(robot, seconds, loaded=loaded, fifo=fifo)
        label = {(False, False): "", (True, False): ", busy thread"}.get(
            (loaded, fifo), ", busy, FIFO" if granted else ", busy, no FIFO")
        timings += [
            Timing("twin", f"exo7 rt jitter p50{label}", stats.n, "period",
                   stats.period_error_p50_s),
            Timing("twin", f"exo7 rt jitter p99{label}", stats.n, "period",
                   stats.period_error_p99_s, 1e-3)]
    return timings


def _fast_tick_s(robot, patient: str, ticks: int, *, repeat: int) -> float:
    """Best time [s] of command + sync + read, holding the start pose."""
    driver = TwinDriver(robot, patient=patient)
    q = driver.enable().q.copy()
    qd = np.zeros(robot.dof)
    command, sync, read = driver.command, driver.sync, driver.read
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(ticks):
            command(q, qd)
            sync()
            read()
        best = min(best, (time.perf_counter() - start) / ticks)
    driver.close()
    return best


def _block_tick_s(robot, patient: str, ticks: int, *, repeat: int) -> float:
    """Best time [s] a tick of ``run_block`` (64 ticks a call), holding the start pose."""
    driver = TwinDriver(robot, patient=patient)
    q = np.repeat(driver.enable().q[None], 64, axis=0)
    qd = np.zeros_like(q)
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(ticks // 64):
            driver.run_block(q, qd)
        best = min(best, (time.perf_counter() - start) / (ticks // 64 * 64))
    driver.close()
    return best


def _realtime_stats(robot, seconds: float, *, loaded: bool, fifo: bool):
    """Pacing statistics of a real-time run of ``seconds``, optionally beside a thread that
    spins in Python (the GIL's worst neighbour) and under SCHED_FIFO; and whether FIFO ran."""
    stop = threading.Event()

    def busy() -> None:
        n = 0
        while not stop.is_set():
            n += 1

    worker = threading.Thread(target=busy, daemon=True)
    if loaded:
        worker.start()
    driver = TwinDriver(robot, realtime=True)
    try:
        with realtime_priority() if fifo else contextlib.nullcontext(False) as fifo:
            q = driver.enable().q.copy()
            qd = np.zeros(robot.dof)
            for _ in range(round(seconds / driver.period_s)):
                driver.command(q, qd)
                driver.sync()
                driver.read()
        return driver.pacing_stats(), fifo
    finally:
        stop.set()
        driver.close()
        if loaded:
            worker.join()
