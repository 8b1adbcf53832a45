"""The patient's optional sex: stored and served by the REST API, refused outside the four FHIR
gender codes (naming the field), cleared with null, and FHIR Patient.gender."""

import uuid


def test_sex_is_stored_refused_when_unknown_and_is_the_fhir_gender(api):
    clinician, ehr = api["clinician"], api["fhir_token"]
    body = {"mrn": f"SEX-{uuid.uuid4().hex[:8]}", "name": "Sex Patient", "side": "right"}
    wrong = clinician.post("/api/v1/patients", json={**body, "sex": "f"})
    assert wrong.status_code == 422 and wrong.json()["field"] == "sex"
    assert "female" in wrong.json()["allowed"]
    made = clinician.post("/api/v1/patients", json={**body, "sex": "female"})
    assert made.status_code == 201 and made.json()["sex"] == "female"
    pid = made.json()["id"]
    assert ehr.get(f"/fhir/Patient/{pid}").json()["gender"] == "female"
    cleared = clinician.patch(f"/api/v1/patients/{pid}", json={"sex": None})
    assert cleared.status_code == 200 and cleared.json()["sex"] is None
    assert "gender" not in ehr.get(f"/fhir/Patient/{pid}").json()
