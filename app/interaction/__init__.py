"""Interactive therapy: the modes (passive, transparent, assist, resist), their schedule of
interaction commands, the work figures and the set-up of an interactive run."""

from app.interaction.modes import MODES, ModeSettings
from app.interaction.schedule import InteractionSchedule
from app.interaction.work import work_summary

__all__ = ["MODES", "InteractionSchedule", "ModeSettings", "work_summary"]
