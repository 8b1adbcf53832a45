"""The CapabilityStatement at ``/fhir/metadata``: exactly what this facade serves, and how to
get in (SMART backend services, or a console token with scope ``fhir``)."""

from __future__ import annotations

from app.fhir.service import PATIENT_COMPARTMENT, READABLE, SEARCHABLE

SOFTWARE_VERSION = "0.2.0"
RELEASE_DATE = "2026-12-01"          # of this facade's definition (a fixed date: deterministic)
_PARAM_TYPES = {"patient": "reference", "date": "date", "code": "token", "_lastUpdated": "date"}
_PARAM_DOCS = {"patient": "the patient's id (pid), as 12 or Patient/12; without it, every "
                          "patient's",
               "date": "eq|ne|gt|lt|ge|le|sa|eb + YYYY[-MM[-DD[Thh:mm[:ss][Z|+hh:mm]]]] on the "
                       "effective/performed period; repeat to AND",
               "code": "system|code, code or system| (comma = OR)",
               "_lastUpdated": "as date, on meta.lastUpdated"}
_SEARCH_DOC = ("Results are paged: _count (0..1000, default 100) with Bundle next/previous "
               "links; _summary=count answers the total only.")
_EXPORT = "http://hl7.org/fhir/uv/bulkdata/OperationDefinition/export"
_PATIENT_EXPORT = "http://hl7.org/fhir/uv/bulkdata/OperationDefinition/patient-export"
_OAUTH_URIS = "http://fhir-registry.smarthealthit.org/StructureDefinition/oauth-uris"


def capability_statement(base_url: str) -> dict:
    rest_resources = []
    for resource_type in READABLE:
        entry = {"type": resource_type, "interaction": [{"code": "read"}],
                 "documentation": "read answers an ETag; If-None-Match gets 304"}
        if resource_type in SEARCHABLE:
            entry["interaction"].append({"code": "search-type", "documentation": _SEARCH_DOC})
            entry["searchParam"] = [{"name": p, "type": _PARAM_TYPES[p],
                                     "documentation": _PARAM_DOCS[p]}
                                    for p in SEARCHABLE[resource_type]]
        if resource_type == "Patient":
            entry["operation"] = [
                {"name": "everything", "definition":
                 "http://hl7.org/fhir/OperationDefinition/Patient-everything"},
                {"name": "export", "definition": _PATIENT_EXPORT, "documentation":
                 "Bulk Data of " + ", ".join(PATIENT_COMPARTMENT) + "; _type, _since"}]
        rest_resources.append(entry)
    rest_resources.append({"type": "Binary", "interaction": [{"code": "read"}],
                           "documentation": "Binary/{session id}-report: a session report's PDF "
                           "(its DiagnosticReport's presentedForm.url; drawn on the first read "
                           "when not stored yet). application/pdf, or the Binary resource for "
                           "Accept: application/fhir+json. Needs read access to "
                           "DiagnosticReport."})
    return {"resourceType": "CapabilityStatement", "status": "active", "date": RELEASE_DATE,
            "publisher": "rehab console", "kind": "instance", "fhirVersion": "4.0.1",
            "format": ["application/fhir+json"],
            "instantiates": ["http://hl7.org/fhir/uv/bulkdata/CapabilityStatement/"
                             "bulk-data"],
            "software": {"name": "rehab console FHIR facade", "version": SOFTWARE_VERSION},
            "implementation": {"description": "Read-only FHIR R4 facade of the rehab console",
                               "url": base_url},
            "rest": [{"mode": "server", "resource": rest_resources,
                      "operation": [{"name": "export", "definition": _EXPORT,
                                     "documentation": "Bulk Data of every type; _type, "
                                                      "_since"}],
                      "security": {
                          "extension": [{"url": _OAUTH_URIS, "extension": [
                              {"url": "token", "valueUri": f"{base_url}/token"}]}],
                          "service": [{"coding": [{
                              "system": "http://terminology.hl7.org/CodeSystem/"
                                        "restful-security-service",
                              "code": "SMART-on-FHIR"}]}],
                          "description": (
                              "SMART Backend Services (client_credentials, private_key_jwt "
                              "RS384/ES384; see .well-known/smart-configuration) with "
                              "system/<Type>.rs scopes; or Authorization: Bearer TOKEN with "
                              "the console token scope 'fhir' (or a logged-in user), which "
                              "stands for system/*.rs: system/Patient.rs, "
                              "system/Practitioner.rs, system/Device.rs, "
                              "system/ServiceRequest.rs, system/Procedure.rs, "
                              "system/Observation.rs and system/DiagnosticReport.rs together.")}}]}
