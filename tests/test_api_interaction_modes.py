"""The interaction mode per prescription through the server: stored with the prescription,
validated (422 naming ``interaction.<field>``), shown on read. (Sessions run in the mode:
tests/test_api_interaction_sessions.py.)"""

import uuid

import pytest

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}}}


def _patient(api):
    client = api["clinician"]
    pid = client.post("/api/v1/patients", json={"mrn": f"IM-{uuid.uuid4().hex[:10]}",
                                                "name": "Im", "side": "right"}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    return pid


def _prescribe(api, pid, **body):
    return api["clinician"].post(f"/api/v1/patients/{pid}/prescriptions",
                                 json={"robot": "exo6", "exercise": "elbow_lift", **body})


def test_a_prescription_stores_its_interaction_mode_and_parameters(api):
    pid = _patient(api)
    reply = _prescribe(api, pid, interaction={"mode": "assist", "assist_max": 0.6,
                                              "assist_initial": 0.5})
    assert reply.status_code == 201, reply.text
    mode = reply.json()["interaction"]
    assert (mode["mode"], mode["assist_max"], mode["assist_initial"]) == ("assist", 0.6, 0.5)
    assert mode["forgetting_factor"] == 0.8                   # a default, filled in
    read = api["read_token"].get(f"/api/v1/prescriptions/{reply.json()['id']}").json()
    assert read["interaction"] == mode
    listed = api["read_token"].get(f"/api/v1/patients/{pid}/prescriptions").json()
    assert listed["prescriptions"][0]["interaction"]["mode"] == "assist"


def test_a_prescription_without_a_mode_is_passive(api):
    reply = _prescribe(api, _patient(api))
    assert reply.status_code == 201 and reply.json()["interaction"]["mode"] == "passive"


@pytest.mark.parametrize("interaction, field", [
    ({"mode": "dance"}, "mode"),
    ({"mode": "assist", "assist_max": 0.4, "assist_initial": 0.9}, "interaction.assist_initial"),
    ({"mode": "resist", "power_max_w": 0}, "interaction.power_max_w"),
    ({"mode": "assist", "stiffness": 3}, "stiffness"),
])
def test_bad_interaction_settings_are_422_naming_the_field(api, interaction, field):
    reply = _prescribe(api, _patient(api), interaction=interaction)
    assert reply.status_code == 422 and field in reply.text, reply.text
