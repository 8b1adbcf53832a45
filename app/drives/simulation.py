"""Simulated drives for a whole robot: one SimulatedDrive per joint of the site file, on a bus
of their own (their own canopen Network), with the clock that runs their heartbeat consumers."""

from __future__ import annotations

import threading
import time

import numpy as np

from app.drives.bus import open_network, reader_threads, use_realtime_priority
from app.drives.simulated_drive import SimulatedDrive
from app.drives.site import DriveSite

_CONSUMER_TICK_S = 0.002


class SimulatedDrives:
    """One simulated drive per joint of ``site``, joints at ``q0`` [rad] (dof,), on a bus of
    their own at ``interface``/``channel``. ``drive_options`` go to every SimulatedDrive."""

    def __init__(self, site: DriveSite, *, interface: str, channel, q0,
                 priority: int | None = None, **drive_options):
        self.site = site
        self.network = open_network(interface=interface, channel=channel, bitrate=site.bitrate)
        # Real drives are hardware of their own: the OS must not keep their stand-ins waiting.
        use_realtime_priority(priority, reader_threads(self.network))
        q0 = np.broadcast_to(np.asarray(q0, dtype=float), (len(site.joints),))
        self.drives = [SimulatedDrive(self.network, joint, site.eds_path, q0=float(q),
                                      **drive_options) for joint, q in zip(site.joints, q0)]
        for drive in self.drives:
            drive.boot()
        self._stop = threading.Event()
        self._clock = threading.Thread(target=self._run, name="simulated drive clock",
                                       daemon=True)
        self._clock.start()
        use_realtime_priority(priority, [self._clock])

    def __getitem__(self, joint: int | str) -> SimulatedDrive:
        """A drive by joint index or joint id."""
        if isinstance(joint, str):
            return next(d for d in self.drives if d.joint == joint)
        return self.drives[joint]

    def __iter__(self):
        return iter(self.drives)

    def __len__(self) -> int:
        return len(self.drives)

    def _run(self) -> None:
        while not self._stop.wait(_CONSUMER_TICK_S):
            now = time.time()
            for drive in self.drives:
                drive.check_master(now)
                drive.free_run()

    def close(self) -> None:
        if self._stop.is_set():
            return
        self._stop.set()
        self._clock.join(timeout=1.0)
        for drive in self.drives:
            drive.kill()
        self.network.disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
