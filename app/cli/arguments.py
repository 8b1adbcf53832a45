"""Argument types shared by the commands: each rejects bad input with a message naming it."""

from __future__ import annotations

import argparse
import math


def finite_float(text: str) -> float:
    """A finite number (``nan`` and ``inf`` are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def non_negative_float(text: str) -> float:
    value = finite_float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def add_segment_options(parser: argparse.ArgumentParser) -> None:
    """Options fitting the robot to a patient's segment lengths [m]."""
    for name in ("upper_arm", "forearm", "hand"):
        parser.add_argument(f"--{name.replace('_', '-')}-m", type=positive_float, default=None,
                            metavar="M", help=f"patient {name.replace('_', ' ')} length [m]")


def segments_from(args: argparse.Namespace) -> dict[str, float]:
    return {name: getattr(args, f"{name}_m") for name in ("upper_arm", "forearm", "hand")
            if getattr(args, f"{name}_m", None) is not None}
