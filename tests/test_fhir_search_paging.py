"""Searches as FHIR clients use them, through fhirpy against the real server: fetch_all() pages
through every Observation of the population (over 500) with _count=50 following the Bundle's
next links; _summary=count, _lastUpdated, and ETag / If-None-Match on reads."""

import asyncio
from contextlib import closing

import pytest
from fhirpy import AsyncFHIRClient, SyncFHIRClient

from tests.api_server import client_for


@pytest.fixture(scope="module")
def fhir(population) -> SyncFHIRClient:
    token = population.server.tokens["fhir_token"]
    return SyncFHIRClient(population.server.url + "/fhir", authorization=f"Bearer {token}")


@pytest.fixture(scope="module")
def total(population) -> int:
    with closing(client_for(population.server, "fhir_token")) as ehr:
        reply = ehr.get("/fhir/Observation", params={"_summary": "count"})
    assert reply.status_code == 200 and "entry" not in reply.json()
    return reply.json()["total"]


def test_fetch_all_pages_through_every_observation_fifty_at_a_time(fhir, total, population):
    pages = []
    original = fhir._fetch_resource

    def counting(*args, **kwargs):
        pages.append(kwargs.get("params") or args[1:])
        return original(*args, **kwargs)

    fhir._fetch_resource = counting
    observations = fhir.resources("Observation").limit(50).fetch_all()
    assert total >= 500 and len(observations) == total
    assert len({o.id for o in observations}) == total                 # no page repeated
    assert len(pages) == -(-total // 50)
    patients = {o["subject"]["reference"] for o in observations}
    assert patients == {f"Patient/{pid}" for pid in population.patients[1:]} | {
        f"Patient/{population.patients[0]}"}


def test_an_async_client_searches_by_patient_code_and_last_updated(population):
    token = population.server.tokens["fhir_token"]
    pid = population.patients[3]

    async def run():
        client = AsyncFHIRClient(population.server.url + "/fhir",
                                 authorization=f"Bearer {token}")
        rom = await client.resources("Observation").search(
            patient=pid, code="http://snomed.info/sct|364564000").fetch_all()
        recent = await client.resources("Procedure").search(
            patient=pid, _lastUpdated="ge2000-01-01").fetch_all()
        none = await client.resources("Procedure").search(
            patient=pid, _lastUpdated="lt2000-01-01").fetch_all()
        return rom, recent, none

    rom, recent, none = asyncio.run(run())
    assert len(rom) == 3 and len(recent) == 3 and none == []


def test_reads_have_an_etag_that_if_none_match_answers_with_304(population):
    pid = population.patients[1]
    with closing(client_for(population.server, "fhir_token")) as ehr:
        first = ehr.get(f"/fhir/Patient/{pid}")
        tag = first.headers["etag"]
        assert first.status_code == 200 and tag.startswith('W/"')
        assert ehr.get(f"/fhir/Patient/{pid}", headers={"If-None-Match": tag}).status_code \
            == 304
        with closing(client_for(population.server, "clinician")) as clinician:
            assert clinician.patch(f"/api/v1/patients/{pid}",
                                   json={"mass_kg": 71}).status_code == 200
        changed = ehr.get(f"/fhir/Patient/{pid}", headers={"If-None-Match": tag})
        assert changed.status_code == 200 and changed.headers["etag"] != tag
