"""The motion phase of a run's samples, from a dry run's recording or a session's stored samples:
what the ROM assessment and teaching by demonstration read."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from app.motion.samples import PHASES, SampleBlock

if TYPE_CHECKING:                    # types only
    from app.control.recording import Recording

_MOTION = PHASES.index("motion")


class MotionSamples(NamedTuple):
    """t_s (n,) [s] and the measured q (n, dof) [rad] of the motion phase."""

    t_s: NDArray[np.float64]
    q: NDArray[np.float64]


def motion_samples(source: Recording | SampleBlock) -> MotionSamples:
    """The motion phase of ``source``: an :class:`app.control.recording.Recording` or a stored
    :class:`SampleBlock` (``app.storage.samples.read_samples``)."""
    if isinstance(source, SampleBlock):
        if not source.n:
            return MotionSamples(np.zeros(0), np.zeros((0, 0)))
        moving = source.phase_names() == "motion"
        return MotionSamples(source.t_s[moving], source.values["q"][moving])
    if not source.n:
        return MotionSamples(np.zeros(0), np.zeros((0, source.dof)))
    moving = source.phase == _MOTION
    return MotionSamples(source.t_s[moving], source.q[moving])
