"""Interactive therapy: the modes (passive, transparent, assist, resist), their schedule of
interaction commands, the set-up of an interactive run, ROM assessment and teaching (the work
figures are :mod:`app.metrics.work`)."""

from app.interaction.modes import ModeSettings
from app.interaction.schedule import InteractionSchedule
from app.motion.samples import MODES

__all__ = ["MODES", "InteractionSchedule", "ModeSettings"]
