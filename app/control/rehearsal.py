"""Running a motion with the console in the same loop: the dry run and ``rehab simulate``.

The console's heartbeat is beaten by the loop itself, on the driver's clock for a fast-mode twin
(virtual time) and on the wall clock in real time, unless ``console_lost_at_s`` says when the
console "dies" (fault injection). Everything else is the real controller and supervisor.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.control.braking import BackOff
from app.control.controller import BLOCK_TICKS, Controller, Heartbeat, Motion
from app.control.motion_source import PlannedMotion
from app.control.schedule import Schedule
from app.control.summary import run_summary
from app.exceptions import MotionRefused
from app.metrics.work import work_summary
from app.motion.drivers import Driver
from app.motion.samples import Sample
from app.safety import SafetyLimits, Supervisor

if TYPE_CHECKING:                    # types only
    from app.kinematics import Robot

FloatArray = NDArray[np.float64]


def rehearse(driver: Driver, robot: Robot, limits: SafetyLimits,
             motion: Motion | PlannedMotion, *, console_lost_at_s: float = np.inf,
             torque_limits_nm: ArrayLike | None = None,
             arm_weight: Callable[[np.ndarray], np.ndarray] | None = None,
             block_ticks: int = BLOCK_TICKS, stop_at_s: float | None = None,
             back_off: BackOff | None = None, publish: Callable[[Sample], None] | None = None,
             publish_every: int = 10, interaction: Schedule | None = None,
             on_tick: Callable[[int, float], None] | None = None) -> dict[str, Any]:
    """Run ``motion`` on ``driver`` (enabled) under a fresh supervisor; the run summary, with
    ``realtime_factor`` (motion time / wall time) and the recording under ``"recording"``.
    ``arm_weight``: the supervisor's model of the arm's weight (its limit is then on the
    resistance); ``block_ticks``: ticks checked together on a fast block driver (1: tick by
    tick); ``stop_at_s``: a clinician Stop at that driver time; ``back_off``: the spasm
    response after a resistance stop (None: off); ``publish``, ``publish_every``: the
    controller's subscriber (a block's snapshots reach it once the block is checked);
    ``interaction``: the run's :class:`app.interaction.InteractionSchedule` in an interaction
    mode (the supervisor is set to its mode; the summary adds the work figures and the
    assistance); ``on_tick(tick, t_s)``: called every tick of the run (tick by tick then)."""
    heartbeat = _ConsoleInTheLoop(driver, console_lost_at_s)
    supervisor = Supervisor(limits, robot.joint_names, driver.period_s, arm_weight=arm_weight)
    if interaction is not None:
        interaction.settings.supervise(supervisor)
    controller = Controller(driver, supervisor, heartbeat=heartbeat, block_ticks=block_ticks,
                            back_off=back_off, publish=publish, publish_every=publish_every)
    try:
        result = controller.run(motion, stop_at_s=stop_at_s, interaction=interaction,
                                on_tick=on_tick)
    except MotionRefused as exc:
        return {"status": "refused", "stop_reason": str(exc), "samples": 0,
                "realtime_factor": 0.0, "tracking_rms_deg": None, "tracking_max_deg": None,
                "max_torque_nm": None, "recording": None}
    summary = run_summary(result, robot, torque_limits_nm=torque_limits_nm)
    summary["realtime_factor"] = float(summary["duration_s"] / max(result.wall_s, 1e-9))
    summary.update(work_summary(result.recording, driver.period_s, robot.joint_names))
    summary["mode"] = "passive" if interaction is None else interaction.settings.mode
    if interaction is not None:
        summary["assistance"] = interaction.mean_assistance()
        summary["repetitions"] = interaction.history
    summary["recording"] = result.recording
    return summary


class _ConsoleInTheLoop(Heartbeat):
    """The console is this loop: it beats every tick, on the driver's clock (virtual time for a
    fast twin), until ``lost_at_s``; from then on the beat's age grows."""

    def __init__(self, driver: Driver, lost_at_s: float):
        self._driver, self._lost_at_s = driver, lost_at_s

    def beat(self) -> None:
        pass

    def age_s(self) -> float:
        return float(self.ages_s(np.array((self._driver.read().t_s,)))[0])

    def ages_s(self, t_s: FloatArray) -> FloatArray:
        return np.where(t_s < self._lost_at_s, 0.0, t_s - self._lost_at_s)
