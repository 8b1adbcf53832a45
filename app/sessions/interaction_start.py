"""What a session's start makes of its prescription's interaction mode and the twin's patient.

The twin's patient must be able to take part in an interactive mode: a relaxed arm does nothing
in transparent mode (the supervisor stops it as it sags). So on the twin an interaction mode
defaults to the **active** simulated patient (:mod:`app.twin.active_patient`), at the session
request's ``patient_capacity`` (default 1: a capable patient) and ``patient_overshoot_deg``
(default 0); the request may name another arm (relaxed, spastic, stiff: the robot then works on
a patient who does not move by himself). The active patient's tone is relaxed; the rehearsal
ahead of motion runs on that tone, position-controlled (:mod:`app.sessions.session_run`). On the
CANopen driver there is no simulated patient in the drives: ``active`` is refused there, and so
is assist-as-needed (:data:`DRIVE_MODES`): its impedance gains are sized from the twin's arm
model, and on the simulated drives, which carry no arm, an assist run diverged (64°/s at the
shoulder 1.5 s in) until the supervisor stopped it. Until the gains are identified on the drives
with the arm, the console does not offer assist on them (fail closed).
"""

from __future__ import annotations

from app.exceptions import InvalidInput
from app.interaction import ModeSettings
from app.interaction.setup import keyframe_ticks, repetition_ticks
from app.sessions.runs import InteractionRun
from app.twin.active_patient import ActivePatient

ACTIVE = "active"
ACTIVE_TONE = "relaxed"
DRIVE_MODES = ("passive", "transparent", "resist")      # the modes sessions run on the drives


def session_interaction(stored: dict | None, *, driver: str, patient_model: str | None,
                        patient_capacity: float | None, patient_overshoot_deg: float | None,
                        plan, period_s: float, limits, joint_names
                        ) -> tuple[InteractionRun | None, str]:
    """(the run's interaction, None for a passive run of the arm's tone alone; the twin's arm
    tone) from the prescription's ``stored`` mode settings and the session request. A bad
    combination is refused naming the field."""
    settings = ModeSettings.from_dict(stored)
    if driver != "twin" and settings.mode not in DRIVE_MODES:
        raise InvalidInput("interaction.mode", settings.mode, f"{', '.join(DRIVE_MODES)} on the "
                           "CANopen drives (assist's gains are not yet identified on the drives "
                           "with the arm: run assist on the twin)")
    settings.check_resistance(limits, joint_names)
    model = patient_model or (ACTIVE if settings.interactive and driver == "twin"
                              else ACTIVE_TONE)
    if model == ACTIVE and driver != "twin":
        raise InvalidInput("patient_model", model, "relaxed, spastic or stiff with driver "
                           "canopen (a simulated patient lives in the twin only)")
    for name, value in (("patient_capacity", patient_capacity),
                        ("patient_overshoot_deg", patient_overshoot_deg)):
        if value is not None and model != ACTIVE:
            raise InvalidInput(name, value, "with patient_model active")
    patient = None
    if model == ACTIVE:
        patient = ActivePatient(capacity=1.0 if patient_capacity is None else patient_capacity,
                                overshoot_deg=patient_overshoot_deg or 0.0)
    if patient is None and not settings.interactive:
        return None, model
    run = InteractionRun(settings, patient, tuple(keyframe_ticks(plan, period_s)),
                         tuple(repetition_ticks(plan, period_s)))
    return run, ACTIVE_TONE if model == ACTIVE else model


def mode_of(run: InteractionRun | None) -> str:
    """The session's mode: passive without an interaction run."""
    return "passive" if run is None else run.mode
