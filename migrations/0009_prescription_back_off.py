"""0009: a prescription's spasm back-off.

``prescriptions.back_off`` holds ``{"distance_deg": D, "speed_fraction": F}`` as JSON text
(``app.control.braking.BackOff``: after a resistance stop has come to rest, move D degrees back
at F times the velocity cap), or NULL: no back-off, which is what every prescription saved
before this migration meant (the default stays off). Plain SQL (a TEXT column), portable to
PostgreSQL; the JSON is validated by ``BackOff`` before it is stored.
"""


def migrate(db) -> None:
    db.execute("ALTER TABLE prescriptions ADD COLUMN back_off TEXT")
