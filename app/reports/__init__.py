"""Session reports (PDF: fpdf2 + matplotlib) and exports, from stored data alone.

:func:`session_report` gives a session's PDF (stored once made, keyed by a fingerprint of its
inputs); :func:`outcomes` its metrics (stored per metrics version); :mod:`app.reports.exports`
the CSV and JSON exports. The server draws PDFs only in its report workers
(:mod:`app.reports.renderer`, :mod:`app.reports.render_worker`).
"""

from app.reports.record import SessionRecord, load_record, outcomes, outcomes_for
from app.reports.service import make_report, reports_for, session_report

__all__ = ["SessionRecord", "load_record", "make_report", "outcomes", "outcomes_for",
           "reports_for", "session_report"]
