"""The envelope's compiled search for the first sample outside it finds the sample the numpy
packed comparison finds, and names the same violation: property-based, over blocks of samples
with values just inside and just outside every bound, NaN and infinities at random ticks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.envelope import MotionEnvelope
from app.envelope.checker import CAP_RTOL, POSITION_TOL_RAD
from app.kinematics import load_robot
from app.trajectory import RomProfile

_ENVELOPES = {}


def _envelope(robot_id: str, which: str) -> MotionEnvelope:
    if (robot_id, which) not in _ENVELOPES:
        robot = load_robot(robot_id)
        commanded = MotionEnvelope.for_rom(robot, RomProfile.for_robot(robot))
        _ENVELOPES[robot_id, which] = (commanded if which == "commanded" else
                                       commanded.widened(math.radians(2), speed_factor=1.5))
    return _ENVELOPES[robot_id, which]


def _edges(lo: float, hi: float, tol: float) -> list[float]:
    """Values on either side of each bound as the check draws it, and non-finite ones."""
    return [lo - tol, hi + tol, lo - 2 * tol - 1e-12, hi + 2 * tol + 1e-12, lo - 1.0,
            hi + 1.0, np.nan, np.inf, -np.inf]


@st.composite
def blocks(draw):
    robot_id = draw(st.sampled_from(["exo6", "exo7"]))
    which = draw(st.sampled_from(["commanded", "measured"]))
    env = _envelope(robot_id, which)
    n = draw(st.integers(1, 300))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dof = len(env.q_lo)
    # mostly inside: angles near mid-range (the twist inside too), rates within their caps
    span = env.q_hi - env.q_lo
    q = env.q_lo + span * (0.45 + 0.1 * rng.random((n, dof)))
    qd = None if env.qd_max is None else env.qd_max * rng.uniform(-0.9, 0.9, (n, dof))
    qdd = None if env.qdd_max is None else env.qdd_max * rng.uniform(-0.9, 0.9, (n, dof))
    for _ in range(draw(st.integers(0, 4))):
        k, j = int(rng.integers(0, n)), int(rng.integers(0, dof))
        kind = draw(st.sampled_from(["angle", "velocity", "acceleration", "twist"]))
        if kind == "angle":
            q[k, j] = rng.choice(_edges(env.q_lo[j], env.q_hi[j], POSITION_TOL_RAD))
        elif kind == "velocity" and qd is not None:
            cap = env.qd_max[j]
            qd[k, j] = rng.choice(_edges(-cap, cap, cap * CAP_RTOL))
        elif kind == "acceleration" and qdd is not None:
            cap = env.qdd_max[j]
            qdd[k, j] = rng.choice(_edges(-cap, cap, cap * CAP_RTOL))
        elif kind == "twist":                       # turn the humerus past its range
            q[k, 2] += rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 3.0)
    t = np.arange(n) * 1e-3 + rng.uniform(0, 10)
    return env, t, q, qd, qdd


@settings(max_examples=300, deadline=None)
@given(blocks())
def test_the_compiled_search_finds_the_sample_and_violation_the_numpy_check_finds(block):
    env, t, q, qd, qdd = block
    compiled = env.first_outside(t, q, qd, qdd)
    reference = env.first_outside_packed(t, q, qd, qdd)
    if reference is None:
        assert compiled is None
        return
    assert compiled is not None
    (k1, v1), (k2, v2) = compiled, reference
    assert k1 == k2
    assert type(v1) is type(v2) and str(v1) == str(v2)
    assert (v1.field, v1.quantity, v1.t_s) == (v2.field, v2.quantity, v2.t_s)
    assert np.array_equal(np.array(v1.si), np.array(v2.si), equal_nan=True)


@pytest.mark.parametrize("robot_id", ["exo6", "exo7"])
def test_a_single_sample_and_an_empty_block_are_checked_by_the_compiled_search(robot_id):
    env = _envelope(robot_id, "commanded")
    inside = (env.q_lo + env.q_hi) / 2
    assert env.first_outside(None, inside) is None
    assert env.first_outside(None, np.zeros((0, len(inside)))) is None
    outside = inside.copy()
    outside[3] = env.q_hi[3] + 0.1
    k, violation = env.first_outside(None, outside)
    assert k == 0 and violation.field == env.joint_names[3] and violation.quantity == "angle"


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 200), st.sampled_from(["C", "F", "A"]),
       st.booleans(), st.integers(0, 3), st.integers(0, 3))
def test_the_compiled_search_is_the_packed_numpy_comparison_for_any_layout_and_width(
        seed, n, layout, with_twist, b_width, c_width):
    from app.envelope.checker import first_row_outside, one_layout

    rng = np.random.default_rng(seed)
    a, b, c = (rng.uniform(-1, 1, (n, 3)) for _ in range(3))
    twist = rng.uniform(-1, 1, n) if with_twist else np.empty(0)
    for x in (a, b, c, twist):                      # values on, past and off the bounds
        flat = x.reshape(-1)
        for _ in range(int(rng.integers(0, 4))):
            if flat.size:
                flat[rng.integers(0, flat.size)] = rng.choice(
                    [1.0, -1.0, 1.0 + 1e-12, -1.0 - 1e-12, 5.0, np.nan, np.inf, -np.inf])
    columns = [a] + ([twist[:, None]] if with_twist else []) + [b[:, :b_width], c[:, :c_width]]
    packed = np.concatenate(columns, axis=1)
    lo = np.full(packed.shape[1], -1.0)
    hi = np.full(packed.shape[1], 1.0)
    bad = ~np.all((packed >= lo) & (packed <= hi), axis=1)
    expected = int(bad.argmax()) if bad.any() else n
    if layout == "F":
        a, b, c = (np.asfortranarray(x) for x in (a, b, c))
    elif layout == "A":                             # row slices of a column-major store
        a, b, c = (np.asfortranarray(np.vstack((x, x)))[:n] for x in (a, b, c))
    rows = one_layout([a, b, c])
    assert first_row_outside(lo, hi, rows[0], twist, rows[1], b_width, rows[2],
                             c_width) == expected


def test_a_long_plan_is_searched_whole_and_its_first_violation_named_as_numpy_does():
    env = _envelope("exo7", "commanded")
    n = 30000                                       # a 30 s plan at 1 kHz
    mid = (env.q_lo + env.q_hi) / 2
    q = np.asfortranarray(np.tile(mid, (n, 1)))     # plans come column-major
    qd = np.asfortranarray(np.zeros((n, len(mid))))
    qdd = qd.copy(order="F")
    t = np.arange(n) * 1e-3
    assert env.first_outside(t, q, qd, qdd) is None
    qd[25000, 4] = env.qd_max[4] * 1.01
    q[28000, 1] = np.nan
    k, violation = env.first_outside(t, q, qd, qdd)
    k_ref, reference = env.first_outside_packed(t, q, qd, qdd)
    assert k == k_ref == 25000 and str(violation) == str(reference)
    assert violation.quantity == "velocity" and violation.t_s == t[25000]
