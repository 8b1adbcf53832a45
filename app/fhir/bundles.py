"""Bundles: searchset (searches and ``$everything``) and transaction (a push to another server).

A transaction makes each resource a conditional update on its business identifier
(``PUT Patient?identifier=urn:rehab-console:mrn|MRN``), so pushing a session again updates the
receiving server's copies instead of duplicating them; entries are named by deterministic
``urn:uuid`` full URLs and references between them point at those, which the receiver rewrites
to its own ids.
"""

from __future__ import annotations

import copy
import uuid

from app.fhir.codes import LOCAL

_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, LOCAL)


def searchset(base_url: str, resources: list[dict], self_url: str, *,
              total: int | None = None, links: dict[str, str] | None = None) -> dict:
    """A searchset of ``resources`` (one page of ``total`` matches when given); ``links`` adds
    relations such as ``next`` and ``previous`` to ``self``."""
    bundle = {"resourceType": "Bundle", "type": "searchset",
              "total": len(resources) if total is None else total,
              "link": [{"relation": "self", "url": self_url},
                       *({"relation": k, "url": v} for k, v in (links or {}).items())]}
    if resources:
        bundle["entry"] = [{"fullUrl": f"{base_url}/{r['resourceType']}/{r['id']}",
                            "resource": r, "search": {"mode": "match"}} for r in resources]
    return bundle


def entry_urn(resource: dict) -> str:
    return f"urn:uuid:{uuid.uuid5(_NAMESPACE, resource['resourceType'] + '/' + resource['id'])}"


def _rewrite(value, urns: dict[str, str]):
    if isinstance(value, dict):
        return {k: (urns.get(v, v) if k == "reference" else _rewrite(v, urns))
                for k, v in value.items()}
    if isinstance(value, list):
        return [_rewrite(v, urns) for v in value]
    return value


def transaction(resources: list[dict]) -> dict:
    """A transaction Bundle of ``resources`` (each with an identifier), references rewritten."""
    urns = {f"{r['resourceType']}/{r['id']}": entry_urn(r) for r in resources}
    entries = []
    for resource in resources:
        body = _rewrite(copy.deepcopy(resource), urns)
        body.pop("id", None)
        identifier = resource["identifier"][0]
        entries.append({"fullUrl": urns[f"{resource['resourceType']}/{resource['id']}"],
                        "resource": body,
                        "request": {"method": "PUT", "url": f"{resource['resourceType']}?"
                                    f"identifier={identifier['system']}|{identifier['value']}"}})
    return {"resourceType": "Bundle", "type": "transaction", "entry": entries}
