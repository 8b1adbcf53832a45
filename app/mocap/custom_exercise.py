"""A stored custom exercise as the planner's template, and exported in the templates' TOML."""

from __future__ import annotations

from typing import Any

from app.mocap.keyframe_extraction import exercise_from_keyframes
from app.storage.custom_exercises import CUSTOM_PREFIX
from app.trajectory.library import ExerciseTemplate


def template_from_record(record: dict[str, Any]) -> ExerciseTemplate:
    """The stored record (app.storage.custom_exercises) -> a template for plan_exercise."""
    kind = record["source_kind"]
    if kind == "composed":
        source = "composed by a clinician"
    elif kind == "demonstration":        # app.interaction.teaching
        source = f"demonstrated in transparent mode ({record['source_name']})"
    else:
        source = (f"motion capture {record['source_name']} "
                  f"(sha256 {record['source_sha256'][:12]})")
    return exercise_from_keyframes(
        f"{CUSTOM_PREFIX}{record['id']}", f"{record['name']} (v{record['version']})",
        record["robot"], record["keyframes"],
        source=f"custom exercise of patient {record['patient_id']}: {source}",
        description=f"{record['name']}, version {record['version']}")


def template_toml(template: ExerciseTemplate) -> str:
    """The template in the shape of models/exercises/*.toml."""
    def text(value: str) -> str:
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    lines = [f"id = {text(template.id)}", f"name = {text(template.name)}",
             f"description = {text(template.description)}", f"source = {text(template.source)}",
             "robots = [" + ", ".join(text(r) for r in template.robots) + "]", "",
             "[parameters]"]
    lines += [f"{k} = {v!r}" for k, v in template.defaults.items()]
    for key in template.keyframes:
        posture = ", ".join(f"{j} = {v!r}" for j, v in key.posture_deg.items())
        lines += ["", "[[keyframes]]", f"name = {text(key.name)}", f"share = {key.share!r}"]
        if key.stop:
            lines.append("stop = true")
        if key.dwell:
            lines.append("dwell = true")
        lines.append(f"posture_deg = {{ {posture} }}")
    return "\n".join(lines) + "\n"
