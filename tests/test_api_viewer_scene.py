"""``GET /api/v1/viewer/scene`` is a plain route: without the 3D view it answers 503 saying so
(the dashboard shows "not running"), an unknown prescription or session is still 404 and a bad
mode 422; readers only."""

import uuid

from app.api.routers.viewer import VIEWER_OFF


def _prescription(api) -> int:
    client = api["clinician"]
    pid = client.post("/api/v1/patients", json={"mrn": f"VW-{uuid.uuid4().hex[:10]}",
                                                "name": "Viewer", "side": "right"}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json={"robot": "exo6", "joints": {}}
                      ).status_code == 200
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions",
                        json={"robot": "exo6", "exercise": "elbow_lift"})
    assert reply.status_code == 201, reply.text
    return reply.json()["id"]


def test_without_the_3d_view_the_scene_is_503_and_says_the_view_is_off(api):
    rx = _prescription(api)
    reply = api["viewer"].get("/api/v1/viewer/scene", params={"mode": "preview", "id": rx})
    assert reply.status_code == 503 and reply.json()["detail"] == VIEWER_OFF


def test_an_unknown_prescription_or_session_is_404_before_the_view_is_asked(api):
    for mode in ("preview", "live"):
        reply = api["viewer"].get("/api/v1/viewer/scene", params={"mode": mode, "id": 999_999})
        assert reply.status_code == 404, (mode, reply.text)


def test_a_bad_mode_is_422_naming_it_and_anonymous_is_401(api):
    reply = api["viewer"].get("/api/v1/viewer/scene", params={"mode": "vr", "id": 1})
    assert reply.status_code == 422 and "mode" in reply.text
    assert api["anonymous"].get("/api/v1/viewer/scene",
                                params={"mode": "preview", "id": 1}).status_code == 401
