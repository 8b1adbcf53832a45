"""The interaction-mode options of ``rehab simulate``: the mode, its parameters and the simulated
active patient."""

from __future__ import annotations

import argparse

from app.cli.arguments import finite_float
from app.exceptions import InvalidInput
from app.interaction import MODES, ModeSettings
from app.twin.active_patient import ActivePatient

_DEFAULTS = ModeSettings()


def add_interaction_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("interaction modes")
    group.add_argument("--mode", choices=MODES, default="passive",
                       help="passive (position-controlled, default), transparent, assist "
                       "(assist-as-needed) or resist")
    group.add_argument("--assist-max", type=finite_float, default=_DEFAULTS.assist_max,
                       metavar="A", help="assist: the clinician's largest assistance 0..1")
    group.add_argument("--assist-initial", type=finite_float, default=None, metavar="A",
                       help="assist: the first repetition's assistance 0..1 (default "
                       "--assist-max)")
    group.add_argument("--assist-wait-max-s", type=finite_float, default=_DEFAULTS.wait_max_s,
                       metavar="S", help="assist: the longest the reference waits for a "
                       "lagging patient in one repetition, then the robot completes it "
                       f"(default {_DEFAULTS.wait_max_s:g}; 0: the reference follows the clock)")
    group.add_argument("--assist-wait-band-deg", type=finite_float,
                       default=_DEFAULTS.wait_band_deg, metavar="D",
                       help="assist: the tracking band; the reference waits while the patient "
                       f"lags by more (default {_DEFAULTS.wait_band_deg:g})")
    group.add_argument("--resist-damping-nm-s-rad", type=finite_float,
                       default=_DEFAULTS.resist_damping_nm_s_rad, metavar="B",
                       help="resist: viscous resistance, every joint [N·m·s/rad]")
    group.add_argument("--resist-stiffness-nm-rad", type=finite_float,
                       default=_DEFAULTS.resist_stiffness_nm_rad, metavar="K",
                       help="resist: elastic resistance about the start pose [N·m/rad]")
    group.add_argument("--weight-support", type=finite_float, default=_DEFAULTS.weight_support,
                       metavar="S", help="transparent: share of the arm's weight carried 0..1")
    group.add_argument("--patient-capacity", type=finite_float, default=None, metavar="C",
                       help="active patient: capacity 0..1 of a healthy adult's effort "
                       "(default 1)")
    group.add_argument("--patient-overshoot-deg", type=finite_float, default=None,
                       metavar="D", help="active patient: aim D degrees past every keyframe")
    group.add_argument("--patient-tone", choices=("relaxed", "spastic", "stiff"),
                       default="relaxed", help="active patient: the arm's tone (spasticity, "
                       "contracture)")
    group.add_argument("--patient-fatigue-work-j", type=finite_float, default=None,
                       metavar="W", help="active patient: capacity falls to 1/e after W joules")
    group.add_argument("--patient-range", nargs=3, action="append", default=[],
                       metavar=("JOINT", "MIN", "MAX"), help="active patient: the patient's own "
                       "active range of a joint [anatomical deg] (repeatable)")
    group.add_argument("--assess-rom", choices=("active", "passive"), default=None,
                       help="transparent mode: propose a ROM version from the reached range "
                       "(JSON rom_proposal; confirm it with PUT /patients/{pid}/rom)")
    group.add_argument("--teach", default=None, metavar="NAME",
                       help="transparent mode: the demonstrated motion as a custom exercise "
                       "(JSON demonstration: keyframes and its plan's duration)")


def interaction_from_args(args, limits, robot) -> tuple[ModeSettings | None,
                                                        ActivePatient | None]:
    """(the mode's settings, None for passive; the active patient, None unless
    ``--patient-model active``), validated against the supervisor's limits."""
    active = args.patient_model == "active"
    if (args.assess_rom or args.teach) and args.mode != "transparent":
        raise InvalidInput("--assess-rom/--teach", args.assess_rom or args.teach,
                           "with --mode transparent")
    for name in ("patient_capacity", "patient_overshoot_deg", "patient_fatigue_work_j",
                 "patient_range"):
        if getattr(args, name) not in (None, []) and not active:
            raise InvalidInput("--" + name.replace("_", "-"), getattr(args, name),
                               "with --patient-model active")
    if args.mode != "passive" and args.driver != "twin":
        raise InvalidInput("--mode", args.mode, "passive with --driver canopen (the "
                           "interaction modes run on the twin in this version)")
    if active and args.driver != "twin":
        raise InvalidInput("--patient-model", "active", "with --driver twin")
    patient = None
    if active:
        patient = ActivePatient(
            capacity=1.0 if args.patient_capacity is None else args.patient_capacity,
            overshoot_deg=args.patient_overshoot_deg or 0.0,
            fatigue_work_j=args.patient_fatigue_work_j,
            range_deg=_ranges(args.patient_range) or None)
    if args.mode == "passive":
        return None, patient
    initial = args.assist_initial if args.assist_initial is not None else args.assist_max
    settings = ModeSettings(mode=args.mode, assist_max=args.assist_max, assist_initial=initial,
                            wait_max_s=args.assist_wait_max_s,
                            wait_band_deg=args.assist_wait_band_deg,
                            resist_damping_nm_s_rad=args.resist_damping_nm_s_rad,
                            resist_stiffness_nm_rad=args.resist_stiffness_nm_rad,
                            weight_support=args.weight_support)
    settings.check_resistance(limits, robot.joint_names)
    return settings, patient


def _ranges(rows) -> dict:
    out = {}
    for joint, lo, hi in rows:
        try:
            out[joint] = (float(lo), float(hi))
        except ValueError:
            raise InvalidInput("--patient-range", [joint, lo, hi], "JOINT MIN MAX in degrees"
                               ) from None
    return out


def assessment_and_teaching(args, recording, robot, rom) -> dict:
    """The JSON additions of --assess-rom and --teach (empty without them)."""
    from app.interaction.assessment import rom_proposal
    from app.interaction.teaching import exercise_from_demonstration
    out = {}
    if recording is None:
        return out
    if args.assess_rom:
        out["rom_proposal"] = rom_proposal(recording, robot, rom, kind=args.assess_rom)
    if args.teach:
        shown = exercise_from_demonstration(recording, robot, rom, name=args.teach)
        out["demonstration"] = {"name": args.teach, "keyframes": shown.keyframes,
                                "planned_duration_s": shown.plan.duration_s}
    return out
