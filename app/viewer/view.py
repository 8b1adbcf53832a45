"""One browser's 3D view: its own scene (client-scoped), built from a SceneData, and the state of
its mode: preview and replay play or scrub a recorded motion, live follows a session's messages,
posture shows the composer's slider pose.

Every method but the GUI callbacks runs on the viewer's render thread; the callbacks only set
``_scrub_to`` / ``playing`` for the next tick to apply.
"""

from __future__ import annotations

import time
from typing import Any, TypeAlias

import numpy as np
import viser
from numpy.typing import NDArray

from app.viewer.overlays import RomOverlay, active_joints, add_hand_path, add_surroundings
from app.viewer.rig import COMMANDED, MEASURED, ArmRig
from app.viewer.sources import SceneData

SLIDER_EVERY_S = 0.1             # the time slider follows playback at 10 Hz (it is only a cue)
RATE_WINDOW_S = 2.0
CAMERA_POSITION_M = (0.8, 0.95, 0.3)


LiveMessage: TypeAlias = dict[str, Any]
"""A session's live message as the session manager sends it (see :meth:`ClientView.live`)."""


class ClientView:
    """The scene and mode of one connected client."""

    def __init__(self, client: viser.ClientHandle, data: SceneData):
        self.client, self.data = client, data
        robot, scene = data.robot, client.scene
        root = f"/{robot.id}"
        scene.set_up_direction("+z")
        scene.configure_default_lights(True, cast_shadow=False)   # shadows cost the most
        add_surroundings(scene, robot, root=root)
        self.measured = ArmRig(scene, robot, root=root, style=MEASURED)
        self.ghost = None if data.q_cmd is None else ArmRig(
            scene, robot, root=f"/commanded{root}", style=COMMANDED)
        joints = (list(range(robot.dof)) if data.mode == "posture"     # every slider's range
                  else active_joints(data.q_path, [], robot.joint_names))
        self.rom = RomOverlay(scene, robot, root=root, rom_deg=data.rom_deg, joints=joints)
        add_hand_path(scene, robot, data.q_path, root=root)
        shoulder = robot.frames(data.q[0])[1][:3, 3]
        client.camera.position = shoulder + np.array(CAMERA_POSITION_M)
        client.camera.look_at = shoulder + np.array([0.0, 0.15, -0.25])
        client.camera.up_direction = (0.0, 0.0, 1.0)
        self.t_s, self.playing = float(data.t_s[0]), False
        self._scrub_to: float | None = None
        self._last_slider = 0.0
        self._live_times: list[float] = []
        self.updates = 0
        self.shown_q: NDArray[np.float64] | None = None    # the measured arm's pose last drawn
        self.posture_seq = 0                                # the posture scene's pose drawn
        self._gui(data)
        self._pose(data.q[0], None if data.q_cmd is None else data.q_cmd[0])

    # -- GUI ----------------------------------------------------------------------------------
    def _gui(self, data: SceneData) -> None:
        gui = self.client.gui
        gui.add_markdown(f"**{data.mode.title()}** · {data.title}")
        self.status = gui.add_markdown(
            "The arm follows the composer's sliders." if data.mode == "posture"
            else self._status_text(data.status, data.stop_reason))
        legend = ("ROM: green arc, device limits: grey arc, needle: the slider's angle"
                  if data.mode == "posture"
                  else "ROM: green arc, device limits: grey arc, hand path: orange")
        if self.ghost is not None:
            legend = "Measured: blue; commanded: green ghost. " + legend
        gui.add_markdown(legend)
        self.slider: viser.GuiSliderHandle[float] | None = None
        self.play: viser.GuiButtonHandle | None = None
        if data.mode in ("preview", "replay") and len(data.t_s) > 1:
            t0, t1 = float(data.t_s[0]), float(data.t_s[-1])
            self.slider = gui.add_slider("Time (s)", min=round(t0, 2), max=round(t1, 2),
                                         step=0.05, initial_value=round(t0, 2))
            self.play = gui.add_button("Play")

            @self.slider.on_update
            def _(event: viser.GuiEvent[viser.GuiSliderHandle[float]]) -> None:
                if event.client is not None:          # the user scrubbed; ours are None
                    self.playing = False
                    self._scrub_to = float(event.target.value)

            @self.play.on_click
            def _(event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
                self.playing = not self.playing
                if self.playing and self.t_s >= float(self.data.t_s[-1]):
                    self._scrub_to = float(self.data.t_s[0])

    @staticmethod
    def _status_text(status: str | None, reason: str | None) -> str:
        if status is None:
            return "Planned motion: press Play or drag the time."
        text = f"Status: **{status}**"
        return text + (f" — {reason}" if reason else "")

    # -- per tick -------------------------------------------------------------------------------
    def tick(self, dt_s: float) -> None:
        """Advance playback by dt_s [s] (preview loops, replay stops at its end)."""
        data = self.data
        if self._scrub_to is not None:
            self.t_s, self._scrub_to = self._scrub_to, None
        elif self.playing:
            self.t_s += dt_s
            if self.t_s > data.t_s[-1]:
                if data.mode == "preview":
                    self.t_s = float(data.t_s[0])
                else:
                    self.t_s, self.playing = float(data.t_s[-1]), False
        else:
            return
        k = min(int(np.searchsorted(data.t_s, self.t_s)), len(data.t_s) - 1)
        self._pose(data.q[k], None if data.q_cmd is None else data.q_cmd[k])
        now = time.monotonic()
        if self.slider is not None and now - self._last_slider >= SLIDER_EVERY_S:
            self._last_slider = now
            # viser 1.1's value property has a setter (the GUI syncs on assignment), but the
            # slider's props class declares `value` again, which mypy reads as read-only.
            self.slider.value = round(self.t_s, 2)  # type: ignore[misc]

    def live(self, message: LiveMessage) -> None:
        """Apply one live message ({t_s, q_deg, q_cmd_deg, status} or a status change)."""
        if "q_deg" in message:
            self._pose(np.radians(message["q_deg"]), np.radians(message["q_cmd_deg"]))
            now = time.monotonic()
            self._live_times.append(now)
            while self._live_times and now - self._live_times[0] > RATE_WINDOW_S:
                self._live_times.pop(0)
        status = message.get("status")
        if status and (status != "running" or "q_deg" not in message):
            self.status.content = self._status_text(status, message.get("stop_reason"))
        elif status == "running" and self.updates % 25 == 1:
            self.status.content = f"Status: **running** · {self.live_rate_hz():.0f} updates/s"

    def posture(self, q: NDArray[np.float64], seq: int) -> None:
        """Show the composer's pose q (dof,) [rad], number ``seq`` of its scene."""
        self._pose(q, None)
        self.posture_seq = seq

    def live_rate_hz(self) -> float:
        """Live pose updates per second over the last RATE_WINDOW_S."""
        times = self._live_times
        if len(times) < 2:
            return 0.0
        return (len(times) - 1) / max(times[-1] - times[0], 1e-9)

    def _pose(self, q: NDArray[np.float64], q_cmd: NDArray[np.float64] | None) -> None:
        if not np.all(np.isfinite(q)):
            return
        with self.client.atomic():
            self.measured.show(q)
            self.rom.show(q)
            if self.ghost is not None and q_cmd is not None and np.all(np.isfinite(q_cmd)):
                self.ghost.show(q_cmd)
        self.shown_q = np.array(q, dtype=float)
        self.updates += 1
