"""A run's interaction commands, repetition by repetition: what the controller sends in a mode.

The controller asks :meth:`InteractionSchedule.command` for the set-point rows of a stretch of the
motion and calls :meth:`InteractionSchedule.begin_repetition` at each repetition's first tick
(:attr:`boundaries`), where assist-as-needed adapts its assistance from the tracking error of the
repetition just done. Commands depend only on the plan and on what was measured up to the last
boundary, so a fast block driver that cuts its blocks at the boundaries runs exactly the
tick-by-tick run.
"""

from __future__ import annotations

import numpy as np

from app.interaction.modes import ModeSettings, damping_for, full_stiffness
from app.motion.interaction import InteractionCommand

# The position servo carried the arm's weight before the motion phase; in assist the command
# hands that weight over to the patient and the assistance over this time, so a weak arm
# settles into its assistance instead of dropping.
HANDOVER_S = 0.5


class InteractionSchedule:
    """Commands for ``motion`` (q, qd (n, dof)) in the ``settings``' mode. ``boundaries``:
    the ticks where repetitions start (0 first); ``torque_limit_nm``, ``inertia_kg_m2`` (dof,)
    size the assistance; ``assistance`` (dof,) 0..1 carries the level from a previous session
    (default ``assist_initial``); ``arm_weight``: q (n, dof) -> the arm's weight (n, dof)
    [N·m], for the hand-over; ``period_s``: the control period."""

    def __init__(self, settings: ModeSettings, motion, *, boundaries, torque_limit_nm,
                 inertia_kg_m2, arm_weight, period_s: float, assistance=None):
        if not settings.interactive:
            raise ValueError("a schedule is for an interaction mode")
        self.settings, self.motion = settings, motion
        n, dof = motion.q.shape
        self.boundaries = sorted({0, *(int(b) for b in boundaries if 0 < b < n)})
        self._k_full = full_stiffness(torque_limit_nm)
        self._inertia = np.asarray(inertia_kg_m2, float)
        level = settings.assist_initial if assistance is None else assistance
        self.assistance = np.clip(np.broadcast_to(np.asarray(level, float), (dof,)), 0.0,
                                  settings.assist_max).copy()
        self.history: list[dict] = []
        self._zero = np.zeros((0, dof))
        self._start_pose = motion.q[0].copy()
        ticks = max(1, round(HANDOVER_S / period_s))
        # only assist hands over: in transparent and resist the patient carries the arm
        # from the start (a patient who cannot is stopped by the supervisor as it sags)
        ramp = np.clip(1.0 - np.arange(min(ticks, n)) / ticks, 0.0, 1.0)[:, None]
        self._handover = (ramp * arm_weight(motion.q[:len(ramp)]) if settings.mode == "assist"
                          else np.zeros((0, dof)))

    def next_boundary(self, tick: int) -> int:
        """The first boundary after ``tick`` (the motion's length when none)."""
        return next((b for b in self.boundaries if b > tick), len(self.motion.q))

    def begin_repetition(self, tick: int, q_cmd: np.ndarray, q: np.ndarray) -> None:
        """Repetition starting at ``tick``; q_cmd, q ((m, dof) [rad]): the previous
        repetition's recorded reference and measured angles (empty for the first). At the
        motion's end (``tick`` = its length) it only adapts: :attr:`assistance` is then the
        level for the next session."""
        s = self.settings
        if len(q):
            error_deg = np.degrees(np.sqrt(np.mean((q_cmd - q) ** 2, axis=0)))
            self.history[-1]["tracking_rms_deg"] = error_deg.tolist()
            if s.mode == "assist":
                self.assistance = np.clip(s.forgetting_factor * self.assistance
                                          + s.learning_gain_per_deg * error_deg, 0.0,
                                          s.assist_max)
        if tick < len(self.motion.q):
            self.history.append({"tick": int(tick), "assistance": self.assistance.tolist(),
                                 "tracking_rms_deg": None})

    def command(self, start: int, stop: int) -> InteractionCommand:
        """The rows for motion ticks start..stop-1 ((k, dof) each)."""
        s, k = self.settings, stop - start
        dof = self.motion.q.shape[1]
        zeros = np.zeros((k, dof))
        feed = zeros.copy()
        if start < len(self._handover):
            part = self._handover[start:stop]
            feed[:len(part)] = part
        if s.mode == "transparent":
            return InteractionCommand(self.motion.q[start:stop], self.motion.qd[start:stop],
                                      zeros, zeros, feed)
        if s.mode == "assist":
            stiffness = self.assistance * self._k_full
            damping = damping_for(stiffness, self._inertia)
            return InteractionCommand(self.motion.q[start:stop], self.motion.qd[start:stop],
                                      np.broadcast_to(stiffness, (k, dof)).copy(),
                                      np.broadcast_to(damping, (k, dof)).copy(), feed)
        return InteractionCommand(np.broadcast_to(self._start_pose, (k, dof)).copy(), zeros,
                                  np.full((k, dof), s.resist_stiffness_nm_rad),
                                  np.full((k, dof), s.resist_damping_nm_s_rad), feed)

    def mean_assistance(self) -> float:
        """The run's assistance: the mean level over its repetitions and joints (0..1)."""
        if self.settings.mode != "assist" or not self.history:
            return 0.0
        return float(np.mean([h["assistance"] for h in self.history]))
