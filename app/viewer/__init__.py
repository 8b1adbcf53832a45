"""The live 3D view (Viser): the exoskeleton drawn from the same D-H chain as ``fk``, the
patient's arm, the ROM of the active joints, the prescribed hand path and a ghost arm at the
commanded pose; preview, live and replay views, one per browser.

``start_viewer(...)`` starts it beside the API (the app's lifespan, when
``settings.start_viewer``; the API's ``GET /api/v1/viewer/scene`` finds it there);
``LiveViewer`` is the server, ``ArmRig`` one drawn arm. Nothing here imports the API.
"""

from app.viewer.rig import ArmRig, node_names
from app.viewer.server import LiveViewer


def start_viewer(*, storage, host: str, port: int, sessions=None) -> LiveViewer:
    """Start the viewer on ``port`` and subscribe it to the session manager's live messages
    (``sessions``: the manager, if motion runs)."""
    viewer = LiveViewer(storage=storage, host=host, port=port).start()
    if sessions is not None:
        sessions.add_listener(viewer.offer)
    return viewer


__all__ = ["ArmRig", "LiveViewer", "node_names", "start_viewer"]
