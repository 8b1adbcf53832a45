"""The exercise library: one TOML file per template in ``models/exercises/``, read and checked.

A template is data: its parameters' defaults and a cycle of keyframes. Each keyframe has a
``posture_deg`` (anatomical degrees per joint, 0 = neutral where left out): the joint-space
definition and the fallback. ``hand = true`` makes it a hand target instead: the point the posture
reaches on the robot's reference arm, relative to the trunk and scaled by the patient's arm length,
solved by closed-form IK (see :mod:`app.trajectory.targets`). ``share`` is the part of one
repetition's moving time spent on the move arriving at the keyframe (for the first keyframe: the
move returning to it); ``stop`` brings the motion to rest there; ``dwell`` rests there for
``hold_s``. A single-joint template (``kind = "single_joint"``) becomes one exercise per joint id;
its keyframes name a point of the exercised joint's band (``exercised = "low" | "centre" |
"high"``) and the other joints hold ``held_deg.default`` with the changes of ``held_deg.<exercised
joint>``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from app.kinematics import Robot
from app.exceptions import ExerciseFileError, InvalidInput, UnknownExercise, UnknownRobot
from app.kinematics import JOINT_ORDER
from app.kinematics.model import MODELS_DIR, load_model
from app.model_files import Fields, read_toml

EXERCISES_DIR = MODELS_DIR / "exercises"
MIN_REPETITION_S = 0.1     # our floor: shorter is no exercise, and 1e-300 s breaks the planner


@dataclass(frozen=True)
class Parameter:
    """A template parameter: its bounds and unit; the default comes from the template file."""

    name: str
    kind: type
    minimum: float
    maximum: float
    unit: str
    help: str
    exclusive_minimum: bool = False

    def check(self, value: object, *, field_name: str | None = None) -> float | int:
        name = field_name or self.name
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or (self.kind is int and not float(value).is_integer()) \
                or not math.isfinite(value):
            raise InvalidInput(name, value, f"a {'whole ' if self.kind is int else ''}number "
                               f"{self.bounds_text()}")
        low_ok = value > self.minimum if self.exclusive_minimum else value >= self.minimum
        if not (low_ok and value <= self.maximum):
            raise InvalidInput(name, value, self.bounds_text())
        checked: float | int = self.kind(value)
        return checked

    def bounds_text(self) -> str:
        low = ">" if self.exclusive_minimum else ">="
        unit = f" {self.unit}" if self.unit else ""
        return f"{low} {self.minimum:g} and <= {self.maximum:g}{unit}"


PARAMETERS = {p.name: p for p in (
    Parameter("duration_s", float, MIN_REPETITION_S, 600.0, "s", "moving time of one "
              "repetition (dwells add to it); stretched when the caps need it"),
    Parameter("repetitions", int, 1, 200, "", "full-range repetitions"),
    Parameter("hold_s", float, 0.0, 60.0, "s", "dwell at each dwell keyframe"),
    Parameter("fraction", float, 0.0, 1.0, "", "part of the patient's range the exercised joint "
              "moves through, centred", exclusive_minimum=True),
)}


@dataclass(frozen=True)
class TemplateKeyframe:
    name: str
    share: float
    stop: bool
    dwell: bool
    posture_deg: dict[str, float]
    hand: bool = False
    exercised: str | None = None


@dataclass(frozen=True)
class ExerciseTemplate:
    """One exercise; ``joint`` is the exercised joint of a single-joint exercise."""

    id: str
    name: str
    description: str
    source: str
    robots: tuple[str, ...]
    defaults: dict[str, float | int]
    keyframes: tuple[TemplateKeyframe, ...]
    joint: str | None = None
    held_deg: dict[str, float] = field(default_factory=dict)
    path: str = ""

    def available_on(self, robot: Robot) -> bool:
        return robot.id in self.robots and (self.joint is None or self.joint in robot.joint_names)

    def parameters(self) -> list[dict[str, Any]]:
        """Parameters with defaults, bounds and units (for listings)."""
        return [{"name": n, "default": v, "unit": PARAMETERS[n].unit,
                 "allowed": PARAMETERS[n].bounds_text(), "help": PARAMETERS[n].help}
                for n, v in self.defaults.items()]


def exercise_catalogue(robot: Robot | None = None) -> list[dict[str, Any]]:
    """The templates (available on ``robot`` when given) as plain data, sorted by id: id, name,
    description, source, kind, joint, robots, keyframe names, parameters (for listings)."""
    rows = []
    for template in sorted(exercise_templates().values(), key=lambda t: t.id):
        robots = [r for r in template.robots
                  if template.joint is None or template.joint in _joint_names(r)]
        if robot is not None and not template.available_on(robot):
            continue
        rows.append({"id": template.id, "name": template.name,
                     "description": template.description, "source": template.source,
                     "kind": "single_joint" if template.joint else "keyframes",
                     "joint": template.joint, "robots": robots,
                     "keyframes": [k.name for k in template.keyframes],
                     "parameters": template.parameters()})
    return rows


@lru_cache(maxsize=16)
def _joint_names(robot_id: str) -> tuple[str, ...]:
    try:
        return tuple(j.id for j in load_model(robot_id).joints)
    except UnknownRobot:
        return ()


def exercise_templates(directory: Path = EXERCISES_DIR) -> dict[str, ExerciseTemplate]:
    """Every template of the library by id (single-joint templates expanded per joint)."""
    return dict(_load_all(str(directory)))


def exercise_template(exercise_id: str, robot: Robot | None = None) -> ExerciseTemplate:
    """The template ``exercise_id`` (available on ``robot`` when given)."""
    templates = exercise_templates()
    template = templates.get(exercise_id)
    if template is None or (robot is not None and not template.available_on(robot)):
        raise UnknownExercise(exercise_id, sorted(t.id for t in templates.values()
                                                  if robot is None or t.available_on(robot)))
    return template


@lru_cache(maxsize=4)
def _load_all(directory: str) -> tuple[tuple[str, ExerciseTemplate], ...]:
    out: dict[str, ExerciseTemplate] = {}
    for path in sorted(Path(directory).glob("*.toml")):
        for template in _parse(path):
            if template.id in out:
                raise ExerciseFileError(str(path), "id", f"{template.id!r} is defined twice")
            out[template.id] = template
    return tuple(out.items())


def _parse(path: Path) -> list[ExerciseTemplate]:
    source = str(path)
    top = Fields(source, read_toml(path, ExerciseFileError), error=ExerciseFileError)
    kind = top.data.get("kind", "keyframes")
    if kind not in ("keyframes", "single_joint"):
        top.fail("kind", f"got {kind!r}; 'keyframes' or 'single_joint'")
    defaults = _parameters(top.table("parameters"))
    robots = tuple(top.value("robots", list))
    if not robots or not all(isinstance(r, str) for r in robots):
        top.fail("robots", "must be a non-empty list of robot ids")
    rows = top.rows("keyframes")
    if len(rows) < 2:
        top.fail("keyframes", "a cycle needs at least 2 keyframes")
    keyframes = tuple(_keyframe(row, single_joint=kind == "single_joint") for row in rows)
    common = dict(name=top.value("name", str), description=top.value("description", str),
                  source=top.value("source", str), robots=robots, defaults=defaults,
                  keyframes=keyframes, path=source)
    if kind == "keyframes":
        return [ExerciseTemplate(id=top.value("id", str), **common)]
    held = top.table("held_deg")
    for key in held.data:
        if key != "default" and key not in JOINT_ORDER:
            held.fail(key, "must be 'default' or a joint id")
    base = _posture(held, "default")
    templates = []
    for joint in JOINT_ORDER:
        override = _posture(held, joint)
        templates.append(ExerciseTemplate(
            id=joint, joint=joint, held_deg={**base, **override},
            **{**common, "name": _sentence(common["name"].format(joint=joint.replace("_", " "))),
               "description": common["description"].format(joint=joint.replace("_", " "))}))
    return templates


def _sentence(text: str) -> str:
    """``text`` with a capital first letter (a name that starts with ``{joint}``)."""
    return text[:1].upper() + text[1:]


def _parameters(table: Fields) -> dict[str, float | int]:
    """The template's parameter defaults, each checked as a prescription's would be."""
    out = {}
    for name, value in table.data.items():
        if name not in PARAMETERS:
            table.fail(name, "unknown parameter; known: " + ", ".join(PARAMETERS))
        try:
            out[name] = PARAMETERS[name].check(value)
        except InvalidInput as exc:
            table.fail(name, str(exc))
    for name in ("duration_s", "repetitions"):
        if name not in out:
            table.fail(name, "missing")
    return out


def _posture(table: Fields, key: str) -> dict[str, float]:
    """``key = {joint id = degrees, ...}`` of ``table`` (none: an empty posture)."""
    if not table.has(key):
        return {}
    posture = table.table(key)
    posture.known(JOINT_ORDER)
    return {joint: posture.number(joint) for joint in posture.data}


def _keyframe(row: Fields, *, single_joint: bool) -> TemplateKeyframe:
    row.known(("name", "share", "stop", "dwell", "posture_deg", "hand", "exercised"))
    share = row.number("share", above=0.0)
    flags = {key: _flag(row, key) for key in ("stop", "dwell", "hand")}
    exercised = row.data.get("exercised")
    if single_joint != (exercised is not None) or \
            exercised not in (None, "low", "centre", "high"):
        row.fail("exercised", "single-joint keyframes need exercised = 'low', 'centre' or "
                              "'high'; other templates none")
    return TemplateKeyframe(name=row.value("name", str), share=share, **flags,
                            posture_deg=_posture(row, "posture_deg"), exercised=exercised)


def _flag(row: Fields, key: str) -> bool:
    """An optional true/false (false when absent)."""
    return row.value(key, bool) if row.has(key) else False
