"""The live 3D view: a Viser server on the viewer port, one client-scoped scene per browser.

A browser asks for a scene by the websocket path the dashboard gives its iframe
(``/?websocket=ws://HOST:PORT/<mode>/<id>/<ticket>``); the ticket is an HMAC of mode and id under
a key made at start-up, handed out only by the authenticated API (``GET /api/v1/viewer/scene``),
so the unauthenticated viewer port shows nothing nobody asked the console for.

The viewer is a subscriber and owns nothing: the session manager's listener appends to a
bounded deque (never blocks; the oldest message drops when it is full) and the viewer's own
render thread drains it, poses the live views, plays the previews and replays, and poses the
posture views with the composer's newest pose (``app.viewer.postures``).
"""

from __future__ import annotations

import collections
import hashlib
import hmac
import logging
import secrets
import threading
import time

import viser

import numpy as np
from numpy.typing import NDArray

from app.storage import Storage

from app.viewer.postures import PostureScenes, PostureTarget
from app.viewer.sources import MODES, load_scene
from app.viewer.view import ClientView, LiveMessage

log = logging.getLogger(__name__)

RENDER_HZ = 120.0               # above the 50 Hz stream, so bursts are rarely merged
INBOX_SIZE = 256                  # ~5 s of 50 Hz messages; a stalled render thread drops the oldest


class LiveViewer:
    """The viewer: ``start()``, ``scene_path(mode, id)``, ``offer(sid, message)``, ``stop()``."""

    def __init__(self, *, storage: Storage, host: str = "127.0.0.1", port: int = 8080):
        self.storage, self.host, self.requested_port = storage, host, port
        self._key = secrets.token_bytes(32)
        self._inbox: collections.deque[tuple[int, LiveMessage]] = collections.deque(
            maxlen=INBOX_SIZE)
        self._views: dict[int, ClientView] = {}
        self.postures = PostureScenes()
        self._lock = threading.Lock()          # guards _views only
        self._running = False
        self.server: viser.ViserServer | None = None

    # -- lifecycle ----------------------------------------------------------------------------
    def start(self) -> LiveViewer:
        self.server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
        self.server.gui.configure_theme(show_logo=False, show_share_button=False,
                                        brand_color=(30, 90, 160))
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)
        self._running = True
        self._thread = threading.Thread(target=self._render_loop, name="viewer-render",
                                        daemon=True)
        self._thread.start()
        if self.port != self.requested_port:
            log.warning("viewer port %d was busy; the 3D view listens on %d",
                        self.requested_port, self.port)
        return self

    def stop(self) -> None:
        if not self._running:
            return
        self._running = False
        self._thread.join(timeout=2)
        self._started().stop()

    @property
    def port(self) -> int:
        """The port actually bound (Viser takes the next free one when the asked one is busy)."""
        return self._started().get_port()

    # -- what the dashboard and the session manager call -----------------------------------------
    def scene_path(self, mode: str, item_id: int) -> str:
        """The websocket path of a view: ``/<mode>/<id>/<ticket>``."""
        if mode not in MODES:
            raise ValueError(f"unknown view mode {mode!r}; one of {', '.join(MODES)}")
        return f"/{mode}/{int(item_id)}/{self._ticket(mode, int(item_id))}"

    def offer(self, session_id: int, message: LiveMessage) -> None:
        """The session manager's listener: returns at once, whatever the render thread does."""
        self._inbox.append((session_id, message))

    def open_posture(self, patient_id: int, robot_id: str, q: NDArray[np.float64]) -> int:
        """A posture scene for the composer showing q (dof,) [rad]; its id (for
        ``scene_path("posture", id)`` and :meth:`show_posture`)."""
        return self.postures.open(patient_id, robot_id, q)

    def posture_target(self, scene_id: int) -> PostureTarget:
        """The scene's patient, robot and pose (LookupError when it is not open)."""
        return self.postures.target(scene_id)

    def show_posture(self, scene_id: int, q: NDArray[np.float64]) -> None:
        """The composer's new pose q (dof,) [rad]: returns at once; the render thread draws
        it in the scene's views at its next tick (RENDER_HZ)."""
        self.postures.show(scene_id, q)

    def shown_q(self, mode: str, item_id: int) -> list[NDArray[np.float64] | None]:
        """The pose [rad] each connected view of (mode, id) drew last (None: none yet)."""
        with self._lock:
            return [v.shown_q for v in self._views.values()
                    if (v.data.mode, v.data.item_id) == (mode, item_id)]

    def live_rate_hz(self, session_id: int) -> float:
        """Live pose updates per second drawn for ``session_id`` (the best of its views)."""
        with self._lock:
            views = [v for v in self._views.values()
                     if v.data.mode == "live" and v.data.item_id == session_id]
        return max((v.live_rate_hz() for v in views), default=0.0)

    def clients(self) -> dict[int, tuple[str, int]]:
        """Connected views: client id -> (mode, id)."""
        with self._lock:
            return {cid: (v.data.mode, v.data.item_id) for cid, v in self._views.items()}

    def _started(self) -> viser.ViserServer:
        if self.server is None:
            raise RuntimeError("the viewer is not started: call start() first")
        return self.server

    # -- clients --------------------------------------------------------------------------------
    def _ticket(self, mode: str, item_id: int) -> str:
        digest = hmac.new(self._key, f"{mode}/{item_id}".encode(), hashlib.sha256).digest()
        return digest[:16].hex()

    def _requested(self, path: str) -> tuple[str, int] | None:
        parts = path.partition("?")[0].strip("/").split("/")
        if len(parts) != 3 or parts[0] not in MODES or not parts[1].isdigit():
            return None
        mode, item_id = parts[0], int(parts[1])
        if not hmac.compare_digest(parts[2], self._ticket(mode, item_id)):
            return None
        return mode, item_id

    def _connected(self, client: viser.ClientHandle) -> None:
        wanted = self._requested(_request_path(self._started(), client.client_id))
        if wanted is None:
            client.gui.add_markdown("Open the 3D view from the console's dashboard: this link "
                                    "is not one it gave.")
            return
        db = self.storage.connect()
        try:
            mode, item_id = wanted
            posture = self.postures.target(item_id) if mode == "posture" else None
            view = ClientView(client, load_scene(db, mode, item_id, posture=posture))
            if posture is not None:
                view.posture_seq = posture.seq
        except LookupError as exc:
            client.gui.add_markdown(f"Nothing to show: {exc}.")
            return
        except Exception:
            log.exception("3D view %s/%s could not be built", *wanted)
            client.gui.add_markdown("The 3D view could not be built; the console logged why.")
            return
        finally:
            db.close()
        with self._lock:
            self._views[client.client_id] = view
        if client.client_id not in self._started().get_clients():    # it left while being built
            self._disconnected(client)

    def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._views.pop(client.client_id, None)

    # -- the render thread ------------------------------------------------------------------------
    def _render_loop(self) -> None:
        period = 1.0 / RENDER_HZ
        last = time.monotonic()
        while self._running:
            now = time.monotonic()
            dt, last = now - last, now
            try:
                self._render(dt)
            except Exception:                  # a broken view must not stop the others
                log.exception("3D view render failed")
            time.sleep(max(0.0, period - (time.monotonic() - now)))

    def _render(self, dt_s: float) -> None:
        poses: dict[int, LiveMessage] = {}
        changes: dict[int, list[LiveMessage]] = {}
        while self._inbox:
            session_id, message = self._inbox.popleft()
            if "q_deg" in message:
                poses[session_id] = message          # only the newest pose is drawn
            else:
                changes.setdefault(session_id, []).append(message)
        with self._lock:
            views = list(self._views.values())
        for view in views:
            if view.data.mode == "posture":
                self._follow_posture(view)
                continue
            if view.data.mode != "live":
                view.tick(dt_s)
                continue
            sid = view.data.item_id
            if sid in poses:
                view.live(poses[sid])
            for message in changes.get(sid, ()):
                view.live(message)

    def _follow_posture(self, view: ClientView) -> None:
        try:
            target = self.postures.target(view.data.item_id)
        except LookupError:
            return                              # dropped from the registry: the view stays
        if target.seq != view.posture_seq:
            view.posture(target.q, target.seq)


def _request_path(server: viser.ViserServer, client_id: int) -> str:
    """The path the client's websocket asked for. Viser 1.1 keeps each connection (a
    ``websockets`` ServerConnection) by client id; its public API does not expose the request,
    hence this one private read (pinned by the ``viser>=1.1,<1.2`` dependency, and tested)."""
    connection = server._websock_server._live_connections.get(client_id)
    request = getattr(connection, "request", None)
    return getattr(request, "path", "") or ""
