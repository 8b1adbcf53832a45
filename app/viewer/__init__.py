"""The live 3D view (Viser): the exoskeleton drawn from the same D-H chain as ``fk``, the
patient's arm, the ROM of the active joints, the prescribed hand path and a ghost arm at the
commanded pose; preview, live and replay views, one per browser.

``start_viewer(...)`` starts it beside the API (the app's lifespan, when
``settings.start_viewer``; the API's ``GET /api/v1/viewer/scene`` finds it there);
``LiveViewer`` is the server, ``ArmRig`` one drawn arm. Nothing here imports the API.
"""

from collections.abc import Callable
from typing import Protocol

from app.storage import Storage
from app.viewer.rig import ArmRig, node_names
from app.viewer.server import LiveViewer
from app.viewer.view import LiveMessage


class LiveMessages(Protocol):
    """What the viewer subscribes to (the session manager, which sits above the viewer)."""

    def add_listener(self, listener: Callable[[int, LiveMessage], None]) -> None: ...


def start_viewer(*, storage: Storage, host: str, port: int,
                 sessions: LiveMessages | None = None) -> LiveViewer:
    """Start the viewer on ``port`` and subscribe it to the session manager's live messages
    (``sessions``: the manager, if motion runs)."""
    viewer = LiveViewer(storage=storage, host=host, port=port).start()
    if sessions is not None:
        sessions.add_listener(viewer.offer)
    return viewer


__all__ = ["ArmRig", "LiveViewer", "node_names", "start_viewer"]
