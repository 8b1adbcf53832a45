"""FHIR search parameters: patient references, date prefixes on periods, and code tokens.

``date`` follows FHIR R4 search on a period with half-open search ranges: a value stands for
the whole interval of its precision (``2026-03`` is the month; a dateTime without an offset is
UTC) and the prefixes eq, ne, gt, lt, ge, le, sa, eb compare that interval with the target's
period. Several ``date`` parameters must all hold; ``code`` takes ``system|code``, ``code`` or
``system|`` tokens, a comma separating alternatives. Bad values raise :class:`FhirError` (400).
"""

from __future__ import annotations

import datetime
import re

from app.fhir.outcome import FhirError

PREFIXES = ("eq", "ne", "gt", "lt", "ge", "le", "sa", "eb")
_DATE = re.compile(r"^(?P<y>\d{4})(?:-(?P<m>\d{2})(?:-(?P<d>\d{2})(?:T(?P<time>\d{2}:\d{2}"
                   r"(?::\d{2}(?:\.\d+)?)?)(?P<tz>Z|[+-]\d{2}:\d{2})?)?)?)?$")
UTC = datetime.UTC


def patient_id(value: str, *, name: str = "patient") -> int:
    """``12`` or ``Patient/12`` -> 12."""
    text = value[len("Patient/"):] if value.startswith("Patient/") else value
    if not text.isdigit() or len(text) > 18:
        raise FhirError(400, f"{name}: got {value!r}; allowed: a patient id such as 12 or "
                             "Patient/12", expression=name)
    return int(text)


def _interval(text: str, raw: str, name: str = "date"
              ) -> tuple[datetime.datetime, datetime.datetime]:
    match = _DATE.match(text)
    if not match:
        raise FhirError(400, f"{name}: got {raw!r}; allowed: [prefix]YYYY[-MM[-DD[Thh:mm[:ss]"
                             f"[Z|+hh:mm]]]] with prefix one of {', '.join(PREFIXES)}",
                        expression=name)
    try:
        y, m, d = int(match["y"]), int(match["m"] or 1), int(match["d"] or 1)
        if match["time"]:
            tz = UTC if match["tz"] in (None, "Z") else datetime.datetime.strptime(
                match["tz"], "%z").tzinfo
            start = datetime.datetime.fromisoformat(f"{y:04d}-{m:02d}-{d:02d}T{match['time']}"
                                                    ).replace(tzinfo=tz)
            step = {5: datetime.timedelta(minutes=1), 8: datetime.timedelta(seconds=1)}.get(
                len(match["time"]), datetime.timedelta(microseconds=1))
            return start, start + step
        start = datetime.datetime(y, m, d, tzinfo=UTC)
    except ValueError:
        raise FhirError(400, f"{name}: got {raw!r}; allowed: a real calendar date",
                        expression=name) from None
    if match["d"]:
        return start, start + datetime.timedelta(days=1)
    if match["m"]:
        return start, datetime.datetime(y + (m == 12), m % 12 + 1, 1, tzinfo=UTC)
    return start, datetime.datetime(y + 1, 1, 1, tzinfo=UTC)


def date_filters(values: list[str], *, name: str = "date"
                 ) -> list[tuple[str, datetime.datetime, datetime.datetime]]:
    filters = []
    for raw in values:
        prefix, text = (raw[:2], raw[2:]) if raw[:2] in PREFIXES else ("eq", raw)
        if raw[:2] == "ap":
            raise FhirError(400, f"{name}: the prefix ap is not supported; allowed: "
                                 + ", ".join(PREFIXES), code="not-supported", expression=name)
        filters.append((prefix, *_interval(text, raw, name)))
    return filters


def last_updated_matches(resource: dict, filters) -> bool:
    """``_lastUpdated`` on ``meta.lastUpdated`` (an instant: a period of zero length)."""
    stamp = resource.get("meta", {}).get("lastUpdated")
    return stamp is not None and date_matches(stamp, stamp, filters)


def instant_parameter(raw: str, *, name: str) -> str:
    """A FHIR instant (seconds and an offset required), as ISO text with ``+00:00`` for Z."""
    match = _DATE.match(raw)
    if not match or not match["tz"] or not match["time"] or len(match["time"]) < 8:
        raise FhirError(400, f"{name}: got {raw!r}; allowed: a FHIR instant "
                             "YYYY-MM-DDThh:mm:ss[.sss](Z|+hh:mm)", expression=name)
    text = raw[:-1] + "+00:00" if raw.endswith("Z") else raw
    try:
        datetime.datetime.fromisoformat(text)
    except ValueError:
        raise FhirError(400, f"{name}: got {raw!r}; allowed: a real date and time",
                        expression=name) from None
    return text


def instant(text: str) -> datetime.datetime:
    value = datetime.datetime.fromisoformat(text)
    return value if value.tzinfo else value.replace(tzinfo=UTC)


def date_matches(start: str, end: str, filters) -> bool:
    """Whether the period [start, end] (stored ISO timestamps) satisfies every filter."""
    t0, t1 = instant(start), instant(end)
    for prefix, lo, hi in filters:
        inside = lo <= t0 and t1 < hi
        ok = {"eq": inside, "ne": not inside, "gt": t1 >= hi, "lt": t0 < lo,
              "ge": t1 >= hi or inside, "le": t0 < lo or inside, "sa": t0 >= hi,
              "eb": t1 < lo}[prefix]
        if not ok:
            return False
    return True


def code_filters(values: list[str]) -> list[list[tuple[str | None, str | None]]]:
    groups = []
    for raw in values:
        tokens = []
        for token in raw.split(","):
            system, bar, code = token.rpartition("|")
            if not token or (bar and not system and not code):
                raise FhirError(400, f"code: got {raw!r}; allowed: system|code, code or "
                                     "system| (comma for alternatives)", expression="code")
            tokens.append((system if bar else None, code or None))
        groups.append(tokens)
    return groups


def code_matches(concept: dict, groups) -> bool:
    codings = concept.get("coding", [])

    def hit(system, code):
        return any((system is None or c.get("system") == system) and
                   (code is None or c.get("code") == code) for c in codings)

    return all(any(hit(system, code) for system, code in group) for group in groups)
