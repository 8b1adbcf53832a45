// @ts-check
// A patient: details (side, segment lengths), edit, ROM and prescribing, prescriptions, history.

import { api } from "../api.js";
import { busy, clear, h, notice, num, when } from "../dom.js";
import { plainRefusal } from "../labels.js";
import { sessionsTable } from "../history.js";
import { patientFields, patientValues, segmentRows } from "../patient_form.js";

/** @type {View} */
export async function render(main, [pid]) {
  const [patient, prescriptions, history] = await Promise.all([
    api.get(`/patients/${pid}`),
    api.get(`/patients/${pid}/prescriptions`),
    api.get(`/patients/${pid}/sessions`)]);
  const byId = Object.fromEntries(prescriptions.prescriptions.map((p) => [p.id, p]));
  const details = h("div");
  const message = h("div");
  const form = h("form", { onsubmit: save }, patientFields(patient), message,
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Save changes")));
  showDetails(patient);
  main.append(
    h("h1", {}, patient.name, h("span", { class: "hint" }, ` · MRN ${patient.mrn}`)),
    h("div", { class: "actions" },
      h("a", { class: "button", href: `#/patients/${pid}/rom` }, "Range of motion"),
      h("a", { class: "button", href: `#/patients/${pid}/prescribe` }, "Prescribe an exercise"),
      h("a", { class: "button quiet", href: "#/patients" }, "All patients")),
    h("div", { class: "columns" },
      h("section", { "aria-labelledby": "details-title" }, h("h2", { id: "details-title" }, "Details"), details),
      h("section", { "aria-labelledby": "edit-title" },
        h("details", {}, h("summary", { id: "edit-title" }, "Edit the record"), form))),
    h("section", { "aria-labelledby": "rx-title" }, h("h2", { id: "rx-title" }, "Prescriptions"),
      prescriptionList(prescriptions.prescriptions)),
    h("section", { "aria-labelledby": "history-title" }, h("h2", { id: "history-title" }, "Session history"),
      sessionsTable(history.sessions, byId)));

  function showDetails(p) {
    const rows = [["Treated arm", p.side], ["Sex", p.sex ?? "—"], ["Birth date", p.birth_date ?? "—"],
      ["Height", num(p.height_m, 2, " m")], ["Mass", num(p.mass_kg, 1, " kg")],
      ...segmentRows(p).map(([label, v]) => [label.replace(" (m)", ""), num(v, 3, " m")]),
      ["Registered", when(p.created_at)]];
    clear(details, h("dl", { class: "metrics" }, rows.map(([k, v]) => [h("dt", {}, k), h("dd", {}, v)])),
      segmentRows(p).some(([, v]) => v == null)
        ? h("p", { class: "hint" }, "Segments left empty use the robot's default lengths.") : null);
  }

  async function save(event) {
    event.preventDefault();
    try {
      const values = patientValues(form, { edit: true });
      const saved = await busy(form, () => api.patch(`/patients/${pid}`, values));
      showDetails(saved);
      clear(message, notice("ok", "Saved."));
    } catch (error) {
      clear(message, notice("error", plainRefusal(error.body, error.status)));
    }
  }
}

function prescriptionList(list) {
  if (!list.length) return notice("info", "No prescription yet.");
  return h("ul", {}, list.map((p) => h("li", {},
    h("a", { href: `#/prescriptions/${p.id}` },
      `${p.exercise_name} on ${p.robot}`),
    ` · ${p.parameters.repetitions ?? "?"} repetitions · ${when(p.created_at)}`)));
}
