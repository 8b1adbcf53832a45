"""A throw-away PostgreSQL cluster, for the tests and ``rehab bench``: the real engine.

:func:`start_cluster` runs ``initdb`` in a new temporary folder (owned by the ``postgres``
system user when run as root: PostgreSQL refuses to run as root), starts ``postgres`` on a free
local port with its unix socket in that folder; :func:`stop_cluster` stops it and removes the
folder. ``Cluster.new_database()`` is a new database (from a template migrated once, unless
``migrated=False``). For tests durability is off (fsync, synchronous commit, full-page writes); the benchmark's is
durable, as a hospital's server.
"""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import psycopg

from app.exceptions import ConsoleError
from app.ports import free_port
from app.storage import Storage

BINARIES = ("initdb", "pg_ctl", "postgres")
SUPERUSER = "rehab"
TEMPLATE = "rehab_migrated"


class ClusterUnavailable(ConsoleError):
    """PostgreSQL's server programs are not installed."""


def _as_owner(command: list[str]) -> list[str]:
    return ["runuser", "-u", "postgres", "--", *command] if os.geteuid() == 0 else command


@dataclass
class Cluster:
    folder: Path
    port: int
    _names: itertools.count = field(default_factory=itertools.count)

    def url(self, dbname: str) -> str:
        return f"postgresql://{SUPERUSER}@127.0.0.1:{self.port}/{dbname}"

    def admin(self) -> psycopg.Connection:
        return psycopg.connect(self.url("postgres"), autocommit=True)

    def new_database(self, *, migrated: bool = True) -> str:
        """The URL of a new, empty database (with every migration applied unless not
        ``migrated``)."""
        name = f"test_{next(self._names)}"
        with self.admin() as conn:
            conn.execute(f"CREATE DATABASE {name} TEMPLATE "
                         f"{TEMPLATE if migrated else 'template0'}")
        return self.url(name)

    def run(self, command: list[str], **options) -> subprocess.CompletedProcess:
        return subprocess.run(_as_owner(command), check=True, capture_output=True, text=True,
                              **options)


def start_cluster(*, durable: bool = False) -> Cluster:
    """A new cluster; ``durable``: fsync and synchronous commit on, as a real server runs (for
    benchmarks), else off (tests: nothing of it outlives the run)."""
    missing = [name for name in BINARIES if shutil.which(name) is None]
    if missing:
        raise ClusterUnavailable(f"PostgreSQL binaries not on the PATH: {', '.join(missing)} "
                                 "(install PostgreSQL 15: initdb, pg_ctl, postgres)")
    folder = Path(tempfile.mkdtemp(prefix="rehab-pg-"))
    if os.geteuid() == 0:
        shutil.chown(folder, "postgres", "postgres")
    cluster = Cluster(folder, free_port())
    cluster.run(["initdb", "-D", str(folder / "data"), "-U", SUPERUSER, "-A", "trust",
                 "-E", "UTF8", "--locale=C.UTF-8", "--no-sync"])
    options = (f"-p {cluster.port} -k {folder} -c listen_addresses=127.0.0.1 "
               "-c max_connections=300 -c shared_buffers=64MB")
    if not durable:
        options += " -c fsync=off -c synchronous_commit=off -c full_page_writes=off"
    cluster.run(["pg_ctl", "-D", str(folder / "data"), "-l", str(folder / "server.log"),
                 "-o", options, "-w", "-t", "60", "start"])
    with cluster.admin() as conn:
        conn.execute(f"CREATE DATABASE {TEMPLATE}")
    Storage(cluster.url(TEMPLATE)).migrate()
    return cluster


def stop_cluster(cluster: Cluster) -> None:
    try:
        cluster.run(["pg_ctl", "-D", str(cluster.folder / "data"), "-m", "immediate", "-w",
                     "stop"])
    finally:
        shutil.rmtree(cluster.folder, ignore_errors=True)
