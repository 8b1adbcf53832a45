"""What the controller process tells the server: typed messages, never positional tuples.

Every message has ``kind`` and ``session_id`` (None where it concerns no session).
:class:`SamplesMessage` carries a :class:`SampleBlock`; :class:`Report` the rest: ``status``
(running, ``started_at`` epoch s), ``dry_run`` (the rehearsal's summary), ``event`` (a safety
event ``{t_s, kind, joint, value, limit_value, message}``), ``done`` (the run's summary with
``status`` and ``stop_reason``), ``references`` (what a CANopen driver referenced or found
lost, per axis: ``robot`` and ``axes``), ``resumed`` / ``resume_refused`` / ``move_refused``
(answers), ``ready`` and ``closed`` (the process is up / the server is shutting down).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from app.motion.samples import SampleBlock

REPORT_KINDS = ("status", "dry_run", "event", "done", "references", "resumed", "resume_refused",
                "move_refused", "ready", "closed")


@dataclass(frozen=True)
class SamplesMessage:
    """Recorded samples of a running session, in k order."""

    session_id: int
    block: SampleBlock
    kind: str = field(default="samples", init=False)

    @property
    def payload(self) -> SampleBlock:
        return self.block


@dataclass(frozen=True)
class Report:
    """Anything else the controller reports (``kind`` one of :data:`REPORT_KINDS`)."""

    kind: str
    session_id: int | None
    payload: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in REPORT_KINDS:
            raise ValueError(f"message kind {self.kind!r}: one of {', '.join(REPORT_KINDS)}")
