// @ts-check
// A prescription: what was planned (joint curves, keyframes, adjustments), its 3D preview, and
// starting it as a session on the twin.

import { adjustmentItem } from "../adjustments.js";
import { api, query } from "../api.js";
import { curveChart, plannedSeries } from "../charts.js";
import { busy, clear, deg, field, h, notice, num, select, when } from "../dom.js";
import { activeJoints, anatomicalFrom } from "../joints.js";
import { jointLabel, plainRefusal } from "../labels.js";
import { viewerFrame } from "../viewer.js";

const PLOT_RATE_HZ = 20;

/** @type {View} */
export async function render(main, [id]) {
  const rx = await api.get(`/prescriptions/${id}`);
  const [robot, trajectory, patient] = await Promise.all([api.get(`/robots/${rx.robot}`),
    api.get(`/prescriptions/${id}/trajectory` + query({ rate_hz: PLOT_RATE_HZ })),
    api.get(`/patients/${rx.patient_id}`)]);
  const joints = robot.joints.map((j) => j.id);
  const active = activeJoints(trajectory.anatomical_deg);
  const chartBox = h("div", { class: "chart", id: "planned-chart", role: "img",
    "aria-label": `Planned angles of ${active.map((j) => jointLabel(joints[j])).join(", ")} over ${num(rx.planned_duration_s, 1)} s` });
  const message = h("div");
  const interactive = (rx.interaction?.mode ?? "passive") !== "passive";
  const startForm = h("form", { onsubmit: start },
    h("div", { class: "form-grid" },
      field("Where it runs", select("driver", [["twin", "Digital twin (simulation)"], ["canopen", "The robot (CANopen drives)"]], "twin"),
        "The robot only where one is configured"),
      field("Twin's arm model", select("patient_model", [["active", "Active patient (moves the arm)"], ["relaxed", "Relaxed"], ["spastic", "Spastic"], ["stiff", "Stiff (contracture)"]], interactive ? "active" : "relaxed"),
        "Its tone is also used for the rehearsal that runs first (position-controlled, whatever the mode)"),
      field("Active patient's capacity (0 to 1)", h("input", { name: "patient_capacity", type: "number", min: "0", max: "1", step: "0.05", value: "1" }),
        "With the active patient: the share of a healthy adult's effort")),
    message,
    h("div", { class: "actions" }, h("button", { type: "submit", class: "start" }, "Start the session")));
  main.append(
    h("h1", {}, `${rx.exercise_name} · ${patient.name}`),
    h("p", {}, h("a", { href: `#/patients/${rx.patient_id}` }, "Back to the patient")),
    h("p", {}, `${rx.repetitions} repetitions of ${num(rx.duration_s, 1, " s")} on ${rx.robot}; the whole motion takes `,
      h("strong", {}, num(rx.planned_duration_s, 1, " s")),
      `. Planned within range-of-motion version ${rx.rom_version}, ${when(rx.created_at)} by ${rx.created_by}.`),
    h("p", { id: "interaction-mode" }, "Interaction mode: ", h("strong", {}, rx.interaction?.mode ?? "passive"),
      interactive ? " (the twin's active patient takes part unless another arm model is chosen)" : ""),
    h("p", { id: "back-off" }, "Spasm response: ", h("strong", {}, rx.back_off
      ? `back off ${num(rx.back_off.distance_deg, 1, "°")} at ${num(rx.back_off.speed_fraction, 2, "")} of the velocity cap`
      : "the arm holds where it stopped")),
    h("div", {}, rx.adjustments.length ? notice("info", h("strong", {}, "The planner adjusted: "),
      h("ul", {}, rx.adjustments.map(adjustmentItem))) : null),
    h("section", { "aria-labelledby": "start-title" }, h("h2", { id: "start-title" }, "Run it"), startForm),
    h("div", { class: "columns" },
      h("section", { "aria-labelledby": "curves-title" }, h("h2", { id: "curves-title" }, "Planned joint angles"), chartBox),
      h("section", { "aria-labelledby": "preview-title" }, h("h2", { id: "preview-title" }, "3D preview"),
        await viewerFrame("preview", rx.id))),
    h("section", { "aria-labelledby": "kf-title" }, h("h2", { id: "kf-title" }, "Keyframes"), keyframeTable(rx, robot, active)));
  const release = curveChart(chartBox, { t: trajectory.t_s, series: plannedSeries(trajectory, joints, active),
    yLabel: "anatomical angle (°)" });

  async function start(event) {
    event.preventDefault();
    clear(message);
    const model = startForm.elements.patient_model.value;
    const body = { driver: startForm.elements.driver.value, realtime: true, patient_model: model };
    if (model === "active") body.patient_capacity = Number(startForm.elements.patient_capacity.value);
    try {
      const session = await busy(startForm, () => api.post(`/prescriptions/${id}/sessions`, body));
      location.hash = `#/sessions/${session.id}`;
    } catch (error) {
      clear(message, notice("error", plainRefusal(error.body, error.status)));
    }
  }
  return release;
}

function keyframeTable(rx, robot, active) {
  const toAnatomical = anatomicalFrom(robot);
  const shown = active.length ? active : robot.joints.map((_, j) => j);
  return h("table", {},
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "Keyframe"), h("th", { scope: "col", class: "num" }, "Time"),
      shown.map((j) => h("th", { scope: "col", class: "num" }, jointLabel(robot.joints[j].id))))),
    h("tbody", {}, rx.keyframes.map((k) => {
      const a = toAnatomical(k.q_deg);
      return h("tr", {}, h("td", {}, `${k.name} (cycle ${k.cycle + 1})`), h("td", { class: "num" }, num(k.t_s, 1, " s")),
        shown.map((j) => h("td", { class: "num" }, deg(a[j]))));
    })));
}
