"""On a fast twin the controller runs blocks of ticks and checks them together; when a check
trips, the twin is rewound to that tick. The run is the tick-by-tick run, sample for sample:
completed, stopped by the supervisor on each kind of fault, or with the console lost, stopped at a
scripted time, a fault while braking, a spasm's back-off."""

from dataclasses import replace

import numpy as np
import pytest

from app.control.braking import BackOff
from app.control.controller import Controller, Heartbeat, Motion
from app.control.driver import BlockDriver, DriverFault
from app.control.fault_injection import Fault, FaultInjection
from app.control.rehearsal import rehearse
from app.kinematics import load_robot
from app.safety import Supervisor, limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver

ROBOT = load_robot("exo6")
ROM = RomProfile.for_robot(ROBOT)
LIFT = plan_exercise(ROBOT, "elbow_lift", rom=ROM).sample(1000)
ARM_WEIGHT = ArmWeight(ROBOT)
FIELDS = ("t_s", "phase", "q", "qd", "q_cmd", "qd_cmd", "tau_motor", "tau_interaction")


def _run(block_ticks, *, patient="relaxed", fault=None, seconds=4.0, lost_at_s=np.inf,
         approach=False, stop_at_s=None, back_off=None, **limit_overrides):
    n = int(seconds * 1000)
    motion = Motion(LIFT.q[:n], LIFT.qd[:n], LIFT.qdd[:n])
    q0 = motion.q[0] - (np.radians(3.0) if approach else 0.0)
    driver = TwinDriver(ROBOT, patient=patient, q0=q0)
    driver.enable()
    if fault is not None:
        driver = FaultInjection(driver, fault)
    limits = limits_for(ROBOT, ROM, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names))
    if limit_overrides:
        limits = replace(limits, **limit_overrides)
    return rehearse(driver, ROBOT, limits, motion, console_lost_at_s=lost_at_s,
                    arm_weight=ARM_WEIGHT, block_ticks=block_ticks, stop_at_s=stop_at_s,
                    back_off=back_off)


def _same_run(a, b):
    assert (a["status"], a["stop_reason"]) == (b["status"], b["stop_reason"])
    for name in FIELDS:
        x, y = getattr(a["recording"], name), getattr(b["recording"], name)
        assert x.shape == y.shape and np.array_equal(x, y), name


@pytest.mark.parametrize("case,kw,status,kind", [
    ("relaxed", {}, "completed", None),
    ("approach first", {"approach": True}, "completed", None),
    ("spastic elbow", {"patient": "spastic", "seconds": 12.0}, "aborted", "interaction_torque"),
    ("frozen encoder", {"fault": Fault("frozen_encoder", at_s=1.2345)}, "aborted",
     "frozen_encoder"),
    ("stale data", {"fault": Fault("stale_data", at_s=0.77)}, "aborted", "stale_data"),
    ("torque spike", {"fault": Fault("torque_spike", at_s=1.5, joint=3, torque_nm=9.0)},
     "aborted", "interaction_torque"),
    ("drive fault", {"fault": Fault("driver_fault", at_s=2.0)}, "aborted", "driver_fault"),
    ("console lost", {"lost_at_s": 1.1}, "aborted", "heartbeat"),
    ("tracking", {"tracking_max": np.radians(0.02)}, "aborted", "tracking"),
    ("scripted Stop", {"stop_at_s": 2.2345}, "stopped", None),
    ("frozen after braking", {"stop_at_s": 2.2345,
                              "fault": Fault("frozen_encoder", at_s=2.24)}, "aborted",
     "not_at_rest"),
    ("spasm, back-off", {"patient": "spastic", "seconds": 12.0,
                         "back_off": BackOff(4.0, 0.3)}, "aborted", "interaction_torque"),
])
def test_a_block_run_is_the_tick_by_tick_run_sample_for_sample(case, kw, status, kind):
    by_tick = _run(1, **kw)
    assert by_tick["status"] == status
    assert (by_tick["event"] or {}).get("kind") == kind
    for block_ticks in (64, 7):
        by_block = _run(block_ticks, **kw)
        _same_run(by_tick, by_block)
        assert by_block["event"] == by_tick["event"]


def test_the_twin_and_a_fault_wrapper_around_it_are_block_drivers_but_not_in_real_time():
    twin = TwinDriver(ROBOT)
    assert isinstance(twin, BlockDriver)
    assert isinstance(FaultInjection(twin, Fault("stale_data", at_s=1.0)), BlockDriver)
    live = TwinDriver(ROBOT, realtime=True)
    live.enable()
    with pytest.raises(DriverFault, match="fast mode"):
        live.run_block(LIFT.q[:3], LIFT.qd[:3])
    live.close()


def test_a_block_refuses_non_finite_set_points_and_rewind_needs_a_block():
    twin = TwinDriver(ROBOT, q0=LIFT.q[0])
    twin.enable()
    with pytest.raises(DriverFault, match="rewind needs a block"):
        twin.rewind(0)
    bad = LIFT.q[:5].copy()
    bad[3, 2] = np.nan
    with pytest.raises(DriverFault, match="non-finite"):
        twin.run_block(bad, LIFT.qd[:5])
    assert twin.read().seq == 0 and twin.fault is None      # nothing ran
    states = twin.run_block(LIFT.q[:50], LIFT.qd[:50])
    with pytest.raises(Exception, match="0..50"):
        twin.rewind(51)
    again = twin.rewind(20)
    assert again.seq == states.seq[20] and np.array_equal(again.q, states.q[20])


def test_publishing_from_blocks_hands_out_every_tenth_tick_as_tick_by_tick():
    def published(block_ticks):
        twin = TwinDriver(ROBOT, q0=LIFT.q[0])
        twin.enable()
        limits = limits_for(ROBOT, ROM, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names))
        seen = []
        ctl = Controller(twin, Supervisor(limits, ROBOT.joint_names, twin.period_s),
                         heartbeat=Heartbeat(), publish=seen.append, block_ticks=block_ticks)
        ctl.run(Motion(LIFT.q[:333], LIFT.qd[:333], LIFT.qdd[:333]))
        return seen

    by_tick, by_block = published(1), published(64)
    assert [s["tick"] for s in by_block] == [s["tick"] for s in by_tick] == list(range(0, 333, 10))
    assert all(np.array_equal(a["q"], b["q"]) for a, b in zip(by_tick, by_block))


def test_a_stop_request_during_a_block_run_is_seen_at_the_next_block_and_the_arm_holds():
    twin = TwinDriver(ROBOT, q0=LIFT.q[0])
    twin.enable()
    limits = limits_for(ROBOT, ROM, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names))
    ctl = None

    def publish(snapshot):
        if snapshot["tick"] == 500:
            ctl.request_stop("therapist pressed Stop")

    ctl = Controller(twin, Supervisor(limits, ROBOT.joint_names, twin.period_s),
                     heartbeat=Heartbeat(), publish=publish)
    result = ctl.run(Motion(LIFT.q[:5000], LIFT.qd[:5000], LIFT.qdd[:5000]))
    rec = result.recording
    assert result.status == "stopped" and result.stop_reason == "therapist pressed Stop"
    block = ctl.block_ticks
    assert int((rec.phase == 1).sum()) == (500 // block + 1) * block   # tick 500's block ran out
    assert result.stop_latency_s is not None and result.stop_latency_s < 0.05
    stopped = rec.phase == 2
    assert np.abs(rec.qd[stopped][-1]).max() < np.radians(0.5)
    assert ((rec.q >= limits.q_lo - limits.margin) & (rec.q <= limits.q_hi + limits.margin)).all()


@pytest.mark.parametrize("k", [0, 1, 31, 49])
def test_rewind_goes_back_to_any_sample_of_the_block_exactly(k):
    twin = TwinDriver(ROBOT, patient="spastic", q0=LIFT.q[0])
    twin.enable()
    twin.run_block(LIFT.q[:100], LIFT.qd[:100])          # the step before the block matters
    states = twin.run_block(LIFT.q[100:150], LIFT.qd[100:150])
    back = twin.rewind(k)
    row = states.row(k)
    assert (back.t_s, back.seq, back.fault) == (row.t_s, row.seq, row.fault)
    for name in ("q", "qd", "tau_motor", "tau_interaction"):
        assert np.array_equal(getattr(back, name), getattr(row, name)), name
