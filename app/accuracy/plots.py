"""PNG plots of the error curves, one panel per pose component, like the paper's figures."""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

from app.accuracy.analysis import ErrorAnalysis
from app.accuracy.study import Study
from app.exceptions import InvalidInput

Curve: TypeAlias = tuple[str, NDArray[np.float64], NDArray[np.float64]]
"""One line per panel: its label, t (n,) and the pose errors (n, 6) [m, rad]."""

_PANELS = (("x", "mm", 1e3), ("y", "mm", 1e3), ("z", "mm", 1e3),
           ("α", "rad", 1.0), ("β", "rad", 1.0), ("γ", "rad", 1.0))


def plot_analysis(path: str | os.PathLike[str], analysis: ErrorAnalysis, *,
                  modes: tuple[str, ...] | None = None,
                  t_label: str = "t [rad]") -> Path:
    """Write the error curves of ``analysis`` (every mode it holds, or ``modes``) to a PNG."""
    modes = tuple(analysis.errors) if modes is None else modes
    curves = [(mode, analysis.t, analysis.errors[mode]) for mode in modes]
    budget = analysis.budget
    title = (f"{analysis.robot_id}: pose error, length error {budget[1:3].max() * 1e3:g} mm, "
             f"angle error {budget[[0, 3]].max():g} rad (max per kind)")
    return _write(path, curves, title=title, t_label=t_label)


def plot_study(path: str | os.PathLike[str], study: Study, *, mode: str = "paper") -> Path:
    """Write the study's error curves in one mode, one line per case, to a PNG."""
    curves = [(f"L = {case.length_error_m * 1e3:g} mm, A = {case.angle_error_rad:g} rad",
               analysis.t, analysis.errors[mode])
              for case, analysis in zip(study.cases, study.analyses)]
    title = f"{study.analyses[0].robot_id}: the paper's error study, mode {mode}"
    return _write(path, curves, title=title, t_label="t [rad]")


def _write(path: str | os.PathLike[str], curves: Sequence[Curve], *, title: str,
           t_label: str) -> Path:
    png = Path(path)
    if not png.parent.is_dir():
        raise InvalidInput("plot", str(png), "a file path in an existing directory")
    # Imported here: the rest of the console does not pay matplotlib's import time.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(12, 7), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 3, sharex=True)
    for ax, (name, unit, scale), column in zip(axes.flat, _PANELS, range(6)):
        # Line styles cycle so that curves lying on one another (L barely matters) stay visible.
        for (label, t, errors), style in zip(curves, itertools.cycle(("-", "--", ":", "-."))):
            ax.plot(t, np.asarray(errors)[:, column] * scale, style, label=label, linewidth=1.2)
        ax.set_title(f"Δ{name}")
        ax.set_ylabel(f"Δ{name} [{unit}]")
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(t_label)
    axes.flat[0].legend(fontsize="small")
    figure.suptitle(title)
    try:
        figure.savefig(png, format="png", dpi=100)
    except OSError as exc:
        raise InvalidInput("plot", str(png), f"a writable file path ({exc.strerror})") from None
    return png
