"""Captured joint angles to keyframes, and keyframes to an exercise the planner takes.

Candidates are the rests and reversals of the motion: the local minima of the joint-space speed
(|dθ/dt| over every joint) and the samples where a joint's velocity changes sign after moving at
least the tolerance. They are simplified by Ramer-Douglas-Peucker among the candidates: a
keyframe is kept when the captured motion strays more than ``tolerance_deg`` (any joint) from the
straight joint-space line between its neighbours. A keyframe where the capture rested (speed
below 5 % of its peak) is a stop. Times between keyframes are kept as captured: the planner
stretches them only where the caps need it (and says so).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.exceptions import InvalidInput
from app.trajectory.library import ExerciseTemplate, TemplateKeyframe

DEFAULT_TOLERANCE_DEG = 4.0
_REST_FRACTION = 0.05
_MIN_CLOSING_S = 1.0


@dataclass(frozen=True)
class CapturedKeyframe:
    """A keyframe of the capture: t_s, anatomical_deg (dof,), stop."""

    t_s: float
    anatomical_deg: tuple[float, ...]
    stop: bool


def extract_keyframes(t_s: NDArray[np.float64], anatomical_deg: NDArray[np.float64], *,
                      tolerance_deg: float = DEFAULT_TOLERANCE_DEG) -> list[CapturedKeyframe]:
    """(n,), (n, dof) -> keyframes, the first and last samples always among them."""
    if not (np.isfinite(tolerance_deg) and tolerance_deg > 0):
        raise InvalidInput("tolerance_deg", tolerance_deg, "a finite tolerance > 0 deg")
    angles = np.asarray(anatomical_deg, dtype=float)
    velocity = np.gradient(angles, t_s, axis=0)
    speed = np.linalg.norm(velocity, axis=1)
    n = len(t_s)
    minima = np.nonzero((speed[1:-1] <= speed[:-2]) & (speed[1:-1] < speed[2:]))[0] + 1
    reversals = np.nonzero(np.any(np.sign(velocity[1:]) * np.sign(velocity[:-1]) < 0,
                                  axis=1))[0] + 1
    candidates = np.unique(np.concatenate([[0, n - 1], minima, reversals]))
    keep = _simplify(t_s, angles, candidates, tolerance_deg)
    rest = _REST_FRACTION * speed.max()
    return [CapturedKeyframe(float(t_s[i]), tuple(float(a) for a in angles[i]),
                             bool(speed[i] <= rest or i in (0, n - 1))) for i in keep]


def _simplify(t_s: NDArray[np.float64], angles: NDArray[np.float64], candidates: NDArray[np.intp],
              tolerance_deg: float) -> list[int]:
    """Ramer-Douglas-Peucker in joint space, keyframes only at candidate samples."""
    kept = {int(candidates[0]), int(candidates[-1])}
    stack = [(int(candidates[0]), int(candidates[-1]))]
    while stack:
        a, b = stack.pop()
        inner = candidates[(candidates > a) & (candidates < b)]
        if inner.size == 0:
            continue
        s = (t_s[a + 1:b] - t_s[a]) / (t_s[b] - t_s[a])
        line = angles[a] + s[:, None] * (angles[b] - angles[a])
        stray = np.abs(angles[a + 1:b] - line).max(axis=1)
        worst = np.argmax(stray)
        if stray[worst] <= tolerance_deg:
            continue
        # The candidate nearest the worst sample takes its place.
        pick = int(inner[np.argmin(np.abs(inner - (a + 1 + worst)))])
        kept.add(pick)
        stack += [(a, pick), (pick, b)]
    return sorted(kept)


def exercise_from_keyframes(exercise_id: str, name: str, robot_id: str,
                            keyframes: list[dict[str, Any]], *, source: str, description: str = "",
                            repetitions: int = 1, hold_s: float = 0.0) -> ExerciseTemplate:
    """Stored keyframes ``{"name", "t_s", "posture_deg": {joint: deg}, "stop", "dwell_s"}`` ->
    a template the planner takes like a shipped one. The cycle returns to the first keyframe: a
    last keyframe equal to the first (within 0.5°) closes it, else a closing move is added."""
    if len(keyframes) < 2:
        raise InvalidInput("keyframes", len(keyframes), "at least 2 keyframes")
    if all("move_s" in k for k in keyframes):       # composed: each move's time given
        times = np.cumsum([0.0] + [float(k["move_s"]) for k in keyframes[1:]]).tolist()
        keyframes = [*keyframes, {**keyframes[0], "t_s": times[-1] + keyframes[0]["move_s"]}]
        times.append(keyframes[-1]["t_s"])
    else:
        times = [float(k["t_s"]) for k in keyframes]
    if not all(np.isfinite(times)) or any(b <= a for a, b in zip(times, times[1:])):
        raise InvalidInput("keyframes.t_s", times, "finite times, strictly increasing")
    postures = [{j: float(v) for j, v in k["posture_deg"].items()} for k in keyframes]
    first, last = postures[0], postures[-1]
    closes = set(first) == set(last) and all(abs(first[j] - last[j]) <= 2.0 for j in first) \
        and len(keyframes) > 2
    if closes and len(keyframes) > 2:
        keyframes, postures = keyframes[:-1], postures[:-1]
        closing_s = times[-1] - times[-2]
        times = times[:-1]
    else:
        closing_s = max(_MIN_CLOSING_S, float(np.mean(np.diff(times))))
    dwells = [float(k.get("dwell_s", 0.0)) for k in keyframes]
    rows = []
    for i, (k, posture) in enumerate(zip(keyframes, postures)):
        share = closing_s if i == 0 else times[i] - times[i - 1]
        rows.append(TemplateKeyframe(name=str(k.get("name") or f"k{i}"), share=share,
                                     stop=bool(k.get("stop", False)), dwell=dwells[i] > 0,
                                     posture_deg=posture))
    hold = max(dwells) if any(dwells) else hold_s
    duration = float(sum(r.share for r in rows))
    return ExerciseTemplate(id=exercise_id, name=name, description=description, source=source,
                            robots=(robot_id,),
                            defaults={"duration_s": duration, "repetitions": repetitions,
                                      "hold_s": hold},
                            keyframes=tuple(rows))
