"""The patient's sex in the dashboard, in Debian's Chromium against a real console: chosen in the
new-patient form, shown in the details, stored by the API and FHIR Patient.gender; changed and
cleared ("Not recorded") in the edit form."""

import uuid
from contextlib import closing

import pytest
from playwright.sync_api import expect

from tests.api_server import client_for, seeded_server
from tests.dashboard_browser import browser_context, page, sign_in  # noqa: F401


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    """A console without the controller: the patient pages do not move anything."""
    live = seeded_server(tmp_path_factory.mktemp("dashboard-sex"))
    yield live
    live.stop()


def _shown_sex(page):
    """The Sex row of the patient's details."""
    return page.locator("section[aria-labelledby=details-title] dt:text-is('Sex') + dd")


def _stored(console, mrn: str) -> tuple[dict, dict]:
    """(the API's patient record, its FHIR Patient)."""
    with closing(client_for(console, "viewer")) as viewer:
        [patient] = [p for p in viewer.get("/api/v1/patients", params={"q": mrn}).json()[
            "patients"] if p["mrn"] == mrn]
    with closing(client_for(console, "fhir_token")) as ehr:
        return patient, ehr.get(f"/fhir/Patient/{patient['id']}").json()


def test_the_sex_is_chosen_shown_stored_as_gender_and_cleared(console, page):
    sign_in(page, console.url, "clinician")
    mrn = f"SEX-{uuid.uuid4().hex[:8]}"
    page.get_by_text("Register a new patient").click()
    sex = page.get_by_label("Sex")
    assert sex.input_value() == ""                              # not recorded by default
    assert sex.locator("option").all_inner_texts() == ["Not recorded", "Female", "Male",
                                                       "Other", "Unknown"]
    page.get_by_label("Medical record number").fill(mrn)
    page.get_by_label("Name", exact=True).fill("Sam Sex")
    sex.select_option("female")
    page.get_by_role("button", name="Register patient").click()
    page.get_by_role("heading", name="Sam Sex").wait_for()
    expect(_shown_sex(page)).to_have_text("female")
    patient, fhir = _stored(console, mrn)
    assert patient["sex"] == "female" and fhir["gender"] == "female"

    page.get_by_text("Edit the record").click()
    edit = page.locator("section[aria-labelledby=edit-title]")
    assert edit.get_by_label("Sex").input_value() == "female"
    edit.get_by_label("Sex").select_option("other")
    edit.get_by_role("button", name="Save changes").click()
    expect(_shown_sex(page)).to_have_text("other")
    patient, fhir = _stored(console, mrn)
    assert patient["sex"] == "other" and fhir["gender"] == "other"

    edit.get_by_label("Sex").select_option("")
    edit.get_by_role("button", name="Save changes").click()
    expect(_shown_sex(page)).to_have_text("—")
    patient, fhir = _stored(console, mrn)
    assert patient["sex"] is None and "gender" not in fhir
