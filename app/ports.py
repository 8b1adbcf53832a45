"""A free TCP port on the loopback interface, for the embedded server, the 3D view in tests and
the throw-away PostgreSQL cluster. (Free when asked: a caller binds it soon after.)"""

from __future__ import annotations

import socket


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])
