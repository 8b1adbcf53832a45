"""What an exercise is called where a person reads it: a template's ``name`` from the library,
a custom exercise's name (and version) from the patient's record; the id only where neither
exists any more."""

from __future__ import annotations

from app.storage import custom_exercises as custom_store
from app.trajectory.library import exercise_templates


def exercise_name(db, exercise: str) -> str:
    """The name of the exercise a prescription names by id (``elbow_lift``, ``custom-7``)."""
    custom_id = custom_store.custom_exercise_id(exercise)
    if custom_id is not None:
        record = custom_store.get_custom_exercise(db, custom_id)
        return exercise if record is None else f"{record['name']} (v{record['version']})"
    template = exercise_templates().get(exercise)
    return exercise if template is None else template.name
