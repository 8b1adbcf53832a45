"""``rehab simulate``: the dry run of an exercise on the MuJoCo twin (or simulated CANopen drives)
under the real controller and supervisor."""

from __future__ import annotations

import argparse
import uuid
from dataclasses import replace

import numpy as np

from app.cli.command import Result, add_command
from app.cli.arguments import finite_float, non_negative_float, positive_float, positive_int
from app.control.braking import MAX_BACK_OFF_DEG, BackOff
from app.cli.planning import add_plan_options, plan_from_args
from app.cli.server import _add_db, _storage
from app.control.controller import Motion
from app.control.fault_injection import Fault, FaultInjection
from app.control.driver import DriverFault
from app.control.recording import recording_csv
from app.control.rehearsal import rehearse
from app.cli.interaction import (add_interaction_options, assessment_and_teaching,
                                 interaction_from_args)
from app.interaction.setup import prepare_interaction
from app.drives import dry_run_faults
from app.exceptions import InvalidInput
from app.safety import limits_for
from app.safety.interaction import DEFAULT_INTERACTION_MAX_NM, interaction_limits_nm
from app.sessions.preparation import Console, RunOptions, prepare_run
from app.sessions.runs import DriverSpec

FAULT_KINDS = ("frozen_encoder", "stale_data", "torque_spike", "driver_fault", "heartbeat",
               *dry_run_faults.CANOPEN_FAULT_KINDS)


def register(commands) -> None:
    sim = add_command(commands, "simulate", help="dry-run an exercise on the twin under the real "
                      "controller and safety supervisor", run=_simulate)
    add_plan_options(sim, stored=True)
    stored = sim.add_argument_group("a stored prescription (instead of the exercise and ROM "
                                    "options): prepared as a session start prepares it")
    _add_db(stored)
    stored.add_argument("--prescription", type=positive_int, default=None, metavar="ID",
                        help="dry-run this prescription against the patient's current ROM, "
                        "with the patient's body mass, mode and back-off")
    twin = sim.add_argument_group("simulation")
    twin.add_argument("--realtime", action="store_true",
                      help="pace the twin to the wall clock (default: as fast as physics allows)")
    twin.add_argument("--driver", choices=("twin", "canopen"), default="twin",
                      help="twin (MuJoCo) or canopen (simulated CiA 402 drives on a virtual bus)")
    twin.add_argument("--patient-model", choices=("relaxed", "spastic", "stiff", "active"),
                      default="relaxed", help="the patient's arm in the twin (active: "
                      "voluntary torques toward the exercise's targets)")
    add_interaction_options(sim)
    twin.add_argument("--body-mass-kg", type=positive_float, default=75.0, metavar="KG",
                      help="patient body mass for the arm segments' masses (default 75)")
    twin.add_argument("--interaction-max-nm", type=positive_float, default=None, metavar="NM",
                      help="spasm protection: the largest resistance (interaction torque "
                      "minus the arm's weight), every joint [N·m] "
                      "(default per joint: " + ", ".join(
                          f"{k} {v:g}" for k, v in DEFAULT_INTERACTION_MAX_NM.items()) +
                      "; at most each joint's ceiling, twice its default)")
    twin.add_argument("--fault", choices=FAULT_KINDS, default=None,
                      help="inject a fault (fault injection) at --fault-at-s")
    twin.add_argument("--fault-at-s", type=finite_float, default=1.0, metavar="T",
                      help="when the injected fault starts [s] (default 1)")
    stops = sim.add_argument_group("stops and output")
    stops.add_argument("--stop-at-s", type=non_negative_float, default=None, metavar="T",
                       help="a clinician Stop at driver time T [s] (a protective stop at the "
                       "robot model's stop deceleration); JSON stop_time_s, stop_distance_deg")
    stops.add_argument("--back-off-deg", type=positive_float, default=None, metavar="D",
                       help="spasm response: after a resistance stop, back off D degrees "
                       f"(0 < D <= {MAX_BACK_OFF_DEG:g}; default off)")
    stops.add_argument("--back-off-speed-fraction", type=positive_float, default=0.25,
                       metavar="F", help="the back-off's peak speed, a fraction of the "
                       "velocity cap (default 0.25)")
    stops.add_argument("--out-csv", default=None, metavar="FILE",
                       help="write the recorded samples (one row per control tick): t_s, "
                       "phase, q_deg.J, q_cmd_deg.J, anatomical_deg.J, tau_interaction_nm.J")


def _stored(args: argparse.Namespace, can: dict, back_off):
    """The stored prescription, prepared as a session start prepares it
    (:func:`app.sessions.preparation.prepare_run`): (robot, rom, plan, limits, mode settings,
    active patient, driver spec, back-off, body mass)."""
    if args.exercise is not None or args.rom:
        raise InvalidInput("exercise", args.exercise or args.rom, "none with --prescription "
                           "(the stored prescription and the patient's current ROM are used)")
    storage = _storage(args)
    db = storage.connect()
    try:
        options = RunOptions(driver=args.driver, realtime=args.realtime,
                             patient_model=None if args.patient_model == "relaxed"
                             else args.patient_model,
                             patient_capacity=args.patient_capacity,
                             patient_overshoot_deg=args.patient_overshoot_deg,
                             interaction_max_nm=args.interaction_max_nm)
        prepared = prepare_run(db, args.prescription, options,
                               Console(driver=args.driver, can_channel=can["channel"]))
    finally:
        db.close()
        storage.close()
    run = prepared.interaction
    spec = replace(prepared.driver, can=can)
    return (prepared.robot, prepared.rom, prepared.plan, prepared.limits,
            None if run is None else run.settings, None if run is None else run.patient, spec,
            back_off if back_off is not None else prepared.back_off, spec.body_mass_kg)


def _simulate(args: argparse.Namespace) -> Result:
    back_off = None
    if args.back_off_deg is not None:
        try:
            back_off = BackOff(args.back_off_deg, args.back_off_speed_fraction)
        except InvalidInput as exc:
            raise InvalidInput("--back-off-deg/--back-off-speed-fraction",
                               (args.back_off_deg, args.back_off_speed_fraction),
                               exc.allowed) from None
    drive_fault = args.fault in dry_run_faults.CANOPEN_FAULT_KINDS
    if drive_fault and args.driver != "canopen":
        raise InvalidInput("--fault", args.fault, "with --driver canopen (a fault of the CAN "
                           "bus or the drives)")
    can = {"interface": "virtual", "channel": f"rehab-simulate-{uuid.uuid4().hex}",
           **dry_run_faults.driver_options(args.fault)}
    if args.prescription is not None:
        robot, rom, plan, limits, settings, patient, spec, back_off, mass = _stored(args, can,
                                                                                   back_off)
        args.body_mass_kg = mass
    else:
        if args.exercise is None or args.robot is None:
            raise InvalidInput("exercise" if args.exercise is None else "--robot", None, "an exercise id (see `rehab exercises`) with "
                               "--robot, or --prescription ID [--db PATH]")
        robot, rom, plan = plan_from_args(args)
        thresholds = interaction_limits_nm(robot.joint_names, args.interaction_max_nm)
        limits = limits_for(robot, rom, interaction_max_nm=thresholds)
        settings, patient = interaction_from_args(args, limits, robot)
        spec = DriverSpec(kind=args.driver, robot_id=robot.id,
                          segments_m=dict(robot.model.segments_m),
                          patient_model=args.patient_tone if patient else args.patient_model,
                          body_mass_kg=args.body_mass_kg, realtime=args.realtime,
                          control_period_s=1e-3, can=can)
    thresholds = limits.interaction_max
    start = plan.sample(1000.0).q[0]
    driver = spec.build(q0=start)
    samples = plan.sample(1.0 / driver.period_s)        # the driver's own control rate
    torque_limits = getattr(driver, "torque_limits_nm", None)
    console_lost_at_s = np.inf
    if args.fault == "heartbeat":
        console_lost_at_s = args.fault_at_s
    elif args.fault is not None and not drive_fault:
        driver = FaultInjection(driver, Fault(args.fault, at_s=args.fault_at_s, joint=3,
                                              torque_nm=4 * max(thresholds)))
    try:
        driver.enable()
    except DriverFault as exc:                   # the drives refused to start: nothing moved
        driver.close()
        data = {"exercise": plan.exercise, "robot": robot.id, "driver": args.driver,
                "patient_model": args.patient_model, "realtime": args.realtime,
                "status": "refused", "stop_reason": str(exc), "samples": 0,
                "realtime_factor": 0.0, "tracking_rms_deg": None, "tracking_max_deg": None,
                "max_torque_nm": None}
        return Result(_text(data), data)
    motion = Motion(samples.q, samples.qd, samples.qdd)
    arm_weight = spec.arm_weight()
    try:
        schedule = prepare_interaction(driver, plan, motion, limits, settings, patient,
                                       arm_weight)
        summary = rehearse(driver, robot, limits, motion,
                           console_lost_at_s=console_lost_at_s, torque_limits_nm=torque_limits,
                           arm_weight=arm_weight, stop_at_s=args.stop_at_s,
                           back_off=back_off, interaction=schedule,
                           on_tick=_armed_at_first_tick(driver, args) if drive_fault else None)
    finally:
        driver.close()
    recording = summary.pop("recording", None)
    summary.update(assessment_and_teaching(args, recording, robot, rom))
    if args.out_csv is not None:
        _write_csv(args.out_csv, recording, robot)
    data = {"exercise": plan.exercise, "robot": robot.id, "driver": args.driver,
            "patient_model": args.patient_model, "realtime": args.realtime, **summary}
    if patient is not None:
        data["patient_capacity"] = patient.capacity
        data["patient_overshoot_deg"] = patient.overshoot_deg
    if torque_limits is not None:
        data["torque_limits_nm"] = dict(zip(robot.joint_names, map(float, torque_limits)))
    return Result(_text(data), data)


def _armed_at_first_tick(driver, args):
    """The run's tick callback that injects the drive fault ``--fault-at-s`` after the run's
    first tick: the drives' clock starts at enable(), and the planning and the supervisor's
    set-up before the run took over 1 s at load 7 (a T in driver time struck before the
    motion, which was then refused)."""
    armed: list[bool] = []

    def on_tick(tick: int, t_s: float) -> None:
        if not armed:
            armed.append(True)
            dry_run_faults.arm(driver, args.fault, t_s + args.fault_at_s)
    return on_tick


def _write_csv(path: str, recording, robot) -> None:
    text = recording_csv(recording, robot) if recording is not None else ""
    try:
        with open(path, "w", encoding="utf-8", newline="") as f:
            f.write(text)
    except OSError as exc:
        raise InvalidInput("--out-csv", path, f"a file that can be written ({exc.strerror})"
                           ) from None


def _text(d: dict) -> str:
    arm = f"{d['patient_model']} arm" if d["driver"] == "twin" else "simulated CiA 402 drives"
    pace = "real time" if d["realtime"] or d["driver"] == "canopen" else "fast"
    lines = [f"{d['exercise']} on {d['robot']} ({d['driver']}, {arm}, {pace}): "
             f"{d['status'].upper()}"]
    if d["stop_reason"]:
        lines.append(f"  stop reason: {d['stop_reason']}")
    if d.get("stop_distance_deg") is not None:
        rest = ("never at rest" if d["stop_time_s"] is None
                else f"at rest in {d['stop_time_s'] * 1e3:.0f} ms")
        lines.append(f"  stop: {rest}, largest joint travel {d['stop_distance_deg']:.2f}°"
                     + ("; power removed" if d.get("power_off_t_s") is not None else ""))
    if d.get("samples"):
        lines += [f"  samples {d['samples']}, {d['duration_s']:.2f} s, "
                  f"{d['realtime_factor']:.1f}x real time",
                  f"  tracking error: RMS {d['tracking_rms_deg']:.3f}°, max "
                  f"{d['tracking_max_deg']:.3f}°",
                  f"  peak motor torque {d['max_torque_nm']:.2f} N·m, peak interaction torque "
                  f"{d['max_interaction_torque_nm']:.2f} N·m, peak speed "
                  f"{d['peak_velocity_deg_s']:.2f}°/s"]
        if d.get("mode", "passive") != "passive" or d.get("robot_work_fraction") is not None:
            share = d.get("robot_work_fraction")
            lines.append(f"  {d.get('mode')} mode: robot work {d['robot_work_j']:.3f} J"
                         + ("" if share is None else f" ({share:.0%} of the positive work)")
                         + f", interaction torque RMS {d['interaction_torque_rms_nm']:.3f} N·m"
                         + (f", assistance {d['assistance']:.2f}" if "assistance" in d else ""))
        use = d.get("torque_use_by_joint") or {}
        if use:
            lines.append("  torque use of limit: " + ", ".join(f"{k} {v:.0%}"
                                                             for k, v in use.items()))
    return "\n".join(lines)
