"""0007: a prescription's interaction mode and its parameters.

``prescriptions.interaction`` holds the mode's settings as JSON text
(``app.interaction.ModeSettings.to_dict()``: ``mode`` one of passive, transparent, assist, resist,
and its parameters), or NULL: passive, which is what every prescription saved before this
migration meant. Plain SQL (a TEXT column), portable to PostgreSQL; the JSON is validated by
``ModeSettings`` before it is stored.
"""


def migrate(db) -> None:
    db.execute("ALTER TABLE prescriptions ADD COLUMN interaction TEXT")
