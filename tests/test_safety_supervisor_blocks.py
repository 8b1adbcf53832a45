"""Checked in blocks (a fast twin) or tick by tick (a robot), the supervisor stops at the same
sample for the same reason: property-based, over sequences with every kind of fault in them."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.control.driver import JointStates
from app.safety import SafetyLimits, Supervisor

N = 3
PERIOD = 1e-3


def _limits():
    r = math.radians
    return SafetyLimits(q_lo=np.full(N, -1.0), q_hi=np.full(N, 1.0), qd_max=np.full(N, r(30)),
                        qdd_max=np.full(N, r(200)), interaction_max=np.full(N, 5.0),
                        measured_accel_max=r(600))


def _weight(q):
    """A stand-in for the arm's weight: smooth in the pose, up to 2 N·m."""
    return 2.0 * np.sin(3.0 * q)


@st.composite
def runs(draw):
    """A run of samples: mostly healthy motion, with any of the faults spliced in."""
    n = draw(st.integers(1, 160))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    qd_cmd = np.cumsum(rng.normal(0, 0.004, (n, N)), axis=0)
    q_cmd = np.cumsum(qd_cmd * PERIOD, axis=0) + rng.uniform(-0.5, 0.5, N)
    q = q_cmd + rng.normal(0, 0.002, (n, N))
    qd = qd_cmd + rng.normal(0, 0.003, (n, N))
    tau = rng.normal(0, 1.0, (n, N))
    t = np.arange(n) * PERIOD
    seq = np.arange(n)
    age = np.full(n, 0.01)
    for fault in draw(st.lists(st.sampled_from(
            ["stale", "frozen", "late", "same_time", "nan", "spike", "heartbeat", "rom",
             "fast", "jerk"]), max_size=3)):
        k = int(rng.integers(0, n))
        span = slice(k, min(n, k + int(rng.integers(1, 80))))
        j = int(rng.integers(0, N))
        if fault == "stale":
            seq[span], t[span], q[span], qd[span] = seq[k], t[k], q[k], qd[k]
        elif fault == "frozen":
            q[span] = q[k]
        elif fault == "late":
            t[k:] += PERIOD * int(rng.integers(1, 40))
        elif fault == "same_time":
            t[span] = t[k]
        elif fault == "nan":
            [q, qd, tau, q_cmd][int(rng.integers(0, 4))][k, j] = np.nan
        elif fault == "spike":
            tau[span, j] += rng.choice([-1, 1]) * 6.0
        elif fault == "heartbeat":
            age[k:] = 0.19 + np.arange(n - k) * PERIOD
        elif fault == "rom":
            q[span, j] = 1.0 + math.radians(2.5)
        elif fault == "fast":
            qd_cmd[span, j] = math.radians(31)
        elif fault == "jerk":
            qd[k:, j] += 0.2
    faulted = draw(st.booleans())
    cuts = sorted(set(draw(st.lists(st.integers(1, max(1, n - 1)), max_size=12))))
    return t, seq, q, qd, tau, q_cmd, qd_cmd, age, faulted, [c for c in cuts if c < n]


@settings(max_examples=300, deadline=None)
@given(runs())
def test_blocks_and_ticks_stop_at_the_same_sample_for_the_same_reason(run):
    t, seq, q, qd, tau, q_cmd, qd_cmd, age, faulted, cuts = run
    n = len(t)
    qdd_cmd = np.zeros_like(q_cmd)
    fault = "overcurrent" if faulted else None

    one = Supervisor(_limits(), ("a", "b", "c"), PERIOD, arm_weight=_weight)
    by_tick = None
    for k in range(n):
        states = JointStates(t[k:k + 1], seq[k:k + 1], q[k:k + 1], qd[k:k + 1], tau[k:k + 1],
                             tau[k:k + 1], fault if k == n - 1 else None)
        hit = one.check_block(states, q_cmd[k:k + 1], qd_cmd[k:k + 1], qdd_cmd[k:k + 1],
                              age[k:k + 1])
        if hit is not None:
            by_tick = (k, hit[1])
            break

    blocks = Supervisor(_limits(), ("a", "b", "c"), PERIOD, arm_weight=_weight)
    by_block = None
    for lo, hi in zip([0, *cuts], [*cuts, n]):
        states = JointStates(t[lo:hi], seq[lo:hi], q[lo:hi], qd[lo:hi], tau[lo:hi],
                             tau[lo:hi], fault if hi == n else None)
        hit = blocks.check_block(states, q_cmd[lo:hi], qd_cmd[lo:hi], qdd_cmd[lo:hi],
                                 age[lo:hi])
        if hit is not None:
            by_block = (lo + hit[0], hit[1])
            break

    if by_tick is None:
        assert by_block is None
        return
    (k1, e1), (k2, e2) = by_tick, by_block
    assert (k1, e1.kind, e1.joint, e1.t_s) == (k2, e2.kind, e2.joint, e2.t_s)
    if e1.value is not None and math.isfinite(e1.value):
        assert e2.value == np.float64(e1.value) or abs(e2.value - e1.value) <= 1e-9


@pytest.mark.parametrize("n,steps_s", [
    (300, [0.0, 1e-3, 1e-3, 1e-3, 7e-3]),           # repeats and late ticks
    (3000, [1e-3]),                                 # a dry run's long block
    (400, [1e-3, 1e-3, 2.0]),                       # gaps of 100 time constants
])
def test_an_acceleration_estimate_over_a_block_is_the_tick_by_tick_one(n, steps_s):
    from app.safety.acceleration import MeasuredAcceleration

    rng = np.random.default_rng(3)
    t = np.cumsum(rng.choice(steps_s, n))
    qd = np.cumsum(rng.normal(0, 0.05, (n, N)), axis=0)
    block, tick = MeasuredAcceleration(N), MeasuredAcceleration(N)
    whole = block.update(t, qd)
    one_by_one = np.vstack([tick.update(t[k:k + 1], qd[k:k + 1]) for k in range(n)])
    assert np.all(np.isfinite(whole))
    assert np.array_equal(whole, one_by_one)        # the same recurrence: bit for bit
    # the filter itself: a <- (1 - f) a + f (qd - qd_prev) / dt over the accepted samples
    a, t_last, v_last = np.zeros(N), None, None
    for k in range(n):
        if t_last is not None and t[k] > t_last:
            dt = t[k] - t_last
            f = dt / (0.02 + dt)
            a = (1 - f) * a + f * (qd[k] - v_last) / dt
        if t_last is None or t[k] > t_last:
            t_last, v_last = t[k], qd[k]
        assert np.allclose(whole[k], a, rtol=1e-12, atol=1e-12)


def test_a_non_finite_sample_spoils_the_acceleration_estimate_from_itself_on_only():
    from app.safety.acceleration import MeasuredAcceleration

    t = np.arange(10) * PERIOD
    qd = np.tile(np.linspace(0, 0.1, 10)[:, None], (1, N))
    for bad in (np.nan, np.inf):
        spoiled = qd.copy()
        spoiled[4, 1] = bad
        a = MeasuredAcceleration(N).update(t, spoiled)
        assert np.all(np.isfinite(a[:4])) and not np.any(np.isfinite(a[4:, 1]))
        assert np.all(np.isfinite(a[:, [0, 2]]))
    late_time = t.copy()
    late_time[5] = np.nan                             # a bad clock: the sample is skipped
    filt = MeasuredAcceleration(N)
    a = filt.update(late_time, qd)
    assert np.array_equal(a[5], a[4]) and np.all(np.isfinite(a))
    assert np.all(np.isnan(MeasuredAcceleration(N).update(t[:1], np.full((1, N), np.inf))))


def test_the_arm_weight_is_evaluated_once_per_4_ms_cell_and_held_between():
    from app.safety.arm_weight import HeldArmWeight

    calls = []

    def model(q):
        calls.append(len(q))
        return np.cumsum(q, axis=1)

    t = np.arange(40) * PERIOD
    q = np.random.default_rng(1).uniform(-1, 1, (40, N))
    block, tick = HeldArmWeight(model, N), HeldArmWeight(model, N)
    whole = block.update(t, q)
    assert sum(calls) == 10                          # samples 0, 4, 8, ...: one per cell
    one_by_one = np.vstack([tick.update(t[k:k + 1], q[k:k + 1]) for k in range(40)])
    assert np.array_equal(whole, one_by_one)
    assert np.array_equal(whole[5], np.cumsum(q[4]))  # held from the cell's first sample
    nan_time = block.update(np.array([np.nan]), q[:1])
    assert np.array_equal(nan_time[0], np.cumsum(q[0]))   # a bad clock re-evaluates
