"""The supervisor alone: every check trips on its fault, latches, and resumes only explicitly."""

import math

import numpy as np
import pytest

from app.control.driver import JointState
from app.exceptions import InvalidInput
from app.safety import SafetyLimits, Supervisor
from app.safety.supervisor import ResumeRefused

N = 3
NAMES = ("a", "b", "c")
r = math.radians


def limits(**kw):
    base = dict(q_lo=np.full(N, -1.0), q_hi=np.full(N, 1.0), qd_max=np.full(N, r(20)),
                qdd_max=np.full(N, r(40)), interaction_max=np.full(N, 5.0))
    base.update(kw)
    return SafetyLimits(**base)


def state(t=0.0, seq=0, q=None, qd=None, tau=None, fault=None):
    z = np.zeros(N)
    return JointState(t, seq, z if q is None else np.asarray(q, float),
                      z if qd is None else np.asarray(qd, float), z,
                      z if tau is None else np.asarray(tau, float), fault)


def check(sup, st, q_cmd=None, qd_cmd=None, qdd_cmd=None, hb=0.0):
    z = np.zeros(N)
    return sup.check(st, st.q if q_cmd is None else np.asarray(q_cmd, float),
                     z if qd_cmd is None else np.asarray(qd_cmd, float),
                     z if qdd_cmd is None else np.asarray(qdd_cmd, float), heartbeat_age_s=hb)


@pytest.fixture
def sup():
    return Supervisor(limits(), NAMES, 0.001)


def test_a_healthy_tick_passes(sup):
    assert check(sup, state()) is None and sup.tripped is None


@pytest.mark.parametrize("st,kw,kind,joint", [
    (state(q=[0, 1.2, 0]), {}, "rom", "b"),
    (state(q=[0, 0, 1.0]), {"q_cmd": [0, 0, 1.01]}, "rom", "c"),
    (state(qd=[0, r(40), 0]), {}, "velocity", "b"),
    (state(), {"qd_cmd": [r(21), 0, 0]}, "velocity", "a"),
    (state(), {"qdd_cmd": [0, r(41), 0]}, "acceleration", "b"),
    (state(q=[0.1, 0, 0]), {"q_cmd": [0.1 + r(6), 0, 0]}, "tracking", "a"),
    (state(tau=[0, 0, -5.5]), {}, "interaction_torque", "c"),
])
def test_each_limit_trips_naming_the_joint(sup, st, kw, kind, joint):
    event = check(sup, st, **kw)
    assert event.kind == kind and event.joint == joint
    assert joint in event.message and "allow" in event.message
    assert not event.power_off


@pytest.mark.parametrize("st,kw", [(state(q=[0, np.nan, 0]), {}),
                                   (state(qd=[0, np.inf, 0]), {}),
                                   (state(), {"q_cmd": [0, np.nan, 0]})])
def test_a_non_finite_measurement_or_set_point_removes_power(sup, st, kw):
    event = check(sup, st, **kw)
    assert event.kind == "non_finite" and event.joint == "b" and event.power_off


def test_a_measured_angle_within_the_margin_passes(sup):
    assert check(sup, state(q=[0, 1 + r(1.9), 0]), q_cmd=[0, 1, 0]) is None


def test_driver_fault_stale_and_frozen_data_remove_power(sup):
    assert check(sup, state(fault="EMCY 0x8611")).kind == "driver_fault"
    for kind, states in (
            ("stale_data", [state(t=k * 1e-3, seq=7) for k in range(10)]),
            ("frozen_encoder", [state(t=k * 1e-3, seq=k, q=[0.1, 0, 0]) for k in range(100)])):
        s = Supervisor(limits(), NAMES, 0.001)
        events = [check(s, st, qd_cmd=[0.1, 0, 0]) for st in states]
        first = next(e for e in events if e is not None)
        assert first.kind == kind and first.power_off


def test_frozen_encoder_is_not_flagged_while_standing_still(sup):
    assert all(check(sup, state(t=k * 1e-3, seq=k)) is None for k in range(200))


def test_a_missed_heartbeat_trips(sup):
    assert check(sup, state(), hb=0.19) is None
    event = check(sup, state(seq=1), hb=0.21)
    assert event.kind == "heartbeat" and "210 ms" in event.message


def test_measured_acceleration_spikes_trip(sup):
    events = [check(sup, state(t=k * 1e-3, seq=k, qd=[0, 0, 0.3 * (k >= 5)]), qd_cmd=[0, 0, 0.3])
              for k in range(40)]
    assert next(e for e in events if e is not None).kind == "acceleration"


def test_an_event_latches_until_an_explicit_resume(sup):
    first = check(sup, state(tau=[9, 0, 0]))
    assert check(sup, state(seq=1)) is first           # healthy again, still stopped
    sup.resume(state(seq=2))
    assert sup.tripped is None and check(sup, state(seq=3)) is None


def test_resume_is_refused_outside_the_limits_or_with_a_driver_fault(sup):
    check(sup, state(q=[0, 1.5, 0]))
    with pytest.raises(ResumeRefused, match="b is at 85.94°"):
        sup.resume(state(q=[0, 1.5, 0]))
    with pytest.raises(ResumeRefused, match="driver is faulted"):
        sup.resume(state(fault="overcurrent"))
    assert sup.tripped is not None


def test_resume_is_refused_for_a_measured_angle_that_is_not_a_number(sup):
    check(sup, state(q=[0, 1.5, 0]))
    with pytest.raises(ResumeRefused, match="pose is unknown") as refused:
        sup.resume(state(q=[0, math.nan, 0]))
    assert (refused.value.field, refused.value.value) == ("b", "nan")
    assert sup.tripped is not None


def test_limits_are_validated(sup):
    with pytest.raises(InvalidInput, match=r"q_lo\[1\]"):
        limits(q_lo=np.array([0, 2.0, 0]))
    with pytest.raises(InvalidInput, match="interaction_max"):
        limits(interaction_max=np.array([5, 0, 5.0]))
    with pytest.raises(InvalidInput, match="heartbeat_timeout_s"):
        limits(heartbeat_timeout_s=float("nan"))


def test_with_the_arm_weight_the_interaction_limit_is_on_the_resistance():
    weight = np.array([0.0, 12.0, -3.0])            # a heavy arm at any pose: 12 N·m on b
    sup = Supervisor(limits(), NAMES, 0.001, arm_weight=lambda q: np.broadcast_to(weight, q.shape))
    assert check(sup, state(tau=[0, 16.9, -7.9])) is None       # 4.9 N·m beyond the weight
    event = check(sup, state(seq=1, tau=[0, 17.2, -3.0]))
    assert (event.kind, event.joint) == ("interaction_torque", "b")
    assert event.value == pytest.approx(5.2)
    assert "b resistance 5.200 N·m (interaction torque minus the arm's weight)" in event.message


def test_without_the_arm_weight_the_limit_is_on_the_interaction_torque_itself(sup):
    assert check(sup, state(tau=[0, 5.2, 0])).kind == "interaction_torque"
