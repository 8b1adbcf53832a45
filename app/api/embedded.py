"""A console served from a thread of this process, on a free local port: for benchmarks and
end-to-end tests that need the real uvicorn server."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import uvicorn

from app.api.app import create_app
from app.api.settings import Settings
from app.ports import free_port


@dataclass
class EmbeddedServer:
    url: str
    settings: Settings
    server: uvicorn.Server
    thread: threading.Thread

    @property
    def app(self):
        return self.server.config.app

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


def serve_in_thread(settings: Settings, *, timeout_s: float = 20.0) -> EmbeddedServer:
    """Start uvicorn on ``create_app(settings)`` and return once it accepts connections."""
    port = free_port()
    config = uvicorn.Config(create_app(settings), host="127.0.0.1", port=port,
                            log_level="warning", access_log=False)
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, name=f"uvicorn-{port}", daemon=True)
    thread.start()
    deadline = time.monotonic() + timeout_s
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the embedded server did not start")
        time.sleep(0.02)
    return EmbeddedServer(f"http://127.0.0.1:{port}", settings, server, thread)
