"""Rehearsal ahead of motion: the real arm follows the fast twin's dry run, never closer than a
lead that covers its own stop.

The invariant (``L`` = :func:`lead_ticks`: braking from the velocity cap at the device's stop
deceleration, the longest settling the stop allows, its rest confirmation and a margin): **the
real driver is commanded motion set-point i only once the rehearsal has run set-points 0 … i + L
- 1 on a twin built from the same start pose and patient model, every sample they led to clean
under the supervisor.** Consequences:

- The real run starts as soon as the rehearsal is L + ``START_BUFFER_S`` ahead (tens of ms on a
  ~50x twin), whatever the prescription's length; the session is ``running`` without waiting
  for the whole dry run (the buffer only keeps a short stall of the rehearsal from stopping it).
- The rehearsal trips at tick k (or is refused, or fails): the real run's last motion set-point
  is at most k - L - 1, where :class:`LeadGate` starts the supervised stop, so the real arm is at
  rest before k. A trip before L + the buffer means the real run never starts (refused).
- The rehearsal falls behind (starved, stopped, dead): on a real-time driver the real run stops
  at the first tick it would lack the lead; on a fast twin (no wall clock: its physics wait with
  it) the loop waits for the rehearsal instead, up to :data:`BEHIND_MAX_S`.
- The real run ends first (completed, stopped, tripped itself): the rehearsal is cancelled.
- The rehearsal paces itself: at most L + ``START_BUFFER_S`` + :data:`PACE_AHEAD_S` ahead of
  the real run's tick (the gate writes it), so after a burst of ~4.5 s of motion it runs in
  ~5 ms bursts a second instead of taking a core for the whole dry run (a browser, the web
  server or the real-time loop's start on the same machine keep their CPU); a stall of up to
  ~4 s costs no session.

The rehearsal runs in a process of its own (:mod:`app.sessions.rehearsal_process`: a thread here
would take the GIL from the real-time loop). The gate costs the loop a write and two reads of
shared memory a tick; a stop under way is never gated (a second request would escalate it to an
emergency stop).
"""

from __future__ import annotations

import math
import time

import numpy as np

from app.control.braking import REST_CONFIRM_S, SETTLE_MAX_S
from app.sessions.rehearsal_process import COMPLETED, PROGRESS_EVERY, RUNNING, RehearsalProcess

LEAD_MARGIN_S = 0.1          # beyond the stop: a tick of reaction, a one-tick approach difference
START_TOLERANCE_RAD = math.radians(0.1)   # the real arm at the rehearsal's start pose
START_BUFFER_S = 2.0         # the start waits for this much more: a short stall of the rehearsal
                             # (a loaded machine) must not stop the session; ~40 ms at 50x
PACE_AHEAD_S = 2.0           # the rehearsal runs at most lead + start buffer + this ahead
BEHIND_MAX_S = 10.0          # a fast twin waits this long for a rehearsal that makes no progress
POLL_S = 0.005               # the worker looks for stops this often while the lead builds up


def lead_ticks(limits, period_s: float) -> int:
    """Control ticks the rehearsal must be ahead of the real run: its longest stop (braking from
    the velocity cap at ``limits.stop_decel``, at most ``SETTLE_MAX_S`` to come to rest, the rest
    confirmation), the margin and the rehearsal's progress granularity."""
    braking_s = float(np.max(np.asarray(limits.qd_max, float)
                             / np.asarray(limits.stop_decel, float)))
    lead_s = braking_s + SETTLE_MAX_S + REST_CONFIRM_S + LEAD_MARGIN_S
    if not (math.isfinite(lead_s) and lead_s > 0):     # NaN fails: no lead, no motion
        raise ValueError(f"no finite stop lead from the limits (braking {braking_s} s)")
    return math.ceil(lead_s / period_s) + PROGRESS_EVERY


class AheadRehearsal:
    """One session's rehearsal, started by :meth:`start` before the real run."""

    def __init__(self, run, lead: int, period_s: float, q0: np.ndarray):
        self.run, self.lead, self.period_s, self.q0 = run, lead, period_s, q0
        self.started_at = time.perf_counter()
        self.lead_after_s: float | None = None     # wall time until the lead was there
        self.gate: LeadGate | None = None

    @classmethod
    def start(cls, process: RehearsalProcess, request, motion, q0, *, on_result
              ) -> AheadRehearsal:
        """Send ``request``'s motion to the rehearsal process from the real arm's pose ``q0``."""
        period = request.driver.control_period_s
        lead = lead_ticks(request.limits, period)
        ahead_max = lead + math.ceil((START_BUFFER_S + PACE_AHEAD_S) / period)
        run = process.start(spec=request.dry_run, arm=request.driver, limits=request.limits,
                            q0=q0, motion=motion, ahead_max=ahead_max, on_result=on_result)
        return cls(run, lead, period, np.array(q0, float))

    def await_lead(self, refused) -> bool:
        """Wait until the rehearsal is ``lead`` plus ``START_BUFFER_S`` ahead of the real run's
        first tick (or has completed a shorter motion): True; False when it ended before that,
        or ``refused()`` (a stop, the e-stop, shutdown) says so."""
        start = self.lead + math.ceil(START_BUFFER_S / self.period_s)
        while True:
            state, horizon = self.run.wait(start, POLL_S)
            if state == COMPLETED or horizon >= start:
                self.lead_after_s = time.perf_counter() - self.started_at
                return True
            if state != RUNNING or refused():
                return False

    def gate_for(self, controller, q_start: np.ndarray, *, realtime: bool) -> LeadGate:
        """The real run's ``on_tick``; ``q_start``: the real arm measured just before it."""
        moved = not bool(np.max(np.abs(np.asarray(q_start, float) - self.q0))
                         <= START_TOLERANCE_RAD)
        self.gate = LeadGate(self, controller, wait=not realtime, moved=moved)
        return self.gate

    def finish(self, timeout_s: float = 10.0) -> dict:
        """Cancel the rehearsal if it is still going; its summary (the dry run's report)."""
        if self.run.progress()[0] == RUNNING:
            self.run.cancel()
        summary = self.run.result(timeout_s)
        if summary is None:
            summary = {"status": "aborted", "stop_reason": "the dry run did not end "
                       f"{timeout_s:g} s after it was cancelled", "samples": 0}
        return summary

    def explain(self, summary: dict, dry_run: dict) -> None:
        """Add the rehearsal's part to the real run's ``summary``: the lead, and the reason when
        the gate stopped it."""
        summary["rehearsal_ahead"] = {
            "lead_s": self.lead * self.period_s,
            "lead_after_ms": None if self.lead_after_s is None else self.lead_after_s * 1e3}
        gate = self.gate
        if gate is None or gate.stopped_at is None:
            return
        real_t = gate.stopped_at * self.period_s
        if gate.cause == "moved":
            reason = "the arm moved between the dry run's start and the real run's: not started"
        elif gate.cause == "behind":
            rehearsed_s, lead_s = gate.horizon * self.period_s, self.lead * self.period_s
            reason = (f"the twin dry run fell behind: rehearsed to t={rehearsed_s:.3f} s, the "
                      f"real run at t={real_t:.3f} s needs {lead_s:.3f} s ahead; stopped")
        else:
            event = dry_run.get("event") or {}
            trip_t = event.get("t_s", gate.horizon * self.period_s)
            reason = (f"stopped at t={real_t:.3f} s ahead of the twin dry run, which "
                      f"{dry_run.get('status', 'ended')} at t={trip_t:.3f} s: "
                      f"{dry_run.get('stop_reason')}")
        summary["stop_reason"] = reason
        if summary.get("status") == "stopped":     # not a clinician's stop: the twin's finding
            summary["status"] = "aborted"
        summary["rehearsal_ahead"].update(stopped_at_s=real_t, cause=gate.cause,
                                          rehearsed_to_s=gate.horizon * self.period_s)


class LeadGate:
    """``on_tick`` of the real run: before tick i's set-point, the rehearsal must have run i + L
    of them clean, or the controller is asked for its (protective, supervised) stop there."""

    def __init__(self, ahead: AheadRehearsal, controller, *, wait: bool, moved: bool):
        self.ahead, self.controller, self.wait, self.moved = ahead, controller, wait, moved
        self.clear = False                  # the whole motion is rehearsed: nothing to gate
        self.stopped_at: int | None = None
        self.cause: str | None = None
        self.horizon = 0

    def __call__(self, tick: int, t_s: float) -> None:
        if self.clear or self.stopped_at is not None or self.controller.stopping:
            return
        if self.moved:
            return self._stop(tick, "moved", "the arm moved since the dry run began")
        ahead = self.ahead
        ahead.run.real_at(tick)
        need = tick + ahead.lead
        state, horizon = ahead.run.progress()
        if state == RUNNING and horizon < need and self.wait:
            state, horizon = self._wait(need)
        if state == COMPLETED:
            self.clear = True
            return
        self.horizon = horizon
        if horizon >= need:
            return
        cause = "behind" if state == RUNNING else "short"
        what = "fell behind" if cause == "behind" else "stopped"
        self._stop(tick, cause, f"the twin dry run {what} at t={horizon * ahead.period_s:.3f} s; "
                   "stopped ahead of it")

    def _wait(self, need: int) -> tuple[int, int]:
        """A fast twin's loop waits for the rehearsal while it makes progress."""
        run = self.ahead.run
        state, horizon = run.progress()
        while state == RUNNING and horizon < need:
            state, now = run.wait(need, BEHIND_MAX_S)
            if now <= horizon:              # no progress in BEHIND_MAX_S
                return state, now
            horizon = now
        return state, horizon

    def _stop(self, tick: int, cause: str, reason: str) -> None:
        self.stopped_at, self.cause = tick, cause
        self.controller.request_stop(reason)
