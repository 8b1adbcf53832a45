"""SMART v2 system scopes: what a backend-services client may read and search.

A scope is ``system/<Type|*>.<permissions>`` with permissions a subset of ``cruds`` written in
that order; this facade is read-only, so only ``r`` (read) and ``s`` (search) can be granted.
SMART v1 ``system/<Type>.read`` is taken as ``.rs``. ``patient/`` and ``user/`` scopes belong
to launches with a user or a patient in context, which backend services do not have.

A console bearer token with scope ``fhir`` (and any signed-in user) reads like ``system/*.rs``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from app.exceptions import InvalidInput

READ, SEARCH = "r", "s"
_SCOPE = re.compile(r"^system/(?P<type>\*|[A-Z][A-Za-z]{1,63})\.(?P<perm>[cruds]{1,5}|read)$")
INTERACTION_NAMES = {READ: "read", SEARCH: "search"}


@dataclass(frozen=True)
class Grant:
    """The (resource type, permission) pairs a caller holds; ``*`` stands for every type."""

    pairs: frozenset[tuple[str, str]]

    def allows(self, resource_type: str, permission: str) -> bool:
        return (resource_type, permission) in self.pairs or ("*", permission) in self.pairs

    def covers(self, other: Grant) -> bool:
        return all(self.allows(t, p) if t != "*" else ("*", p) in self.pairs
                   for t, p in other.pairs)

    def readable(self, resource_types) -> list[str]:
        return [t for t in resource_types if self.allows(t, READ)]


FULL = Grant(frozenset({("*", READ), ("*", SEARCH)}))
NONE = Grant(frozenset())


def parse_scope(scope: str, *, resource_types, field: str = "scope") -> Grant:
    """One scope -> its grant; InvalidInput naming the scope and what is allowed."""
    match = _SCOPE.match(scope)
    allowed = ("system/<Type>.rs (or .r, .s; v1 .read), Type one of " +
               ", ".join(resource_types) + " or *")
    if not match:
        raise InvalidInput(field, scope, allowed)
    resource_type, perm = match["type"], match["perm"]
    if resource_type != "*" and resource_type not in resource_types:
        raise InvalidInput(field, scope, allowed)
    if perm == "read":
        perm = "rs"
    if "".join(sorted(perm, key="cruds".index)) != perm or len(set(perm)) != len(perm):
        raise InvalidInput(field, scope, "permissions in the order c, r, u, d, s, each once")
    if set(perm) - {READ, SEARCH}:
        raise InvalidInput(field, scope, "read-only permissions (r, s): this facade creates, "
                                         "updates and deletes nothing")
    return Grant(frozenset((resource_type, p) for p in perm))


def parse_scopes(scopes, *, resource_types, field: str = "scope") -> Grant:
    pairs: set[tuple[str, str]] = set()
    for scope in scopes:
        pairs |= parse_scope(scope, resource_types=resource_types, field=field).pairs
    return Grant(frozenset(pairs))


def needed_scope(resource_type: str, permission: str) -> str:
    return f"system/{resource_type}.{permission}"
