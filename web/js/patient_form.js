// @ts-check
// The patient record's fields (new patient and edit): identity, side, body and segment lengths.

import { field, formValues, h, select } from "./dom.js";

const SEGMENTS = [
  ["upper_arm_m", "Upper arm (m)", "shoulder joint centre to elbow axis"],
  ["forearm_m", "Forearm (m)", "elbow axis to the wrist (ulnar styloid)"],
  ["hand_m", "Hand (m)", "wrist axis to the middle of the hand"],
];

// The record's sex (FHIR administrative gender's codes); "" leaves it unrecorded.
const SEXES = [["", "Not recorded"], ["female", "Female"], ["male", "Male"], ["other", "Other"],
  ["unknown", "Unknown"]];

function numberInput(name, value, { min, max, step }) {
  return h("input", { name, type: "number", min, max, step, value: value ?? "", inputmode: "decimal" });
}

/** The form's fields for `patient` (empty for a new one). */
export function patientFields(patient = {}) {
  return h("div", { class: "form-grid" },
    field("Medical record number", h("input", { name: "mrn", required: true, value: patient.mrn ?? "" })),
    field("Name", h("input", { name: "name", required: true, value: patient.name ?? "",
      autocomplete: "off" })),
    field("Treated arm", select("side", [["right", "Right"], ["left", "Left"]], patient.side ?? "right")),
    field("Sex", select("sex", SEXES, patient.sex ?? ""), "as recorded; sent to FHIR as Patient.gender"),
    field("Birth date", h("input", { name: "birth_date", type: "date", value: patient.birth_date ?? "" })),
    field("Height (m)", numberInput("height_m", patient.height_m, { min: 0.31, max: 2.8, step: 0.01 })),
    field("Mass (kg)", numberInput("mass_kg", patient.mass_kg, { min: 1.1, max: 500, step: 0.1 })),
    SEGMENTS.map(([name, label, hint]) =>
      field(label, numberInput(name, patient[name], { min: 0.05, max: 0.8, step: 0.005 }), hint)));
}

/** The values to send: for an edit, a field emptied is sent as null (cleared). */
export function patientValues(form, { edit = false } = {}) {
  const values = formValues(form);
  if (edit) {
    for (const name of ["sex", "birth_date", "height_m", "mass_kg", ...SEGMENTS.map(([n]) => n)]) {
      if (!(name in values)) values[name] = null;
    }
  }
  return values;
}

export const segmentRows = (patient) => SEGMENTS.map(([name, label]) => [label, patient[name]]);
