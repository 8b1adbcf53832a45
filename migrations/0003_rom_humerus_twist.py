"""0003: the humerus twist range in a ROM version.

``rom_profiles.humerus_twist`` holds the range the clinician set for the humerus twist
(``{"min_deg", "max_deg"}``, internal positive; app/kinematics/twist.py), or NULL where none was
set: the model's anatomical default (AAOS: external 90°, internal 70°) applies, which is what
every version saved before this migration meant. Versions stay append-only (the triggers of 0001
are untouched; adding a column updates no row).
"""


def migrate(db) -> None:
    db.execute("ALTER TABLE rom_profiles ADD COLUMN humerus_twist TEXT "
               "CHECK (humerus_twist IS NULL OR json_valid(humerus_twist))")
