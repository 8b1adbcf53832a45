"""The JSON edge of the error analysis: plain dicts in the public units (mm, rad).

:func:`error_analysis_report` is what ``rehab errors`` prints with ``--json`` and what
``POST /robots/{robot}/error-analysis`` will answer: a route calls it with the request body's
fields as keyword arguments. Library code uses :mod:`app.accuracy.analysis` instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from app.accuracy.analysis import ErrorAnalysis, analyse_errors, largest_abs
from app.accuracy.inputs import check_count, check_magnitude
from app.accuracy.modes import check_mode
from app.accuracy.monte_carlo import MonteCarloEstimate, monte_carlo_covariance
from app.accuracy.motion import DEFAULT_SAMPLES, check_samples
from app.accuracy.parameters import KINDS, budget_from
from app.accuracy.study import Study, paper_study
from app.exceptions import InvalidInput
from app.kinematics import Robot, load_robot

AXIS_KEYS = ("x_mm", "y_mm", "z_mm", "alpha_rad", "beta_rad", "gamma_rad")
BUDGET_KEYS = {"theta_rad": "theta", "d_mm": "d", "a_mm": "a", "alpha_rad": "alpha"}
_TO_PUBLIC = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0])


def error_analysis_report(robot_id: str, *, length_error_mm: float, angle_error_rad: float,
                          mode: str = "paper", samples: int = DEFAULT_SAMPLES, q_deg=None,
                          t_s=None, budget: Mapping[str, object] | None = None,
                          monte_carlo_draws: int = 0, seed: int = 0,
                          series: bool = False) -> dict:
    """Error analysis of one robot and budget in one mode, as the contract's JSON shape.

    ``length_error_mm`` on every d and a, ``angle_error_rad`` on every theta and alpha; ``budget``
    overrides per kind: keys ``theta_rad``, ``d_mm``, ``a_mm``, ``alpha_rad``, each a number or
    one per joint. Motion: ``q_deg`` (n, dof) (optional ``t_s`` (n,)), else the paper's law with
    ``samples`` samples. ``monte_carlo_draws`` > 0 adds a seeded Monte-Carlo check of ``rss``
    (``draws`` perturbed runs of the whole motion); ``series`` adds the error curves.
    """
    robot, analysis = analyse_request(robot_id, length_error_mm=length_error_mm,
                                      angle_error_rad=angle_error_rad, mode=mode,
                                      samples=samples, q_deg=q_deg, t_s=t_s, budget=budget)
    return {"length_error_mm": float(length_error_mm), "angle_error_rad": float(angle_error_rad),
            **report_from_analysis(robot, analysis, mode, series=series,
                                   monte_carlo_draws=monte_carlo_draws, seed=seed)}


def analyse_request(robot_id: str, *, length_error_mm: float, angle_error_rad: float,
                    mode: str = "paper", samples: int = DEFAULT_SAMPLES, q_deg=None, t_s=None,
                    budget: Mapping[str, object] | None = None) -> tuple[Robot, ErrorAnalysis]:
    """Check a request in public units (as :func:`error_analysis_report`) and run it."""
    robot = load_robot(robot_id)
    check_mode(mode)
    check_samples(samples)
    check_magnitude("length_error_mm", length_error_mm)
    check_magnitude("angle_error_rad", angle_error_rad)
    delta = budget_from(robot.dof, length_error_m=length_error_mm * 1e-3,
                        angle_error_rad=angle_error_rad, per_parameter=_si_budget(budget))
    q = None if q_deg is None else np.radians(_numbers("q_deg", q_deg))
    t = None if t_s is None else _numbers("t_s", t_s)
    return robot, analyse_errors(robot, delta, q=q, t=t, samples=samples, modes=(mode,))


def report_from_analysis(robot: Robot, analysis: ErrorAnalysis, mode: str, *,
                         series: bool = False, monte_carlo_draws: int = 0,
                         seed: int = 0) -> dict:
    """The JSON shape of one analysis in ``mode`` (see :func:`error_analysis_report`)."""
    allowed = "0 (off) or a whole number >= 2"
    if check_count("monte_carlo_draws", monte_carlo_draws, minimum=0, allowed=allowed) == 1:
        raise InvalidInput("monte_carlo_draws", monte_carlo_draws, allowed)
    delta = analysis.budget
    report = {"robot": robot.id, "mode": mode,
              "motion": "custom" if analysis.custom_motion else "paper",
              "samples": int(analysis.q.shape[0]),
              "budget": {key: (delta[KINDS.index(kind)] * (1e3 if key.endswith("_mm") else 1.0))
                         .tolist() for key, kind in BUDGET_KEYS.items()},
              "max_abs": axes_dict(analysis.max_abs(mode)),
              "gimbal_lock_samples": int(analysis.gimbal_locked.sum()),
              "by_parameter": by_parameter(analysis)}
    if series:
        report["series"] = {"t": analysis.t.tolist(),
                            **{key: _json_numbers(column) for key, column in
                               zip(AXIS_KEYS, (analysis.errors[mode] * _TO_PUBLIC).T)}}
    if monte_carlo_draws:
        estimate = monte_carlo_covariance(robot, analysis.q, delta, draws=monte_carlo_draws,
                                          seed=seed)
        report["monte_carlo"] = monte_carlo_dict(estimate, analysis.rss_std())
    return report


def paper_study_report(*, samples: int = DEFAULT_SAMPLES, study: Study | None = None) -> dict:
    """The paper's three cases x four modes, the effect of doubling L and A, and the ranking."""
    study = paper_study(samples=samples) if study is None else study
    table = study.table()
    cases = []
    for case, analysis, rows in zip(study.cases, study.analyses, table):
        cases.append({"length_error_mm": case.length_error_m * 1e3,
                      "angle_error_rad": case.angle_error_rad,
                      "max_abs": {mode: axes_dict(row) for mode, row in zip(study.modes, rows)},
                      "by_parameter": by_parameter(analysis)})
    with np.errstate(divide="ignore", invalid="ignore"):
        doubling = {"length": table[1] / table[0], "angle": table[2] / table[0]}
    return {"robot": study.analyses[0].robot_id, "samples": int(study.analyses[0].q.shape[0]),
            "modes": list(study.modes), "cases": cases,
            "doubling_ratio": {what: {mode: axes_dict(row, scale=False)
                                      for mode, row in zip(study.modes, ratio)}
                               for what, ratio in doubling.items()}}


def axes_dict(values: np.ndarray, *, scale: bool = True) -> dict[str, float]:
    """A pose vector (6,) [m, rad] -> {"x_mm", ..., "gamma_rad"} (mm when ``scale``); an
    undefined value (NaN, or a ratio to zero) is None, JSON null."""
    values = values * _TO_PUBLIC if scale else values
    return dict(zip(AXIS_KEYS, _json_numbers(values)))


def _json_numbers(values: np.ndarray) -> list:
    return [v if math.isfinite(v) else None for v in values.tolist()]


def by_parameter(analysis: ErrorAnalysis) -> list[dict]:
    """One row per D-H parameter with its budget, contributions, shares and ranks (1 = most)."""
    s = analysis.sensitivity
    position_rank = _ranks(s.ranking(by="position_share"))
    orientation_rank = _ranks(s.ranking(by="orientation_share"))
    delta = analysis.budget.reshape(-1)
    rows = []
    for k, parameter in enumerate(analysis.parameters):
        angle = parameter.unit == "rad"
        rows.append({"joint": parameter.joint, "link": parameter.link, "kind": parameter.kind,
                     "error": float(delta[k] if angle else delta[k] * 1e3),
                     "unit": "rad" if angle else "mm",
                     "max_position_mm": float(s.max_position_m[k] * 1e3),
                     "max_orientation_rad": float(s.max_orientation_rad[k]),
                     "position_share": float(s.position_share[k]),
                     "orientation_share": float(s.orientation_share[k]),
                     "peak_position_share": float(s.peak_position_share[k]),
                     "peak_orientation_share": float(s.peak_orientation_share[k]),
                     "position_rank": int(position_rank[k]),
                     "orientation_rank": int(orientation_rank[k])})
    return rows


def monte_carlo_dict(estimate: MonteCarloEstimate, rss_std: np.ndarray) -> dict:
    """The Monte-Carlo check of ``rss`` (n, 6): largest std over the motion, beside rss's."""
    return {"draws": estimate.draws, "seed": estimate.seed,
            "max_std": axes_dict(largest_abs(estimate.std)),
            "rss_max_std": axes_dict(largest_abs(rss_std)),
            "max_abs_mean": axes_dict(largest_abs(estimate.mean))}


def _ranks(order: np.ndarray) -> np.ndarray:
    ranks = np.empty_like(order)
    ranks[order] = np.arange(1, len(order) + 1)
    return ranks


def _si_budget(budget: Mapping[str, object] | None) -> dict[str, object] | None:
    if budget is None:
        return None
    if not isinstance(budget, Mapping):
        raise InvalidInput("budget", budget, "an object with keys " + ", ".join(BUDGET_KEYS))
    out = {}
    for key, value in budget.items():
        if key not in BUDGET_KEYS:
            raise InvalidInput("budget", key, "keys " + ", ".join(BUDGET_KEYS))
        values = _numbers(f"budget.{key}", value)
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise InvalidInput(f"budget.{key}", value, "finite magnitudes >= 0, one or one a joint")
        out[BUDGET_KEYS[key]] = values * 1e-3 if key.endswith("_mm") else values
    return out


def _numbers(field: str, value: object) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(field, value, "numbers") from None
