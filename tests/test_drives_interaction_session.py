"""A session's interaction mode on the CANopen driver (simulated CiA 402 drives on the virtual
bus): the session run's own set-up (app.sessions.session_run.interaction_schedule) configures the
law and the supervisor, the motion phase goes out as CST torques (0x6071), a Stop brakes on
position set-points (the console's loop through CST), and the published samples carry the mode,
the assistance and the commanded torque."""

import math
import time

import numpy as np
import pytest

from app.control.controller import Controller, Heartbeat
from app.drives import cia402
from app.exceptions import InvalidInput
from app.interaction import ModeSettings
from app.motion.samples import MODES, PHASES
from app.safety import SafetyLimits, Supervisor
from app.sessions.interaction_start import session_interaction
from app.sessions.runs import DriverSpec, InteractionRun, RunRequest
from app.sessions.session_run import interaction_schedule
from tests.drives_rig import ELBOW, ELBOW_P0_DEG, in_fresh_process, rig, stroke_motion


@in_fresh_process
def test_a_resist_run_on_the_drives_sends_cst_torques_and_a_stop_brakes_on_position():
    """Resist: viscous resistance about the start pose. The simulated drives carry no arm and
    no patient, so the arm stays exactly where it is while the commanded torques go out in CST:
    the supervisor's frozen-encoder check (encoders repeating while the reference moves) then
    stops the run, fail closed, within ~50 ms of stillness: in an interaction mode on real
    drives a patient who rests is stopped the same way (a known limitation, README)."""
    with rig("exo6", q0_deg=ELBOW_P0_DEG) as (robot, driver, drives, _):
        dof = robot.dof
        limits = SafetyLimits(q_lo=robot.q_limits[0], q_hi=robot.q_limits[1],
                              qd_max=np.full(dof, math.radians(30)),
                              qdd_max=np.full(dof, math.radians(60)),
                              interaction_max=np.full(dof, 20.0))
        motion = stroke_motion(driver.period_s, 0.0, 4.0, duration_s=4.0)
        settings = ModeSettings(mode="resist", resist_damping_nm_s_rad=2.0)
        run = InteractionRun(settings, None, (0, len(motion.q) - 1), (0,))
        spec = DriverSpec(kind="canopen", robot_id="exo6")
        request = RunRequest(session_id=1, motion=motion, limits=limits, driver=spec,
                             dry_run=None, interaction=run)
        arm_weight = spec.arm_weight()
        supervisor = Supervisor(limits, robot.joint_names, driver.period_s,
                                arm_weight=arm_weight)
        arm_weight(motion.q[:1])        # the arm model warmed first, as a session run does
        driver.enable()
        started = time.perf_counter()
        schedule = interaction_schedule(driver, request, motion, supervisor, arm_weight)
        assert time.perf_counter() - started < 0.5
        assert supervisor.mode == "resist"
        published, modes_seen = [], []
        heartbeat = Heartbeat()
        controller = Controller(driver, supervisor, heartbeat=heartbeat,
                                publish=published.append, publish_every=10)

        def on_tick(tick, t_s):
            heartbeat.beat()
            if tick == 5:
                modes_seen.append([d.mode for d in drives])
        result = controller.run(motion, interaction=schedule, on_tick=on_tick)
        assert result.status == "aborted" and "encoders repeat" in result.stop_reason, \
            result.stop_reason
        assert modes_seen == [[cia402.CYCLIC_SYNCHRONOUS_TORQUE] * dof], (modes_seen, result.stop_reason)
        motion_samples = [s for s in published if s.phase == PHASES.index("motion")]
        stop_samples = [s for s in published if s.phase == PHASES.index("stop")]
        assert len(motion_samples) >= 3 and stop_samples
        assert {MODES[s.mode] for s in motion_samples} == {"resist"}
        assert {MODES[s.mode] for s in stop_samples} == {"passive"}
        assert all(not s.values["assistance"].any() for s in motion_samples)
        assert all(np.isfinite(s.values["tau_cmd"]).all() for s in motion_samples)
        assert all(np.isnan(s.values["tau_patient"]).all() for s in published)  # not known
        start = motion_samples[0].values["q"]
        drift = max(np.abs(s.values["q"] - start).max() for s in published)
        assert drift < math.radians(1), np.degrees(drift)  # nobody pushes: the arm stays
        assert motion_samples[-1].values["q_cmd"][ELBOW] > start[ELBOW]   # the reference moved
        final = driver.read()
        assert final.fault is None and np.all(np.abs(final.qd) < math.radians(1)), final
        for s in published:
            assert np.all(s.values["q"] >= robot.q_limits[0] - 1e-9)
            assert np.all(s.values["q"] <= robot.q_limits[1] + 1e-9)




def test_a_session_on_the_drives_refuses_assist_naming_the_mode():
    mode = "assist"
    # Assist's gains come from the twin's arm model; on drives that carry no arm they diverged,
    # so the console does not offer assist on the CANopen drives (fail closed).
    with pytest.raises(InvalidInput) as refused:
        session_interaction({"mode": mode}, driver="canopen", patient_model=None,
                            patient_capacity=None, patient_overshoot_deg=None, plan=None,
                            period_s=0.004, limits=None, joint_names=())
    assert refused.value.field == "interaction.mode" and refused.value.value == mode
    assert "twin" in refused.value.allowed
