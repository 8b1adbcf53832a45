// @ts-check
// A patient's sessions: when, what, how it ended, the headline metrics, and the exports.

import { exportLinks } from "./api.js";
import { deg, h, notice, num, when } from "./dom.js";
import { STATUS, jointLabel, withJointNames } from "./labels.js";

/** The history table. prescriptions: id -> prescription summary (for the exercise's name). */
export function sessionsTable(sessions, prescriptions = {}) {
  if (!sessions.length) return notice("info", "No session yet.");
  const headers = ["Session", "Started", "Exercise", "Status", "Tracking error (RMS / max)",
    "Range reached", "Exports"];
  return h("table", { class: "history" },
    h("thead", {}, h("tr", {}, headers.map((t) => h("th", { scope: "col" }, t)))),
    h("tbody", {}, sessions.map((s) => row(s, prescriptions[s.prescription_id]))));
}

function row(session, prescription) {
  const m = session.metrics || {};
  const links = exportLinks(session.id);
  return h("tr", { dataset: { session: session.id } },
    h("td", {}, h("a", { href: `#/sessions/${session.id}` }, `Session ${session.id}`)),
    h("td", {}, when(session.started_at || session.created_at)),
    h("td", {}, prescription ? prescription.exercise_name : `prescription ${session.prescription_id}`),
    h("td", {}, h("strong", {}, STATUS[session.status] || session.status),
      session.stop_reason ? h("div", { class: "hint" }, withJointNames(session.stop_reason)) : null),
    h("td", { class: "num" }, m.tracking_rms_deg === undefined ? "—"
      : `${deg(m.tracking_rms_deg, 2)} / ${deg(m.tracking_max_deg, 2)}`),
    h("td", {}, rangeReached(m)),
    h("td", {}, h("a", { href: links.csv, download: "" }, "CSV"), " · ",
      h("a", { href: links.json, target: "_blank", rel: "noopener" }, "JSON"), " · ",
      h("a", { href: links.report, target: "_blank", rel: "noopener" }, "Report (PDF)")));
}

function rangeReached(metrics) {
  const reached = metrics.rom_achieved_deg || {};
  const joints = Object.entries(reached).filter(([, [lo, hi]]) => hi - lo > 1);
  if (!joints.length) return "—";
  return h("ul", { class: "plain" }, joints.map(([joint, [lo, hi]]) =>
    h("li", {}, `${jointLabel(joint)}: ${deg(lo)} to ${deg(hi)}`)));
}

/** Metrics of one session as a definition list. */
export function metricsList(metrics) {
  if (!metrics) return notice("info", "No metrics yet: they come when the session ends.");
  const rows = [
    ["Duration", num(metrics.duration_s, 1, " s")],
    ["Tracking error, RMS", deg(metrics.tracking_rms_deg, 2)],
    ["Tracking error, max", deg(metrics.tracking_max_deg, 2)],
    ["Peak speed", num(metrics.peak_velocity_deg_s, 1, " °/s")],
    ["Peak motor torque", num(metrics.max_torque_nm, 1, " N·m")],
    ["Peak interaction torque", num(metrics.max_interaction_torque_nm, 1, " N·m")],
    ["Stop latency in the controller", metrics.stop_latency_ms == null ? "—" : num(metrics.stop_latency_ms, 1, " ms")],
  ];
  return h("dl", { class: "metrics" }, rows.map(([k, v]) => [h("dt", {}, k), h("dd", {}, v)]));
}
