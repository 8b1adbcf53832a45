"""The stop is supervised, on the exo7 twin under the real controller and supervisor: a fault
while it brakes removes power within the supervisor's stated times; an emergency stop (asked for,
or a second Stop during a stop) brakes at the emergency deceleration and removes power."""

import math

import numpy as np
import pytest

from app.control.controller import Controller, Heartbeat, Motion
from app.control.fault_injection import Fault, FaultInjection
from app.control.recording import PHASES
from app.control.rehearsal import rehearse
from app.kinematics import load_robot
from app.safety import Supervisor, limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver

ROBOT = load_robot("exo7")
ROM = RomProfile.for_robot(ROBOT)          # the default caps: 20°/s, 40°/s²
STOP = PHASES.index("stop")
T_STOP = 4.0                               # shoulder flexion near 20°/s there
FLEXION = ROBOT.joint_names.index("shoulder_flexion")


def _motion():
    samples = plan_exercise(ROBOT, "shoulder_flexion", rom=ROM, fraction=1.0).sample(1000)
    n = int((T_STOP + 1.0) * 1000)
    return Motion(samples.q[:n], samples.qd[:n], samples.qdd[:n])


MOTION = _motion()


def _limits(**options):
    return limits_for(ROBOT, ROM, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names),
                      **options)


def _twin():
    twin = TwinDriver(ROBOT, q0=MOTION.q[0])
    twin.enable()
    return twin


def _ticks_after(rec, t_s):
    """Recorded ticks from the first at or after ``t_s`` to the end [s] (stale samples repeat
    their time, so count rows)."""
    return (rec.n - int(np.argmax(rec.t_s >= t_s - 1e-9))) * 1e-3


@pytest.mark.parametrize("kind,after_s,within_s", [
    ("driver_fault", 0.01, 0.002),
    ("frozen_encoder", 0.01, 0.05 + 0.002),
    ("stale_data", 0.01, 0.005 + 0.002),
])
def test_a_fault_while_braking_removes_power_within_its_stated_time(kind, after_s, within_s):
    fault = Fault(kind, at_s=T_STOP + after_s)
    twin = FaultInjection(_twin(), fault)
    result = rehearse(twin, ROBOT, _limits(), MOTION, arm_weight=ArmWeight(ROBOT),
                      stop_at_s=T_STOP)
    rec = result["recording"]
    assert result["status"] == "aborted"
    assert result["escalation"]["kind"] == kind
    assert "while braking" in result["stop_reason"] and "power removed" in result["stop_reason"]
    assert not twin.inner.powered
    assert rec.power_off_t_s is not None and rec.phase[-1] == STOP
    assert _ticks_after(rec, fault.at_s) <= within_s + 1e-9
    # braking was under way: the set-points were still decelerating when the fault came
    k = int(np.argmax(rec.t_s >= fault.at_s - 1e-9))
    assert np.abs(rec.qd_cmd[k - 1, FLEXION]) > math.radians(5.0)
    twin.close()


def test_a_console_lost_while_braking_removes_power_within_the_heartbeat_timeout():
    limits = _limits()
    lost_at = T_STOP - 0.15                   # beats stop 150 ms before the Stop
    twin = _twin()
    result = rehearse(twin, ROBOT, limits, MOTION, arm_weight=ArmWeight(ROBOT),
                      stop_at_s=T_STOP, console_lost_at_s=lost_at)
    rec = result["recording"]
    assert result["status"] == "aborted" and result["escalation"]["kind"] == "heartbeat"
    assert not twin.powered
    assert rec.power_off_t_s - lost_at <= limits.heartbeat_timeout_s + 0.002
    assert rec.power_off_t_s > T_STOP                 # it came during the braking
    twin.close()


def test_a_lost_console_that_started_the_stop_does_not_cut_the_braking_short():
    twin = _twin()
    result = rehearse(twin, ROBOT, _limits(), MOTION, arm_weight=ArmWeight(ROBOT),
                      console_lost_at_s=T_STOP)
    assert result["event"]["kind"] == "heartbeat" and result["escalation"] is None
    assert twin.powered and result["stop_time_s"] is not None
    twin.close()


def test_a_spasm_beyond_the_emergency_threshold_while_braking_removes_power():
    limits = _limits()
    spike = 3.0 * limits.interaction_emergency[FLEXION]
    fault = Fault("torque_spike", at_s=T_STOP + 0.01, joint=FLEXION, torque_nm=spike)
    twin = FaultInjection(_twin(), fault)
    result = rehearse(twin, ROBOT, limits, MOTION, arm_weight=ArmWeight(ROBOT),
                      stop_at_s=T_STOP)
    assert result["escalation"]["kind"] == "interaction_torque"
    assert "emergency threshold" in result["escalation"]["message"]
    assert result["recording"].power_off_t_s - fault.at_s <= 0.002
    twin.close()


def _run_with_requests(limits, requests):
    """Tick by tick on the twin, the console beating; ``requests``: [(t_s, reason,
    emergency)] made at those driver times (the second during the first's braking)."""
    twin = _twin()
    supervisor = Supervisor(limits, ROBOT.joint_names, twin.period_s,
                            arm_weight=ArmWeight(ROBOT))
    heartbeat = Heartbeat(lambda: twin.read().t_s)
    controller = Controller(twin, supervisor, heartbeat=heartbeat)
    pending = list(requests)

    def on_tick(tick, t_s):
        heartbeat.beat()
        while pending and t_s >= pending[0][0] - 1e-9:
            _, reason, emergency = pending.pop(0)
            controller.request_stop(reason, emergency=emergency)

    result = controller.run(MOTION, on_tick=on_tick)
    return twin, result


def _peak_decel(rec, k0):
    qd = rec.qd_cmd[k0:, FLEXION]
    return float(np.max(np.abs(np.diff(qd))) / 1e-3)


@pytest.mark.parametrize("emergency", [True, False], ids=["estop", "second_stop"])
def test_an_emergency_stop_during_a_protective_stop_escalates(emergency):
    limits = _limits()
    twin, result = _run_with_requests(limits, [(T_STOP, "clinician Stop", False),
                                               (T_STOP + 0.02, "STOP ALL MOTION", emergency)])
    rec = result.recording
    k0 = int(np.flatnonzero(rec.phase == STOP)[0])
    assert result.emergency and result.escalation is None
    assert result.status == "stopped"
    assert "emergency stop: STOP ALL MOTION" in result.stop_reason
    assert not twin.powered and rec.power_off_t_s is not None
    # protective braking first, then the emergency deceleration
    k1 = k0 + 20
    early = np.abs(np.diff(rec.qd_cmd[k0:k1, FLEXION])).max() / 1e-3
    late = np.abs(np.diff(rec.qd_cmd[k1:, FLEXION])).max() / 1e-3
    assert early == pytest.approx(limits.stop_decel[FLEXION], rel=1e-6)
    assert late == pytest.approx(limits.emergency_decel[FLEXION], rel=1e-6)
    assert rec.power_off_t_s - T_STOP <= 0.15
    assert np.all(np.diff(rec.t_s) > 0)                  # one sample a tick, power-off included
    assert rec.t_s[-1] == rec.power_off_t_s
    twin.close()


def test_a_protective_stop_alone_keeps_power_and_holds():
    twin, result = _run_with_requests(_limits(), [(T_STOP, "clinician Stop", False)])
    assert result.status == "stopped" and not result.emergency
    assert twin.powered and result.recording.power_off_t_s is None
    assert _peak_decel(result.recording, int(np.argmax(result.recording.phase == STOP))) \
        == pytest.approx(_limits().stop_decel[FLEXION], rel=1e-6)
    twin.close()


def test_a_category_0_emergency_stop_removes_power_at_once():
    twin, result = _run_with_requests(_limits(emergency_category=0),
                                      [(T_STOP, "STOP ALL MOTION", True)])
    rec = result.recording
    stop = np.flatnonzero(rec.phase == STOP)
    assert result.emergency and not twin.powered
    assert len(stop) == 1 and rec.power_off_t_s == pytest.approx(T_STOP, abs=1e-9)
    twin.close()
