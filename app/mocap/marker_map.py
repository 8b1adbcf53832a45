"""Which marker plays which anatomical role: the map a clinician gives, checked, and suggested.

Roles follow the ISB recommendation (Wu et al. 2005): the thorax by the incisura jugularis
(``sternum``), the processus xiphoideus (``xiphoid``), the spinous processes of C7 and T8; the
``acromion``; the lateral and medial humeral epicondyles; the radial and ulnar styloids; and,
optionally, a ``hand`` marker (the third metacarpal head) for the wrist angles.
"""

from __future__ import annotations

import re

from app.exceptions import InvalidInput

REQUIRED_ROLES = ("sternum", "xiphoid", "c7", "t8", "acromion", "elbow_lateral",
                  "elbow_medial", "wrist_radial", "wrist_ulnar")
OPTIONAL_ROLES = ("hand",)
ROLES = REQUIRED_ROLES + OPTIONAL_ROLES

# Common label sets, compared without a subject prefix, case and punctuation: the ISB names,
# Plug-in Gait's upper body (CLAV, STRN, C7, T10, RSHO, RELB, RWRA, RWRB, RFIN), Visual3D/
# OpenSim-style names (IJ, PX, EL, EM, RS, US) and the abbreviations seen in shoulder studies
# (STER, XIPH, ACRO, EPICl, EPICm, STYLr, STYLu, MCP3).
_SYNONYMS = {
    "sternum": ("ij", "ster", "sternum", "incisura", "clav", "jn", "sjn"),
    "xiphoid": ("px", "xiph", "xiphoid", "strn", "sxs"),
    "c7": ("c7",),
    "t8": ("t8", "t10"),
    "acromion": ("ac", "acro", "acromion", "sho", "ai"),
    "elbow_lateral": ("el", "epicl", "le", "elb", "elbl", "lhe", "lateralepicondyle", "elbowlat"),
    "elbow_medial": ("em", "epicm", "me", "elbm", "mhe", "medialepicondyle", "elbowmed"),
    "wrist_radial": ("rs", "stylr", "wra", "wrr", "rsp", "radialstyloid", "wristrad"),
    "wrist_ulnar": ("us", "stylu", "wrb", "wru", "usp", "ulnarstyloid", "wristuln"),
    "hand": ("mcp3", "hand", "fin", "mc3", "hm3", "m3"),
}


def parse_marker_map(pairs: list[str] | dict[str, str]) -> dict[str, str]:
    """``ROLE=LABEL`` strings (or a dict) -> {role: label}; every required role once."""
    if isinstance(pairs, dict):
        items = list(pairs.items())
    else:
        items = []
        for pair in pairs:
            role, sep, label = str(pair).partition("=")
            if not sep or not role.strip() or not label.strip():
                raise InvalidInput("marker", pair, "ROLE=LABEL, e.g. sternum=Subject:IJ")
            items.append((role.strip(), label.strip()))
    out: dict[str, str] = {}
    for role, label in items:
        if role not in ROLES:
            raise InvalidInput("marker", role, "a role among " + ", ".join(ROLES))
        if role in out:
            raise InvalidInput(f"marker.{role}", label, f"one label per role ({role} is "
                               f"already {out[role]!r})")
        if not isinstance(label, str) or not label:
            raise InvalidInput(f"marker.{role}", label, "a marker label as in the file")
        out[role] = label
    missing = [r for r in REQUIRED_ROLES if r not in out]
    if missing:
        raise InvalidInput("marker", ", ".join(missing), "every role of " + ", ".join(
            REQUIRED_ROLES) + " mapped to a label (hand optional)")
    return out


def check_labels(marker_map: dict[str, str], labels: tuple[str, ...]) -> None:
    """Refuse, naming it, a mapped label the recording does not hold."""
    for role, label in marker_map.items():
        if label not in labels:
            near = [x for x in labels if _key(x) == _key(label)]
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise InvalidInput(f"marker.{role}", label, "a label of the file" + hint + ": "
                               + ", ".join(labels))


def suggest_marker_map(labels: tuple[str, ...] | list[str], *, side: str = "right"
                       ) -> dict[str, str]:
    """A map guessed from common label sets: {role: label} for the roles recognised."""
    side_letter = side[0].lower()
    out: dict[str, str] = {}
    for role, names in _SYNONYMS.items():
        for label in labels:
            key = _key(label)
            candidates = {key}
            if key[:1] in "lr" and len(key) > 1:
                if key[0] != side_letter:
                    continue                   # a marker on the other arm
                candidates.add(key[1:])
            if key[-1:] in "lr" and len(key) > 2 and key[:-1] in names:
                candidates.add(key[:-1]) if key[-1] == side_letter else None
            if candidates & set(names) and role not in out:
                out[role] = label
    return out


def _key(label: str) -> str:
    """Without a subject prefix (``Subject:``), case and punctuation."""
    return re.sub(r"[^a-z0-9]", "", label.rsplit(":", 1)[-1].lower())
