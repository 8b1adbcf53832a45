// @ts-check
// Prescribe an exercise from the library or one of the patient's own (custom exercises, from a
// motion capture imported here: previewed with the captured motion as a ghost beside the planned
// one, then saved; or composed from postures, views/compose.js): its parameters (defaults shown),
// the planning options; a refusal (the motion would leave the patient's range) is said plainly.

import { api, query, upload } from "../api.js";
import { curveChart } from "../charts.js";
import { busy, clear, field, h, notice, select } from "../dom.js";
import { adjustmentItem } from "../adjustments.js";
import { jointLabel, plainRefusal, robotLabel, withJointNames } from "../labels.js";
import { composeSection } from "./compose.js";

// The interaction mode's fields: sent as the prescription's `interaction` object.
const INTERACTION_FIELDS = ["mode", "assist_max", "resist_damping_nm_s_rad", "weight_support"];
// The spasm response's fields: sent as the prescription's `back_off` object (none: the arm holds).
const BACK_OFF_FIELDS = { back_off_distance_deg: "distance_deg", back_off_speed_fraction: "speed_fraction" };
const MODES = [["passive", "Passive (the robot moves the arm)"],
  ["transparent", "Transparent (the patient moves, the robot carries itself)"],
  ["assist", "Assist as needed"], ["resist", "Resistive"]];

const PARAMETER_LABELS = {
  duration_s: "Moving time of one repetition (s)", repetitions: "Repetitions",
  hold_s: "Rest at each end (s)", fraction: "Part of the range used (0 to 1)",
};

/** @type {View} */
export async function render(main, [pid]) {
  const [patient, robots] = await Promise.all([api.get(`/patients/${pid}`), api.get("/robots")]);
  let rom = null;
  try { rom = await api.get(`/patients/${pid}/rom`); } catch (error) { if (error.status !== 404) throw error; }
  main.append(h("h1", {}, `Prescribe an exercise · ${patient.name}`),
    h("p", {}, h("a", { href: `#/patients/${pid}` }, "Back to the patient")));
  if (!rom) {
    main.append(notice("info", "Set this patient's range of motion first: exercises are planned within it. ",
      h("a", { href: `#/patients/${pid}/rom` }, "Set the range of motion")));
    return;
  }
  const robotSelect = select("robot", robots.robots.map((r) => [r.id, robotLabel(r.id)]), rom.robot);
  const exerciseBox = h("div");
  const parameterBox = h("div", { class: "form-grid" });
  const refusal = h("div", { id: "refusal" });
  const form = h("form", { onsubmit: submit },
    h("div", { class: "form-grid" }, field("Robot", robotSelect, "the patient's range on it is used"), exerciseBox),
    h("h2", {}, "Parameters"), parameterBox,
    h("details", {}, h("summary", {}, "Planning options"),
      h("div", { class: "form-grid" },
        field("Fit into the central part of the range (0 to 1)", h("input", { name: "fit_fraction", type: "number",
          min: 0.05, max: 1, step: 0.05 }), "Empty: no fitting; a keyframe outside the range is refused"),
        field("Warm-up cycles", h("input", { name: "warm_up_cycles", type: "number", min: 0, max: 10, step: 1, value: 0 }),
          "Cycles before the repetitions, starting short of the limits"),
        field("Warm-up starts inside the limits by (°)", h("input", { name: "warm_up_start_deg", type: "number",
          min: 0, max: 45, step: 1, value: 10 })))),
    h("details", { id: "interaction-options" }, h("summary", {}, "Interaction mode"),
      h("div", { class: "form-grid" },
        field("Mode", select("mode", MODES, "passive"),
          "Sessions run in this mode on the twin (with its active patient) and on the drives"),
        field("Largest assistance (0 to 1)", h("input", { name: "assist_max", type: "number", min: 0, max: 1, step: 0.05 }),
          "Assist as needed: empty for 1"),
        field("Resistance (N·m·s/rad)", h("input", { name: "resist_damping_nm_s_rad", type: "number", min: 0, max: 50, step: 0.5 }),
          "Resistive: viscous resistance; empty for 2"),
        field("Weight support (0 to 1)", h("input", { name: "weight_support", type: "number", min: 0, max: 1, step: 0.05 }),
          "Transparent: the share of the arm's weight the robot carries; empty for 0"))),
    h("details", { id: "back-off-options" }, h("summary", {}, "Spasm response"),
      h("div", { class: "form-grid" },
        field("Back off after a spasm stop by (°)", h("input", { name: "back_off_distance_deg", type: "number",
          min: 0.5, max: 20, step: 0.5 }), "Empty: the arm holds where it stopped. Else, once at rest, it moves back this far, away from the resistance, inside the range"),
        field("Back-off speed (share of the velocity cap)", h("input", { name: "back_off_speed_fraction", type: "number",
          min: 0.05, max: 1, step: 0.05 }), "Empty for 0.25"))),
    field("Notes", h("textarea", { name: "notes", rows: 2, maxlength: 2000 })),
    refusal,
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Plan and save the prescription")));
  const composeBox = h("div");
  main.append(h("section", {}, form), captureSection(), composeBox);
  const compose = async () => clear(composeBox, await composeSection(pid,
    robots.robots.find((r) => r.id === robotSelect.value), loadExercises));
  robotSelect.addEventListener("change", () => { loadExercises(); compose(); });
  await Promise.all([loadExercises(), compose()]);

  async function loadExercises(chosen) {
    const [{ exercises: templates }, { exercises: own }] = await Promise.all([
      api.get("/exercises" + query({ robot: robotSelect.value })), api.get(`/patients/${pid}/exercises`)]);
    const custom = own.filter((e) => e.robot === robotSelect.value).map((e) => ({
      id: e.exercise, name: `${e.name} (the patient's own, v${e.version})`,
      description: `${e.keyframes.length} keyframes`,
      source: e.source.kind === "composed" ? "composed" : `motion capture ${e.source.file}`,
      parameters: [{ name: "repetitions", default: 1, unit: "", allowed: ">= 1 and <= 200",
        help: "repetitions of the captured motion" }],
    }));
    const exercises = [...templates, ...custom];
    const exerciseSelect = select("exercise", exercises.map((e) => [e.id, e.name]),
      typeof chosen === "string" ? chosen
        : exercises.some((e) => e.id === "elbow_lift") ? "elbow_lift" : exercises[0]?.id);
    const description = h("p", { class: "hint", id: "exercise-description" });
    const show = () => {
      const exercise = exercises.find((e) => e.id === exerciseSelect.value);
      description.textContent = `${exercise.description} (${exercise.source})`;
      clear(parameterBox, exercise.parameters.map(parameterField));
    };
    exerciseSelect.addEventListener("change", show);
    clear(exerciseBox, field("Exercise", exerciseSelect), description);
    exerciseSelect.setAttribute("aria-describedby", "exercise-description");
    show();
  }

  async function submit(event) {
    event.preventDefault();
    clear(refusal);
    const values = {};
    for (const el of form.elements) {
      if (!el.name || el.value === "") continue;
      const value = el.type === "number" ? Number(el.value) : el.value;
      if (INTERACTION_FIELDS.includes(el.name)) (values.interaction ??= {})[el.name] = value;
      else if (el.name in BACK_OFF_FIELDS) (values.back_off ??= {})[BACK_OFF_FIELDS[el.name]] = value;
      else values[el.name] = value;
    }
    try {
      const saved = await busy(form, () => api.post(`/patients/${pid}/prescriptions`, values));
      location.hash = `#/prescriptions/${saved.id}`;
    } catch (error) {
      clear(refusal, notice("error", h("strong", {}, plainRefusal(error.body, error.status)),
        error.body?.detail ? h("div", { class: "hint" }, `The planner said: ${withJointNames(error.body.detail)}`) : null));
      refusal.querySelector(".notice").setAttribute("tabindex", "-1");
      refusal.querySelector(".notice").focus();
    }
  }

  function captureSection() {
    const captureForm = h("form", { id: "capture-form", onsubmit: (event) => { event.preventDefault(); send(false); } },
      h("div", { class: "form-grid" },
        field("Motion capture file", h("input", { name: "file", type: "file", accept: ".c3d,.tsv", required: true }),
          "A C3D file or a Qualisys TSV export"),
        field("Marker map (JSON)", h("textarea", { name: "markers", rows: 3, required: true,
          placeholder: '{"sternum": "Subject:IJ", "c7": "Subject:C7", …}' }),
          "Which label plays which role, exactly as in the file"),
        field("Save it under the name", h("input", { name: "name", maxlength: 200 })),
        field("Fit the capture into this part of the range (0 to 1)", h("input", { name: "fit_fraction", type: "number",
          min: 0.05, max: 1, step: 0.05 }), "Empty: a capture outside the range is refused")),
      h("div", { class: "actions" },
        h("button", { type: "button", onclick: () => send(true) }, "Preview the capture"),
        h("button", { type: "submit" }, "Save as the patient's exercise")));
    const result = h("div", { id: "capture-result" });
    const chartBox = h("div", { class: "chart", id: "capture-chart", role: "img",
      "aria-label": "Captured (dashed) and planned anatomical angles" });
    let release = null;

    async function send(preview) {
      clear(result);
      const data = new FormData();
      data.append("file", captureForm.elements.file.files[0]);
      for (const key of ["markers", "name", "fit_fraction"]) {
        if (captureForm.elements[key].value) data.append(key, captureForm.elements[key].value);
      }
      data.append("robot", robotSelect.value);
      if (preview) data.append("preview", "true");
      try {
        const shown = await busy(captureForm, () => upload(`/patients/${pid}/exercises`, data));
        if (release) release();
        const moving = shown.plan.joints.map((_, j) => j).filter((j) =>
          Math.max(...shown.plan.anatomical_deg.map((r) => r[j])) - Math.min(...shown.plan.anatomical_deg.map((r) => r[j])) > 2);
        // The captured angles resampled at the plan's times (the plan may be stretched by the caps:
        // the ghost is drawn on its own time axis, scaled to the planned duration).
        const scale = shown.plan.duration_s / shown.captured.t_s.at(-1);
        const ghost = (j) => shown.plan.t_s.map((t) => {
          const i = Math.min(shown.captured.t_s.length - 1, Math.round(t / scale / (shown.captured.t_s[1] - shown.captured.t_s[0])));
          return shown.captured.anatomical_deg[i][j];
        });
        const series = moving.flatMap((j, k) => [
          { label: `${jointLabel(shown.plan.joints[j])} planned`, colour: COLOURS[k % COLOURS.length], values: shown.plan.anatomical_deg.map((r) => r[j]) },
          { label: `${jointLabel(shown.plan.joints[j])} captured`, colour: COLOURS[k % COLOURS.length], dash: [6, 4], values: ghost(j) }]);
        if (!preview) await loadExercises(shown.exercise);     // selected before it is said
        clear(result, notice("info", preview ? "Preview: not saved. " : `Saved as ${shown.name} (version ${shown.version}). `,
          `${shown.keyframes.length} keyframes; the planned motion takes ${shown.plan.duration_s.toFixed(1)} s.`,
          h("ul", {}, [...(shown.fit || []), ...shown.plan.adjustments].map(adjustmentItem))), chartBox);
        release = curveChart(chartBox, { t: shown.plan.t_s, series, yLabel: "anatomical angle (°)" });
      } catch (error) {
        clear(result, notice("error", h("strong", {}, plainRefusal(error.body, error.status)),
          error.body?.detail ? h("div", { class: "hint" }, withJointNames(error.body.detail)) : null));
      }
    }
    return h("section", { "aria-labelledby": "capture-title" },
      h("h2", { id: "capture-title" }, "Import a motion capture"), captureForm, result);
  }
}

const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b"];

function parameterField(p) {
  const integer = p.name === "repetitions";
  const input = h("input", { name: p.name, type: "number", value: p.default, step: integer ? 1 : "any",
    min: integer ? 1 : 0 });
  return field(PARAMETER_LABELS[p.name] || `${p.name} (${p.unit})`, input, `${p.help}; allowed ${p.allowed}`);
}
