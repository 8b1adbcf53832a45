"""No lost stop, in the controller process's worker: a stop or e-stop that arrives before a run
has moved (queued, during the twin dry run, in transit) cancels it, and the server gone (the
command pipe at EOF) lets nothing start. Real twins, the real controller and supervisor; the
worker is driven through its commands as the listener threads drive it."""

import multiprocessing as mp
import queue
import threading
import time

import pytest

from app.control.motion_source import PlannedMotion
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.sessions.runs import DriverSpec, RunRequest
from app.sessions.worker import CANCELLED_KEPT, ControllerWorker, listen
from app.trajectory import RomProfile, plan_exercise

ROBOT = load_robot("exo6")


@pytest.fixture(scope="module")
def motion():
    rom = RomProfile.for_robot(ROBOT, {})
    plan = plan_exercise(ROBOT, "elbow_flexion", rom=rom, duration_s=2, repetitions=1)
    limits = limits_for(ROBOT, rom, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names,
                                                                            None))
    return PlannedMotion(plan.trajectory, 0.001), limits


def _run(sid, motion, *, dry_run=True):
    planned, limits = motion
    twin = DriverSpec(kind="twin", robot_id="exo6", realtime=False)
    return RunRequest(session_id=sid, motion=planned, limits=limits, driver=twin,
                      dry_run=twin if dry_run else None, record_every=10)


class _Events:
    """The worker's event queue, kept in order."""

    def __init__(self):
        self.items: list[tuple] = []
        self._q: queue.Queue = queue.Queue()

    def put(self, item):
        self.items.append(item)
        self._q.put(item)

    def done(self, sid, timeout_s=60.0) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for m in self.items:
                if m.kind == "done" and m.session_id == sid:
                    return m.payload
            time.sleep(0.01)
        pytest.fail(f"session {sid} never finished: {self.items}")

    def moved(self, sid) -> bool:
        """Whether the session was ever started or recorded a sample."""
        return any(m.session_id == sid and (m.kind == "samples" or (
            m.kind == "status" and m.payload.get("status") == "running")) for m in self.items)


class _StopDuringDryRun(ControllerWorker):
    """The real worker; a command arrives while the twin rehearses (as from the listener)."""

    during_dry_run: tuple = ()

    def rehearse(self, request, motion):
        result = super().rehearse(request, motion)
        for command in self.during_dry_run:
            self.handle(command)
        return result


def _worker(cls=ControllerWorker, **options):
    events = _Events()
    worker = cls(events, mp.Value("d", time.monotonic(), lock=False), **options)
    beating = threading.Event()

    def beat():
        while not beating.is_set():
            worker.heartbeat.beat()
            time.sleep(0.02)
    threading.Thread(target=beat, daemon=True).start()
    serving = threading.Thread(target=worker.serve, daemon=True)
    return worker, events, serving, beating


def _finish(worker, serving, beating):
    worker.handle(("shutdown",))
    serving.join(timeout=30)
    beating.set()
    assert not serving.is_alive()


def test_a_stop_for_a_queued_run_cancels_it_and_it_never_moves(motion):
    worker, events, serving, beating = _worker()
    worker.handle(("run", _run(1, motion)))
    worker.handle(("stop", 1, "patient asked"))        # before the worker has taken it up
    serving.start()
    assert events.done(1) == {"status": "stopped", "stop_reason": "patient asked"}
    assert not events.moved(1) and worker.driver is None      # no driver was even built
    worker.handle(("run", _run(2, motion, dry_run=False)))    # another session is not affected
    assert events.done(2)["status"] == "completed" and events.moved(2)
    _finish(worker, serving, beating)


def test_a_stop_that_arrives_before_its_run_still_cancels_it(motion):
    """Stops and runs travel on different pipes: the stop can overtake its run."""
    worker, events, serving, beating = _worker()
    serving.start()
    worker.handle(("stop", 7, "stopped by clinician"))
    worker.handle(("run", _run(7, motion)))
    assert events.done(7) == {"status": "stopped", "stop_reason": "stopped by clinician"}
    assert not events.moved(7)
    _finish(worker, serving, beating)


def test_a_stop_during_the_dry_run_means_the_run_never_moves(motion):
    worker, events, serving, beating = _worker(_StopDuringDryRun)
    worker.during_dry_run = (("stop", 3, "stop during the rehearsal"),)
    serving.start()
    worker.handle(("run", _run(3, motion)))
    assert events.done(3) == {"status": "stopped", "stop_reason": "stop during the rehearsal"}
    assert any(m.kind == "dry_run" and m.session_id == 3 for m in events.items)
    assert not events.moved(3)
    _finish(worker, serving, beating)


def test_an_estop_cancels_queued_runs_and_latches_until_the_resume(motion):
    worker, events, serving, beating = _worker()
    worker.handle(("run", _run(4, motion)))
    worker.handle(("stop", None, "e-stop by nurse"))
    serving.start()
    assert events.done(4) == {"status": "stopped", "stop_reason": "e-stop by nurse"}
    worker.handle(("run", _run(5, motion, dry_run=False)))         # after it: refused, latched
    assert events.done(5) == {"status": "aborted",
                              "stop_reason": "motion is stopped (e-stop by nurse); resume first"}
    assert not events.moved(4) and not events.moved(5)
    worker.handle(("resume",))
    worker.handle(("run", _run(6, motion, dry_run=False)))
    assert events.done(6)["status"] == "completed" and events.moved(6)
    _finish(worker, serving, beating)


def test_an_estop_during_the_dry_run_means_the_run_never_moves(motion):
    worker, events, serving, beating = _worker(_StopDuringDryRun)
    worker.during_dry_run = (("stop", None, "STOP ALL MOTION"),)
    serving.start()
    worker.handle(("run", _run(8, motion)))
    assert events.done(8) == {"status": "stopped", "stop_reason": "STOP ALL MOTION"}
    assert not events.moved(8) and worker.latched == "STOP ALL MOTION"
    _finish(worker, serving, beating)


def test_the_command_pipe_closing_during_the_dry_run_starts_nothing_and_drains_the_queue(motion):
    """The server gone while the twin rehearses: that run and the ones queued behind it never
    move (before, the run started after the rehearsal and moved until the heartbeat ran out)."""
    server_end, worker_end = mp.Pipe()
    closed = threading.Event()

    class _ServerDiesDuringDryRun(ControllerWorker):
        def rehearse(self, request, motion):
            result = ControllerWorker.rehearse(self, request, motion)
            server_end.close()                          # the server process is gone
            assert closed.wait(10), "the listener did not see the pipe close"
            return result

    worker, events, serving, beating = _worker(_ServerDiesDuringDryRun)
    worker.handle(("run", _run(9, motion)))
    worker.handle(("run", _run(10, motion)))

    def listener():
        listen(worker_end, worker)
        closed.set()
    threading.Thread(target=listener, daemon=True).start()
    serving.start()
    serving.join(timeout=60)
    beating.set()
    assert not serving.is_alive(), "the worker kept serving after the pipe closed"
    for sid in (9, 10):
        done = events.done(sid, timeout_s=1)
        assert done["status"] == "interrupted"
        assert "command pipe closed" in done["stop_reason"]
        assert not events.moved(sid)


def test_remembered_stops_are_bounded_and_never_drop_a_queued_runs_stop(motion):
    worker, events, serving, beating = _worker()
    worker.handle(("run", _run(11, motion)))
    worker.handle(("stop", 11, "the queued one"))
    for sid in range(1000, 1000 + 3 * CANCELLED_KEPT):     # stops of finished sessions
        worker.handle(("stop", sid, "late"))
    assert len(worker.cancelled) <= CANCELLED_KEPT
    serving.start()
    assert events.done(11) == {"status": "stopped", "stop_reason": "the queued one"}
    _finish(worker, serving, beating)
