"""``rehab bench``: timings of the hot paths, one suite module per area.

Each suite module defines ``run(*, quick: bool) -> list[Timing]``. Targets are checked here, by
benchmarks, never by timed unit tests.
"""

from __future__ import annotations

import time
from typing import NamedTuple
from collections.abc import Callable

# The suites, by name (each a module of this package, imported when it runs: app.bench.suites).
SUITE_NAMES = ("kinematics", "accuracy", "trajectory", "twin", "api", "control", "reports",
               "drives", "recording", "mocap", "sessions", "interaction")


class Timing(NamedTuple):
    """One measurement: ``per_item_s`` per ``item`` over ``n`` items; ``target_s`` if any."""

    suite: str
    name: str
    n: int
    item: str
    per_item_s: float
    target_s: float | None = None

    @property
    def meets_target(self) -> bool | None:
        return None if self.target_s is None else self.per_item_s <= self.target_s


def best_of(fn: Callable[[], object], *, repeat: int, number: int = 1) -> float:
    """Best wall time [s] of ``number`` calls of ``fn``, over ``repeat`` rounds, per call."""
    fn()  # warm caches and lazy imports
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - start) / number)
    return best
