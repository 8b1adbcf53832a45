"""``rehab errors``: static error analysis of the mechanism (BRIEF §4)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from app.accuracy import (AXIS_KEYS, MODES, paper_study, paper_study_report, plot_analysis,
                          plot_study)
from app.accuracy.motion import DEFAULT_SAMPLES
from app.accuracy.report import analyse_request, report_from_analysis
from app.cli.command import Result, add_command
from app.cli.arguments import finite_float, positive_int
from app.exceptions import InvalidInput
from app.kinematics import known_robots, load_robot

_KIND_OPTIONS = (("theta_error_rad", "theta_rad", "rad"), ("d_error_mm", "d_mm", "mm"),
                 ("a_error_mm", "a_mm", "mm"), ("alpha_error_rad", "alpha_rad", "rad"))


def register(commands) -> None:
    errors = add_command(
        commands, "errors", run=_errors,
        help="static error analysis: how errors of every D-H parameter move the hand pose")
    errors.add_argument("robot", help="robot id (" + ", ".join(known_robots()) + ")")
    errors.add_argument("--length-error-mm", type=non_negative_float, metavar="L",
                        help="error of every d and a [mm] (required unless --study)")
    errors.add_argument("--angle-error-rad", type=non_negative_float, metavar="A",
                        help="error of every theta and alpha [rad] (required unless --study)")
    errors.add_argument("--mode", choices=MODES, default="paper",
                        help="paper: signed first-order sum, every error positive (default); "
                             "worst: sum of absolute terms; rss: 1-sigma statistical; "
                             "exact: perturbed forward kinematics")
    errors.add_argument("--samples", type=positive_int, default=DEFAULT_SAMPLES, metavar="N",
                        help=f"samples of the paper's motion law over t in [0, 2 pi] "
                             f"(default {DEFAULT_SAMPLES})")
    errors.add_argument("--motion-csv", type=Path, metavar="PATH",
                        help="custom motion instead of the paper's law: a CSV of q [deg], one "
                             "row per sample, one column per joint; an optional header row, "
                             "with a first column named t_s for sample times [s]")
    for dest, _, unit in _KIND_OPTIONS:
        errors.add_argument("--" + dest.replace("_", "-"), type=non_negative_float, default=None,
                            metavar=unit.upper(), dest=dest,
                            help=f"override the error of every {dest.split('_')[0]} [{unit}]")
    errors.add_argument("--study", action="store_true",
                        help="the paper's study: cases (L, A) = (0.05 mm, 0.02 rad), "
                             "(0.10 mm, 0.02 rad), (0.05 mm, 0.04 rad), every mode")
    errors.add_argument("--monte-carlo", type=positive_int, default=0, metavar="DRAWS",
                        help="add a seeded Monte-Carlo check of rss with this many draws (>= 2)")
    errors.add_argument("--seed", type=int, default=0, metavar="S",
                        help="Monte-Carlo seed, a whole number >= 0 (default 0)")
    errors.add_argument("--series", action="store_true",
                        help="with --json: include the error curves")
    errors.add_argument("--top", type=positive_int, default=8, metavar="K",
                        help="parameters listed in the ranking (default 8)")
    errors.add_argument("--plot", type=Path, metavar="PATH",
                        help="write the error curves to a PNG (with --study: the three cases "
                             "in --mode)")


def non_negative_float(text: str) -> float:
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def _errors(args: argparse.Namespace) -> Result:
    if args.study:
        return _study(args)
    for option in ("length_error_mm", "angle_error_rad"):
        if getattr(args, option) is None:
            raise InvalidInput("--" + option.replace("_", "-"), None,
                               "a number >= 0 (required unless --study)")
    if args.monte_carlo == 1:
        raise InvalidInput("--monte-carlo", 1, "a whole number of draws >= 2")
    q_deg, t_s = (None, None) if args.motion_csv is None else _read_motion(
        args.motion_csv, load_robot(args.robot).dof)
    budget = {key: getattr(args, dest) for dest, key, _ in _KIND_OPTIONS
              if getattr(args, dest) is not None}
    robot, analysis = analyse_request(args.robot, length_error_mm=args.length_error_mm,
                                      angle_error_rad=args.angle_error_rad, mode=args.mode,
                                      samples=args.samples, q_deg=q_deg, t_s=t_s,
                                      budget=budget or None)
    data = {"length_error_mm": args.length_error_mm, "angle_error_rad": args.angle_error_rad,
            **report_from_analysis(robot, analysis, args.mode, series=args.series,
                                   monte_carlo_draws=args.monte_carlo, seed=args.seed)}
    if args.plot is not None:
        t_label = "sample" if q_deg is not None and t_s is None else (
            "t [s]" if t_s is not None else "t [rad]")
        data["plot"] = str(plot_analysis(args.plot, analysis, t_label=t_label))
    lines = [f"{robot.id} error analysis, mode {args.mode}, {data['motion']} motion "
             f"({data['samples']} samples), L = {args.length_error_mm:g} mm, "
             f"A = {args.angle_error_rad:g} rad",
             "  max |error|  " + _axes_line(data["max_abs"])]
    if "monte_carlo" in data:
        mc = data["monte_carlo"]
        lines += [f"  Monte-Carlo ({mc['draws']} draws, seed {mc['seed']}), max std",
                  "    sampled    " + _axes_line(mc["max_std"]),
                  "    rss        " + _axes_line(mc["rss_max_std"])]
    lines += _ranking_lines(data["by_parameter"], args.top)
    if "plot" in data:
        lines.append(f"  plot: {data['plot']}")
    return Result("\n".join(lines), data)


def _study(args: argparse.Namespace) -> Result:
    robot = load_robot(args.robot)
    study = paper_study(robot=robot, samples=args.samples)
    data = paper_study_report(study=study)
    lines = [f"{robot.id}: the paper's error study, motion law over t in [0, 2 pi], "
             f"{data['samples']} samples; max |error| over the motion (rss: 1 sigma)",
             f"  {'L [mm]':>6} {'A [rad]':>7} {'mode':<6} " + " ".join(
                 f"{key:>10}" for key in AXIS_KEYS)]
    for case in data["cases"]:
        for mode, row in case["max_abs"].items():
            lines.append(f"  {case['length_error_mm']:6.2f} {case['angle_error_rad']:7.3f} "
                         f"{mode:<6} " + " ".join(f"{row[k]:10.4f}" for k in AXIS_KEYS))
    for what, label in (("length", "doubling L"), ("angle", "doubling A")):
        lines.append(f"  {label}: ratio of max |error| (case {2 if what == 'length' else 3} "
                     f"/ case 1)")
        for mode, row in data["doubling_ratio"][what].items():
            lines.append(f"    {mode:<6} " + " ".join(f"{row[k]:10.3f}" for k in AXIS_KEYS))
    lines += _ranking_lines(data["cases"][0]["by_parameter"], args.top, label=" (case 1)")
    if args.plot is not None:
        data["plot"] = str(plot_study(args.plot, study, mode=args.mode))
        lines.append(f"  plot ({args.mode}): {data['plot']}")
    return Result("\n".join(lines), data)


def _axes_line(values: dict) -> str:
    return "  ".join(f"{key.split('_')[0]} {values[key]:.4f} {key.split('_')[1]}"
                     for key in AXIS_KEYS)


def _ranking_lines(rows: list[dict], top: int, *, label: str = "") -> list[str]:
    lines = []
    for by, unit in (("position", "mm"), ("orientation", "rad")):
        ranked = sorted(rows, key=lambda row: row[f"{by}_rank"])[:top]
        lines.append(f"  parameters by share of the mean-square {by} error{label}:")
        lines += [f"    {row[f'{by}_rank']:2d}. {row['joint']:<20} {row['kind']:<5} "
                  f"share {row[f'{by}_share']:6.1%}   alone up to "
                  f"{row[f'max_{by}_{unit}']:.4f} {unit}" for row in ranked]
    return lines


def _read_motion(path: Path, dof: int) -> tuple[list, list | None]:
    """A motion CSV -> (q_deg rows, t_s or None); errors name --motion-csv."""
    try:
        lines = [line for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInput("--motion-csv", str(path), f"a readable CSV file ({exc})") from None
    header = None
    if lines and not _is_number(lines[0].split(",")[0]):
        header, lines = [name.strip() for name in lines[0].split(",")], lines[1:]
    timed = header is not None and header[0] == "t_s"
    try:
        rows = np.array([[float(v) for v in line.split(",")] for line in lines], dtype=float)
    except ValueError:
        raise InvalidInput("--motion-csv", str(path), "rows of numbers separated by commas") \
            from None
    width = dof + 1 if timed else dof
    if rows.ndim != 2 or rows.shape[0] < 1 or rows.shape[1] != width:
        raise InvalidInput("--motion-csv", str(path),
                           f"at least one row of {width} columns "
                           f"({'t_s, ' if timed else ''}q1..q{dof} in deg)")
    if not np.all(np.isfinite(rows)):
        raise InvalidInput("--motion-csv", str(path), "finite numbers only")
    return (rows[:, 1:].tolist(), rows[:, 0].tolist()) if timed else (rows.tolist(), None)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
