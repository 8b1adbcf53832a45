"""A joint trajectory made of quintic segments end to end: the planner's one motion type."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from app.exceptions import InvalidInput
from app.trajectory.extrema import quintic_extremes
from app.trajectory.quintic import _D1, _D2


class Samples(NamedTuple):
    """A trajectory sampled at times t_s (n,) [s]: q (n, dof) [rad], qd [rad/s], qdd [rad/s²].

    From :meth:`PiecewiseQuintic.at` the arrays are column-major views of one (3, dof, n) block.
    """

    t_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


class SegmentBounds(NamedTuple):
    """Per segment and joint (S, dof): q_min, q_max [rad], the largest |qd| [rad/s] and |qdd|."""

    q_min: np.ndarray
    q_max: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray


class PiecewiseQuintic:
    """Segments k = 0..S-1 on [start_s[k], start_s[k] + duration_s[k]]; b (S, 6, dof) holds each
    segment's coefficients in its normalised time s = (t - start_s[k]) / duration_s[k]."""

    def __init__(self, durations_s: np.ndarray, coefficients: np.ndarray):
        self.durations_s = np.asarray(durations_s, dtype=float)
        self.coefficients = np.asarray(coefficients, dtype=float)
        S = len(self.durations_s)
        if S == 0 or self.coefficients.shape[:2] != (S, 6) or np.any(self.durations_s <= 0):
            raise InvalidInput("segments", f"{S} durations, coefficients "
                               f"{self.coefficients.shape}",
                               "at least one segment of positive duration; coefficients "
                               "(S, 6, dof)")
        self.start_s = np.concatenate([[0.0], np.cumsum(self.durations_s)[:-1]])
        self.duration_s = float(self.start_s[-1] + self.durations_s[-1])
        self.dof = self.coefficients.shape[2]
        T = self.durations_s[:, None, None]
        # Derivative coefficients in s, already divided by T and T²: rows of qd and qdd in s.
        self._bd = self.coefficients[:, 1:] * _D1[None, :, None] / T
        self._bdd = self.coefficients[:, 2:] * _D2[None, :, None] / (T * T)
        stacked = np.zeros((S, 6, 3 * self.dof))               # [q | qd | qdd] per power of s
        stacked[:, :, :self.dof] = self.coefficients
        stacked[:, :5, self.dof:2 * self.dof] = self._bd
        stacked[:, :4, 2 * self.dof:] = self._bdd
        self._stacked_t = np.ascontiguousarray(np.swapaxes(stacked, 1, 2))   # (S, 3 dof, 6)

    def __repr__(self) -> str:
        return (f"PiecewiseQuintic({len(self.durations_s)} segments, dof={self.dof}, "
                f"duration_s={self.duration_s:.3f})")

    @property
    def breaks_s(self) -> np.ndarray:
        """The S + 1 segment boundaries [s]."""
        return np.append(self.start_s, self.duration_s)

    def at(self, t: ArrayLike) -> Samples:
        """(q, qd, qdd), each (n, dof), at times t (n,) in [0, duration_s] [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise InvalidInput("t", f"shape {t.shape}", "a finite scalar or vector (n,) [s]")
        if t.size and (t.min() < 0.0 or t.max() > self.duration_s * (1 + 1e-12)):
            raise InvalidInput("t", [float(t.min()), float(t.max())],
                               f"times within [0, {self.duration_s}] s")
        order = None
        if t.size > 1 and np.any(t[1:] < t[:-1]):
            order = np.argsort(t, kind="stable")
            t = t[order]
        q, qd, qdd = (block.T for block in self.channels(t))
        if order is not None:
            inverse = np.empty_like(order)
            inverse[order] = np.arange(order.size)
            t, q, qd, qdd = t[inverse], q[inverse], qd[inverse], qdd[inverse]
        return Samples(t, q, qd, qdd)

    def channels(self, t: np.ndarray) -> np.ndarray:
        """q, qd, qdd at sorted times t (n,) as one array (3, dof, n), time along rows.

        Each segment owns one contiguous slice of the sorted samples, so one matrix product per
        segment gives all three, with no gathering of coefficients per sample; time runs along
        contiguous memory, so reductions over time are fast.
        """
        powers = np.empty((6, t.size))                         # rows: s^0 .. s^5
        powers[0] = 1.0
        out = np.empty((3 * self.dof, t.size))
        edges = np.searchsorted(t, self.breaks_s[1:-1], side="left")
        for seg, (lo, hi) in enumerate(zip([0, *edges], [*edges, t.size])):
            if hi > lo:
                p = powers[:, lo:hi]
                np.subtract(t[lo:hi], self.start_s[seg], out=p[1])
                p[1] *= 1.0 / self.durations_s[seg]
                for i in range(2, 6):
                    np.multiply(p[i - 1], p[1], out=p[i])
                np.matmul(self._stacked_t[seg], p, out=out[:, lo:hi])
        return out.reshape(3, self.dof, t.size)

    def sample(self, rate_hz: float) -> Samples:
        """Samples every 1/rate_hz s from 0, plus the final instant when it falls between."""
        return self.at(sample_times(self.duration_s, rate_hz))

    def bounds(self) -> SegmentBounds:
        """Exact per-segment extremes of q, |qd| and |qdd| (see :mod:`extrema`)."""
        return SegmentBounds(*quintic_extremes(self.coefficients, self.durations_s))


def sample_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """0, 1/rate, 2/rate, ... up to duration_s, and duration_s itself if the grid misses it."""
    return sample_window(duration_s, rate_hz, 0, sample_count(duration_s, rate_hz))


def sample_count(duration_s: float, rate_hz: float) -> int:
    """How many times :func:`sample_times` gives, without making them."""
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise InvalidInput("rate_hz", rate_hz, "a finite sampling rate > 0 Hz")
    n = int(np.floor(duration_s * rate_hz + 1e-9))
    return n + 1 + int(duration_s - n / rate_hz > 1e-9 / rate_hz)


def sample_window(duration_s: float, rate_hz: float, start: int, stop: int) -> np.ndarray:
    """Times ``start`` to ``stop`` (exclusive) of :func:`sample_times`, bit for bit the same,
    made alone: a long motion is sampled a window at a time."""
    t = np.arange(start, stop) / rate_hz
    last = sample_count(duration_s, rate_hz) - 1
    if start <= last < stop:
        t[last - start] = duration_s
    return np.minimum(t, duration_s)


def boundary_jumps(trajectory: PiecewiseQuintic) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At each of the S - 1 inner breaks: |jump| (S-1, dof) of q, qd and qdd between the end of
    segment k and the start of segment k + 1 (zero for a C2 trajectory, up to round-off)."""
    b, bd, bdd = trajectory.coefficients, trajectory._bd, trajectory._bdd
    return (np.abs(b[:-1].sum(axis=1) - b[1:, 0]),
            np.abs(bd[:-1].sum(axis=1) - bd[1:, 0]),
            np.abs(bdd[:-1].sum(axis=1) - bdd[1:, 0]))
