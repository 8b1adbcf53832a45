"""A clinician composes an exercise from postures in a real browser against a real console: the
per-joint sliders are bounded by the patient's range, postures are added as keyframes, reordered,
re-timed and given a rest, the composition is previewed as planned and saved, and it is offered
for prescription beside the templates with exactly the keyframes composed. The 3D view beside
the sliders follows them: the viewer's own posture view (read server-side) draws the pose a
slider sets, and a burst of slider moves sends one request at a time and ends on the last."""

import time

import numpy as np
import pytest

from app.kinematics import load_robot
from tests.dashboard_browser import (browser_context, console, page,  # noqa: F401
                                     patient_to_prescribe, record, screenshot, sign_in)


def _slider(page, label):
    return page.get_by_role("slider", name=f"{label} (°)")


def _set(page, label, value):
    _slider(page, label).evaluate(
        "(el, v) => { el.value = v; el.dispatchEvent(new Event('input', {bubbles: true})); }",
        str(value))


def test_a_composed_exercise_is_built_from_postures_previewed_saved_and_offered(console, page):
    sign_in(page, console.url, "clinician")
    patient_to_prescribe(page, "Pat Posture", elbow_deg=(10, 100))
    page.get_by_role("heading", name="Compose from postures").wait_for()

    elbow = _slider(page, "Elbow flexion")
    assert (elbow.get_attribute("min"), elbow.get_attribute("max")) == ("10", "100")   # the ROM
    elbow.focus()
    page.keyboard.press("End")                      # as far as the slider goes: the ROM's top
    assert elbow.input_value() == "100"
    page.keyboard.press("Home")
    assert elbow.input_value() == "10"
    _the_3d_view_follows_the_sliders(console, page)

    move, rest = page.get_by_label("Move time to this posture (s)"), page.get_by_label(
        "Rest at this posture (s)")
    add = page.get_by_role("button", name="Add this posture as a keyframe")
    _set(page, "Elbow flexion", 20)
    move.fill("3")
    add.click()
    _set(page, "Elbow flexion", 80)
    _set(page, "Shoulder flexion", 30)
    move.fill("4")
    rest.fill("1")
    add.click()
    _set(page, "Elbow flexion", 50)
    _set(page, "Shoulder flexion", 0)
    rest.fill("0")
    add.click()
    items = page.locator("#compose-keyframes > li")
    assert items.count() == 3
    page.get_by_role("button", name="Move keyframe 3 up").click()          # reordered
    assert "Elbow flexion 50°" in items.nth(1).inner_text()
    page.get_by_label("Keyframe 1: move time (s)").fill("2.5")            # re-timed
    page.get_by_label("Keyframe 2: rest (s)").fill("0.5")
    page.get_by_role("button", name="Preview the composed exercise").click()
    page.get_by_text("Preview: not saved.").wait_for()
    chart = page.locator("#compose-chart")
    assert chart.locator("canvas").count() >= 1
    assert int(chart.get_attribute("data-series")) >= 2                  # elbow and shoulder
    # moves 4 + 4 and the closing 2.5, rests 0.5 + 1 (the caps may only stretch it)
    assert float(chart.get_attribute("data-duration-s")) >= 12 - 1e-6
    screenshot(page, "13-compose-preview")

    page.get_by_label("Name of the composed exercise").fill("posture reach")
    page.get_by_role("button", name="Save the composed exercise").click()
    page.get_by_text("Saved as custom-").wait_for()
    chosen = page.get_by_label("Exercise", exact=True).input_value()
    assert chosen.startswith("custom-")
    pid = page.url.split("/patients/")[1].split("/")[0]
    stored = page.request.get(console.url + f"/api/v1/patients/{pid}/exercises").json()
    exercise = stored["exercises"][0]
    assert exercise["exercise"] == chosen and exercise["source"]["kind"] == "composed"
    assert exercise["name"] == "posture reach"
    assert [(k["posture_deg"]["elbow_flexion"], k["posture_deg"]["shoulder_flexion"],
             k["move_s"], k["dwell_s"]) for k in exercise["keyframes"]] == [
        (20, 0, 2.5, 0), (50, 0, 4, 0.5), (80, 30, 4, 1)]
    page.get_by_role("button", name="Plan and save the prescription").click()
    page.get_by_role("heading", name="Planned joint angles").wait_for()


def _drawn_deg(viewer, scene_id) -> dict[str, float] | None:
    """The anatomical angles the posture view drew last (None before it drew)."""
    shown = [q for q in viewer.shown_q("posture", scene_id) if q is not None]
    if not shown:
        return None
    robot = load_robot(viewer.posture_target(scene_id).robot_id)
    return dict(zip(robot.joint_names, np.degrees(robot.anatomical_from_q(shown[0]))))


def _wait_drawn(viewer, scene_id, joint, value, timeout_s=10.0) -> float:
    start = time.perf_counter()
    while time.perf_counter() - start < timeout_s:
        drawn = _drawn_deg(viewer, scene_id)
        if drawn is not None and abs(drawn[joint] - value) < 1e-6:
            return time.perf_counter() - start
        time.sleep(0.002)
    raise AssertionError(f"the 3D view did not draw {joint} = {value}: {drawn}")


def _the_3d_view_follows_the_sliders(console, page):
    viewer = console.server.config.app.state.viewer
    deadline = time.monotonic() + 20
    while not [i for mode, i in viewer.clients().values() if mode == "posture"]:
        assert time.monotonic() < deadline, "the composer's 3D view never connected"
        time.sleep(0.05)
    scene_id = max(i for mode, i in viewer.clients().values() if mode == "posture")
    assert page.frame_locator("#compose-form iframe.viewer-frame").get_by_text(
        "Posture").first.is_visible()
    assert _drawn_deg(viewer, scene_id)["elbow_flexion"] == pytest.approx(10)   # the slider's
    puts = []
    page.on("request", lambda r: puts.append(r) if r.method == "PUT"
            and "/viewer/postures/" in r.url else None)
    latencies = []
    for value in (80, 35, 64):
        start = time.perf_counter()
        _set(page, "Elbow flexion", value)                 # one slider move
        latencies.append(time.perf_counter() - start + _wait_drawn(viewer, scene_id,
                                                                   "elbow_flexion", value))
    # a burst: 40 moves as fast as the page takes them; one request in flight at a time
    _slider(page, "Elbow flexion").evaluate(
        "el => { for (let v = 20; v < 60; v++) { el.value = v; "
        "el.dispatchEvent(new Event('input', {bubbles: true})); } }")
    _wait_drawn(viewer, scene_id, "elbow_flexion", 59)
    page.wait_for_timeout(300)                              # nothing after the last
    assert _drawn_deg(viewer, scene_id)["elbow_flexion"] == pytest.approx(59)
    burst = len(puts) - 3
    assert 1 <= burst < 40, burst
    # the viewer's own part: a pose arriving -> drawn by the render thread (120 Hz)
    robot = load_robot(viewer.posture_target(scene_id).robot_id)
    drawn_after = []
    for value in (30, 70, 45, 90, 59):
        angles = np.zeros(robot.dof)
        angles[robot.joint_names.index("elbow_flexion")] = np.radians(value)
        start = time.perf_counter()
        viewer.show_posture(scene_id, robot.q_from_anatomical(angles))
        drawn_after.append(time.perf_counter() - start + _wait_drawn(
            viewer, scene_id, "elbow_flexion", value))
    record("compose_3d_follow", {"slider_to_drawn_s": [round(x, 3) for x in latencies],
                                 "pose_arrived_to_drawn_s": [round(x, 4) for x in drawn_after],
                                 "burst_of_40_moves_sent": burst})
    screenshot(page, "13-compose-3d-posture")
    _set(page, "Elbow flexion", 10)
    _wait_drawn(viewer, scene_id, "elbow_flexion", 10)
