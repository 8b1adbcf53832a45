"""One session's run in the controller process: the rehearsal ahead of motion, the interaction
mode, the controller on the real driver, and the summary reported at the end.

**Interaction modes** (transparent, assist, resist; :class:`app.sessions.runs.InteractionRun`).
The motion is sampled whole at the control rate (the schedule indexes the reference by tick; a
30-minute session's q and qd are about 200 MB: the price of a mode in this version), and every
one of its set-points is checked against the envelope before any motion
(:meth:`Controller.check_motion`), as in passive mode. At the motion's start, at rest, the driver
gets the mode's law (the ROM walls at the supervisor's commanded range, its friction
compensation: the twin's, or the CANopen driver's CST torques, 0x6071), the twin its active
patient (when asked for), the supervisor the mode (interaction power in place of the tracking
error, the resistance band of the mode). The approach and every stop stay position-controlled.

**What the rehearsal ahead can know.** It cannot predict a patient who moves the arm. So in every
mode it rehearses the *planned path, position-controlled* (as in passive mode) on a twin with the
session's arm tone (an active patient's tone: relaxed, without its voluntary torques): the
set-points and the envelope of the plan, the tone's resistance along it, the caps. A trip there
stops the real run a stop's lead before it, whatever the mode (fail closed: a path the twin cannot
follow passively is not offered to the patient either). What the patient does to the arm is the
real run's own supervisor's, every tick: the ROM (measured, with its margin), the walls before it,
the interaction-power bound, the resistance band, velocity, acceleration, heartbeat.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import replace

from app.control.controller import Controller, Motion, MotionRefused
from app.control.motion_source import PlannedMotion
from app.control.summary import run_summary
from app.interaction.setup import prepare_interaction
from app.motion.messages import Report, SamplesMessage
from app.motion.samples import SampleBlock
from app.safety import Supervisor
from app.sessions.rehearsal_ahead import AheadRehearsal
from app.twin.pacing import realtime_priority

SAMPLE_BLOCK = 2           # recorded samples per message: 20 ms at 100 Hz (live at 50 Hz)


class Publisher:
    """Collects the controller's published samples into blocks and ships them: every published
    sample (the braking of every stop too) is a recorded one, k counting from 0."""

    def __init__(self, events, session_id: int):
        self.events, self.session_id, self.samples, self.k = events, session_id, [], 0

    def __call__(self, sample) -> None:
        self.samples.append(replace(sample, k=self.k))
        self.k += 1
        if len(self.samples) >= SAMPLE_BLOCK:
            self.flush()

    def flush(self) -> None:
        if self.samples:
            self.events.put(SamplesMessage(self.session_id, SampleBlock.of(self.samples)))
            self.samples = []


def sampled(motion) -> Motion:
    """The whole motion as arrays at the control period (a :class:`PlannedMotion` sampled on
    its own grid: the same numbers the rehearsal runs)."""
    if isinstance(motion, PlannedMotion):
        return motion.window(0, motion.n)
    return motion


def interaction_schedule(driver, request, motion: Motion, supervisor, arm_weight):
    """The run's interaction schedule on the enabled ``driver`` (None: passive), the active
    patient bound on the twin, the supervisor set to the mode."""
    run = request.interaction
    schedule = prepare_interaction(driver, None, motion, request.limits, run.settings,
                                   run.patient, arm_weight, keyframes=list(run.keyframe_ticks),
                                   repetitions=list(run.repetition_ticks))
    if schedule is not None:
        run.settings.supervise(supervisor)
    return schedule


def run_session(worker, request) -> None:
    """Run ``request`` on the worker's driver: rehearsal ahead, then the real run; reports
    ``status``, ``dry_run``, ``event`` and ``done`` to ``worker.events``."""
    sid, events = request.session_id, worker.events
    motion = request.motion
    worker.robot, worker.limits = request.driver.robot(), request.limits
    arm_weight = request.driver.arm_weight()
    names = worker.robot.joint_names
    driver = worker.driver_for(request)
    ahead = None                    # the rehearsal ahead of motion (rehearsal_ahead.py)
    if request.dry_run is not None:
        ahead = worker.rehearse(request, motion)
        if ahead.lead_after_s is None:      # ended before it had the lead, or a stop came
            dry_run = ahead.finish()
            if worker.take_up(sid):
                events.put(Report("done", sid, {
                    "status": "aborted",
                    "stop_reason": f"refused by the twin dry run: {dry_run['stop_reason']}"}))
            return
        if not worker.take_up(sid, ahead=ahead):
            return
    supervisor = Supervisor(request.limits, names, driver.period_s, arm_weight=arm_weight)
    if request.interaction is not None:
        # before the drives are enabled: sampling and the arm model's first (compiled) call
        # hold the GIL for a while, and a real-time bus must not miss its SYNCs meanwhile
        motion = sampled(motion)
        arm_weight(motion.q[:1])
    driver.enable()                 # holds the pose and restarts real-time pacing
    schedule = None
    if request.interaction is not None:
        schedule = interaction_schedule(driver, request, motion, supervisor, arm_weight)
    publisher = Publisher(events, sid)
    controller = Controller(driver, supervisor, heartbeat=worker.heartbeat,
                            publish=publisher, publish_every=request.record_every,
                            back_off=request.back_off)
    gate = None if ahead is None else ahead.gate_for(controller, driver.read().q,
                                                     realtime=driver.realtime)
    if not worker.take_up(sid, controller, ahead=ahead):
        return
    events.put(Report("status", sid, {"status": "running", "started_at": time.time()}))
    try:
        with realtime_priority() if driver.realtime else contextlib.nullcontext():
            result = controller.run(motion, on_tick=gate, interaction=schedule)
    except MotionRefused as exc:
        events.put(Report("done", sid, {"status": "aborted", "stop_reason": str(exc)}))
        return
    finally:
        publisher.flush()
        dry_run = None if ahead is None else ahead.finish()
    summary = run_summary(result, worker.robot)
    summary["mode"] = "passive" if schedule is None else schedule.settings.mode
    if schedule is not None:
        summary["assistance"] = schedule.mean_assistance()
        summary["repetitions"] = schedule.history
    if ahead is not None:
        ahead.explain(summary, dry_run)
    pacing = getattr(driver, "pacing_stats", lambda: None)()
    if pacing is not None:
        summary["pacing"] = {"periods": pacing.n, "overruns": pacing.overruns,
                             "period_error_p50_ms": pacing.period_error_p50_s * 1e3,
                             "period_error_p99_ms": pacing.period_error_p99_s * 1e3,
                             "period_error_max_ms": pacing.period_error_max_s * 1e3}
    if result.event is not None:
        worker.latch(result.event.message)
        events.put(Report("event", sid, summary["event"]))
    events.put(Report("done", sid, summary))


def rehearse_ahead(worker, request, motion) -> AheadRehearsal:
    """The planned motion on a fast twin from the arm's measured pose, with a virtual console,
    in the rehearsal process (position-controlled whatever the mode: see the module's notes);
    returns once it is a stop's lead ahead (``lead_after_s`` set), has ended short of that, or
    a stop, the e-stop or shutdown came meanwhile."""
    sid = request.session_id

    def report(summary: dict) -> None:
        worker.events.put(Report("dry_run", sid, summary))
    ahead = AheadRehearsal.start(worker.rehearsals, request, motion, worker.driver.read().q,
                                 on_result=report)
    ahead.await_lead(lambda: worker.refused(sid))
    return ahead
