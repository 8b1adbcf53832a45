"""The controller with the supervisor on a fake driver: runs, approach, stops, fault injection."""

import math
import threading

import numpy as np
import pytest

from app.control.controller import Controller, Heartbeat, Motion, MotionRefused
from app.control.fault_injection import Fault, FaultInjection
from app.safety import SafetyLimits, Supervisor
from app.trajectory.quintic import Quintic
from tests.fake_driver import FakeDriver

N, PERIOD = 3, 0.001
r = math.radians


def make(q0=(0.0, 0.0, 0.0), fault=None, **limit_kw):
    driver = FakeDriver(q0, period_s=PERIOD)
    if fault is not None:
        driver = FaultInjection(driver, fault)
    kw = dict(q_lo=np.full(N, -1.0), q_hi=np.full(N, 1.0), qd_max=np.full(N, r(30)),
              qdd_max=np.full(N, r(60)), interaction_max=np.full(N, 5.0))
    kw.update(limit_kw)
    sup = Supervisor(SafetyLimits(**kw), ("a", "b", "c"), PERIOD)
    def clock():                               # virtual time: the fake's clock
        return driver.read().t_s

    heartbeat = Heartbeat(clock)
    driver.enable()
    return Controller(driver, sup, heartbeat=heartbeat), driver, heartbeat


def stroke(q0, q1, duration=2.0):
    t = np.arange(0, round(duration / PERIOD) + 1) * PERIOD
    return Motion(*Quintic(np.array(q0, float), np.array(q1, float), duration).at(t))


def beating(heartbeat, until_s=np.inf):
    return lambda tick, t: heartbeat.beat() if t < until_s else None


def test_a_motion_runs_to_completion_and_is_recorded():
    ctl, driver, hb = make()
    result = ctl.run(stroke([0, 0, 0], [0.3, -0.2, 0.1]), on_tick=beating(hb))
    assert result.status == "completed" and result.stop_reason is None
    assert result.recording.n == 2001
    assert result.recording.q[-1] == pytest.approx([0.3, -0.2, 0.1], abs=1e-3)


def test_an_arm_elsewhere_gets_an_approach_move_first():
    ctl, driver, hb = make(q0=(0.2, 0.0, 0.0))
    result = ctl.run(stroke([0, 0, 0], [0.3, 0, 0]), on_tick=beating(hb))
    rec = result.recording
    assert result.status == "completed"
    assert (rec.phase == 0).sum() > 100 and rec.q_cmd[0, 0] == pytest.approx(0.2, abs=1e-4)
    assert np.abs(np.diff(rec.q_cmd[:, 0])).max() / PERIOD <= r(30) + 1e-9


def test_a_motion_that_leaves_the_limits_is_never_started():
    ctl, driver, hb = make()
    with pytest.raises(MotionRefused, match=r"b reaches 57\.3\d° at t=4\.\d+ s; .* allow -57.30°..57.30°"):
        ctl.run(stroke([0, 0, 0], [0, 1.2, 0], duration=6.0), on_tick=beating(hb))
    assert driver.t == 0.0                          # not one period ran


@pytest.mark.parametrize("q0,field,value", [((0.0, math.nan, 0.0), "b", "nan"),
                                             ((0.0, 0.0, math.inf), "c", "inf"),
                                             ((1.2, 0.0, 0.0), "a",
                                              pytest.approx(68.75, abs=0.01))])
def test_a_measured_start_pose_not_finite_or_outside_is_never_moved_from(q0, field, value):
    ctl, driver, hb = make(q0=q0)
    with pytest.raises(MotionRefused, match="measured start pose") as refusal:
        ctl.run(stroke([0, 0, 0], [0.3, 0, 0]), on_tick=beating(hb))
    assert (refusal.value.field, refusal.value.value) == (field, value)
    assert driver.t == 0.0 and driver.calls == ["enable"]      # nothing commanded, not a tick


def test_a_spline_overshoot_between_in_range_points_is_refused():
    ctl, _, hb = make(qd_max=np.full(N, 2.0), qdd_max=np.full(N, 10.0))
    t = np.arange(0, 1000) * PERIOD
    up = Quintic(np.full(N, 0.5), np.full(N, 0.9), 1.0, v1=0.8).at(t)       # keyframes 0.5, 0.9
    down = Quintic(np.full(N, 0.9), np.full(N, 0.5), 1.0, v0=0.8).at(t)     # ... and 0.5 again
    motion = Motion(*(np.concatenate([a, b]) for a, b in zip(up, down)))
    assert motion.q[[0, 1000, -1], 0] == pytest.approx([0.5, 0.9, 0.5], abs=1e-3)
    with pytest.raises(MotionRefused, match=r"a reaches 57\.3\d° at t=1\.\d+ s"):
        ctl.run(motion, on_tick=beating(hb))


def test_a_stop_request_from_another_thread_brakes_to_a_hold_within_limits():
    ctl, driver, hb = make()
    motion = stroke([0, 0, 0], [0.8, 0, 0], duration=4.0)

    def stop_soon(tick, t):
        hb.beat()
        if tick == 1500:
            threading.Thread(target=ctl.request_stop, args=("clinician pressed Stop",)).start()

    result = ctl.run(motion, on_tick=stop_soon)
    rec = result.recording
    assert result.status == "stopped" and result.stop_reason == "clinician pressed Stop"
    stop_ticks = np.flatnonzero(rec.phase == 2)
    assert stop_ticks[0] <= 1503                       # within a few ticks of the request
    assert result.stop_latency_s is not None and result.stop_latency_s < 0.05
    assert rec.qd_cmd[-1] == pytest.approx(np.zeros(N))
    assert np.all(rec.q_cmd <= 1.0) and driver.calls[-1] == "hold"
    ctl.request_stop()                                 # idempotent after the fact


@pytest.mark.parametrize("fault,kind,within_s,power_off", [
    (Fault("frozen_encoder", at_s=1.0), "frozen_encoder", 0.05 + 0.002, True),
    (Fault("stale_data", at_s=1.0), "stale_data", 0.005 + 0.002, True),
    (Fault("torque_spike", at_s=1.0, joint=1, torque_nm=8.0), "interaction_torque", 0.002,
     False),
    (Fault("driver_fault", at_s=1.0, reason="EMCY 0x7500"), "driver_fault", 0.002, True),
])
def test_each_injected_fault_ends_in_a_protective_stop_in_time(fault, kind, within_s, power_off):
    ctl, driver, hb = make(fault=fault)
    result = ctl.run(stroke([0, 0, 0], [0.5, 0.5, 0.5]), on_tick=beating(hb))
    assert result.status == "aborted" and result.event.kind == kind
    assert result.event.t_s - fault.at_s <= within_s
    calls = driver.inner.calls
    assert ("disable" in calls) == power_off and ("hold" in calls) == (not power_off)
    with pytest.raises(MotionRefused, match="resume explicitly"):
        ctl.run(stroke([0, 0, 0], [0.1, 0, 0]), on_tick=beating(hb))


def test_a_missed_heartbeat_stops_the_arm():
    ctl, driver, hb = make()
    result = ctl.run(stroke([0, 0, 0], [0.5, 0, 0]), on_tick=beating(hb, until_s=0.8))
    assert result.status == "aborted" and result.event.kind == "heartbeat"
    assert 0.8 + 0.2 - 0.002 <= result.event.t_s <= 0.8 + 0.2 + 0.002
    assert driver.calls[-1] == "hold"


def test_motion_resumes_only_after_the_explicit_resume():
    fault = Fault("driver_fault", at_s=0.5)
    ctl, driver, hb = make(fault=fault)
    assert ctl.run(stroke([0, 0, 0], [0.4, 0, 0]), on_tick=beating(hb)).status == "aborted"
    with pytest.raises(MotionRefused):
        ctl.run(stroke([0, 0, 0], [0.4, 0, 0]), on_tick=beating(hb))
    ctl.resume()
    driver.enable()
    assert "reset_fault" in driver.inner.calls
    result = ctl.run(stroke([0, 0, 0], [0.4, 0, 0]), on_tick=beating(hb))
    assert result.status == "completed", result.stop_reason


def test_a_stop_near_the_limit_brakes_harder_rather_than_cross_it():
    ctl, driver, hb = make(q_hi=np.full(N, 0.5))
    t = np.arange(0, 1001) * PERIOD
    motion = Motion(*Quintic(np.zeros(N), np.full(N, 0.5), 1.0).at(t))
    ctl2, _, _ = make(q_hi=np.full(N, 0.5), qd_max=np.full(N, 1.0), qdd_max=np.full(N, 3.0))

    def stop_late(tick, time_s):
        ctl2.heartbeat.beat()
        if tick == 700:
            ctl2.request_stop()

    result = ctl2.run(motion, on_tick=stop_late)
    assert result.status == "stopped"
    assert result.recording.q_cmd.max() <= 0.5 + 1e-12
