// @ts-check
// Compose a custom exercise from postures, without a file: one slider per joint in anatomical
// degrees, bounded by the patient's range on the robot (the device's limits where none is set);
// the current posture added as a keyframe with its move time and rest; keyframes reordered,
// re-timed and removed; the composition previewed as the planner plans it, then saved as the
// patient's exercise (POST /patients/{pid}/exercises with a JSON keyframe list). The 3D view
// beside the sliders follows them (a posture scene: viewer.js postureView).

import { api, query } from "../api.js";
import { curveChart } from "../charts.js";
import { busy, clear, field, h, notice } from "../dom.js";
import { JOINT_COLOURS, jointLabel, plainRefusal, withJointNames } from "../labels.js";
import { postureView } from "../viewer.js";

/** The composer for the robot ``robot`` (GET /robots entry); ``saved(exercise id)`` after a save. */
export async function composeSection(pid, robot, saved) {
  let rom = null;
  try { rom = await api.get(`/patients/${pid}/rom` + query({ robot: robot.id })); } catch (error) {
    if (error.status !== 404) throw error;
  }
  const keyframes = [];
  const sliders = robot.joints.map((joint) => postureSlider(joint, rom?.joints?.[joint.id]));
  const posture = () => Object.fromEntries(sliders.map((s) => [s.id, Number(s.input.value)]));
  const view = await postureView(pid, robot.id, posture());
  for (const s of sliders) s.input.addEventListener("input", () => view.follow(posture()));
  const move = h("input", { name: "compose_move_s", type: "number", min: 0.5, max: 600, step: 0.5, value: 3 });
  const dwell = h("input", { name: "compose_dwell_s", type: "number", min: 0, max: 60, step: 0.5, value: 0 });
  const name = h("input", { name: "compose_name", maxlength: 200, value: "composed exercise" });
  const list = h("ol", { id: "compose-keyframes", "aria-live": "polite" });
  const result = h("div", { id: "compose-result" });
  const chartBox = h("div", { class: "chart", id: "compose-chart", role: "img",
    "aria-label": "Planned anatomical angles of the composed exercise" });
  let release = null;
  const form = h("form", { id: "compose-form", onsubmit: (event) => { event.preventDefault(); send(false); } },
    h("p", { class: "hint" }, rom ? `Sliders within this patient's range on ${robot.id} (version ${rom.version}).`
      : `No range on ${robot.id}: the sliders span the device's limits.`),
    h("div", { class: "form-grid" }, sliders.map((s) => s.el)), view.el,
    h("div", { class: "form-grid" },
      field("Move time to this posture (s)", move, "The first keyframe's: the move that closes the cycle"),
      field("Rest at this posture (s)", dwell)),
    h("div", { class: "actions" }, h("button", { type: "button", onclick: add }, "Add this posture as a keyframe")),
    h("h3", {}, "Keyframes"), list,
    field("Name of the composed exercise", name),
    h("div", { class: "actions" },
      h("button", { type: "button", onclick: () => send(true) }, "Preview the composed exercise"),
      h("button", { type: "submit" }, "Save the composed exercise")));
  draw();
  return h("section", { "aria-labelledby": "compose-title" },
    h("h2", { id: "compose-title" }, "Compose from postures"), form, result);

  function add() {
    keyframes.push({ posture_deg: posture(), move_s: Number(move.value), dwell_s: Number(dwell.value) });
    draw();
  }

  function draw() {
    clear(list, keyframes.length ? keyframes.map(keyframeItem)
      : h("li", { class: "hint" }, "None yet: set the sliders and add at least two postures."));
  }

  function keyframeItem(k, i) {
    const n = i + 1;
    const moved = Object.entries(k.posture_deg).filter(([, v]) => v !== 0)
      .map(([j, v]) => `${jointLabel(j)} ${v}°`).join(", ") || "all joints at 0°";
    const number = (key, label, attrs) => h("input", { type: "number", ...attrs, value: k[key],
      "aria-label": `Keyframe ${n}: ${label}`, oninput: (e) => { k[key] = Number(e.target.value); } });
    const swap = (j) => { [keyframes[i], keyframes[j]] = [keyframes[j], keyframes[i]]; draw(); };
    return h("li", { dataset: { keyframe: String(n) } }, h("span", { class: "posture" }, moved), " · move ",
      number("move_s", "move time (s)", { min: 0.5, max: 600, step: 0.5 }), " s, rest ",
      number("dwell_s", "rest (s)", { min: 0, max: 60, step: 0.5 }), " s ",
      h("button", { type: "button", disabled: i === 0, "aria-label": `Move keyframe ${n} up`, onclick: () => swap(i - 1) }, "↑"),
      h("button", { type: "button", disabled: i === keyframes.length - 1, "aria-label": `Move keyframe ${n} down`,
        onclick: () => swap(i + 1) }, "↓"),
      h("button", { type: "button", "aria-label": `Remove keyframe ${n}`, onclick: () => { keyframes.splice(i, 1); draw(); } }, "Remove"));
  }

  async function send(preview) {
    clear(result);
    const body = { robot: robot.id, name: name.value || "composed exercise", preview,
      keyframes: keyframes.map((k, i) => ({ name: `k${i + 1}`, ...k })) };
    try {
      const shown = await busy(form, () => api.post(`/patients/${pid}/exercises`, body));
      if (release) release();
      const plan = shown.plan;
      const moving = plan.joints.map((_, j) => j).filter((j) =>
        Math.max(...plan.anatomical_deg.map((r) => r[j])) - Math.min(...plan.anatomical_deg.map((r) => r[j])) > 0.5);
      const series = moving.map((j) => ({ label: `${plan.joints[j]} planned`,
        colour: JOINT_COLOURS[j % JOINT_COLOURS.length], values: plan.anatomical_deg.map((r) => r[j]) }));
      chartBox.dataset.series = String(series.length);
      chartBox.dataset.durationS = String(plan.duration_s);
      if (!preview) await saved(shown.exercise);
      clear(result, notice("info", preview ? "Preview: not saved. " : `Saved as ${shown.exercise} (version ${shown.version}). `,
        `${shown.keyframes.length} keyframes; the planned motion takes ${plan.duration_s.toFixed(1)} s.`,
        h("ul", {}, plan.adjustments.map((a) => h("li", {}, withJointNames(a))))), chartBox);
      release = curveChart(chartBox, { t: plan.t_s, series, yLabel: "anatomical angle (°)" });
    } catch (error) {
      clear(result, notice("error", h("strong", {}, plainRefusal(error.body, error.status)),
        error.body?.detail ? h("div", { class: "hint" }, withJointNames(error.body.detail)) : null));
    }
  }
}

/** One joint's slider, anatomical degrees within [lo, hi] (the patient's range, else the device's). */
function postureSlider(joint, range) {
  const lo = range?.min_deg ?? joint.min_deg;
  const hi = range?.max_deg ?? joint.max_deg;
  const start = Math.min(hi, Math.max(lo, 0));
  const label = jointLabel(joint.id);
  const shown = h("output", {}, `${start}°`);
  const input = h("input", { type: "range", name: `posture.${joint.id}`, min: lo, max: hi, step: 1, value: start,
    "aria-label": `${label} (°)`, oninput: () => { shown.textContent = `${input.value}°`; } });
  return { id: joint.id, input, el: h("div", { class: "field", dataset: { joint: joint.id } },
    h("label", { for: `posture-${joint.id}` }, `${label}: `, shown), Object.assign(input, { id: `posture-${joint.id}` }),
    h("small", { class: "hint" }, `${lo}° to ${hi}°`)) };
}
