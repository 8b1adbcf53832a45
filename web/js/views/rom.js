// @ts-check
// The patient's range of motion per joint, on one robot: the device's limits beside each joint,
// the patient's range as numbers and a bar, the speed caps; every save is a new version.

import { api, query } from "../api.js";
import { busy, clear, deg, field, h, notice, select, when } from "../dom.js";
import { jointLabel, plainRefusal, robotLabel } from "../labels.js";

/** @type {View} */
export async function render(main, [pid]) {
  const [patient, robots] = await Promise.all([api.get(`/patients/${pid}`), api.get("/robots")]);
  const latest = await currentRom(pid, null);
  const robotSelect = select("robot", robots.robots.map((r) => [r.id, robotLabel(r.id)]),
    latest?.robot ?? robots.robots[0].id);
  const editor = h("div");
  const historyBox = h("div");
  main.append(
    h("h1", {}, `Range of motion · ${patient.name}`),
    h("p", {}, h("a", { href: `#/patients/${pid}` }, "Back to the patient")),
    h("section", {}, field("Robot", robotSelect, "A range is kept per robot"), editor),
    h("section", { "aria-labelledby": "rom-history" }, h("h2", { id: "rom-history" }, "Earlier versions"), historyBox));
  robotSelect.addEventListener("change", show);
  await show();

  async function show() {
    const robot = robots.robots.find((r) => r.id === robotSelect.value);
    const rom = await currentRom(pid, robot.id);
    clear(editor, romForm(pid, robot, rom, () => showHistory(robot.id)));
    await showHistory(robot.id);
  }

  async function showHistory(robotId) {
    const { versions } = await api.get(`/patients/${pid}/rom/history` + query({ robot: robotId }));
    clear(historyBox, historyTable(versions));
  }
}

async function currentRom(pid, robotId) {
  try {
    return await api.get(`/patients/${pid}/rom` + query({ robot: robotId }));
  } catch (error) {
    if (error.status === 404) return null;
    throw error;
  }
}

function romForm(pid, robot, rom, saved) {
  const message = h("div");
  const rows = robot.joints.map((joint) => jointRow(joint, rom?.joints?.[joint.id],
    rom?.given_joints?.includes(joint.id)));
  // The coupled limit: the upper arm's own axial rotation, whatever the plane of elevation.
  const twist = jointRow({ id: "humerus_twist", ...robot.humerus_twist }, rom?.humerus_twist,
    rom?.given_humerus_twist);
  const form = h("form", { onsubmit: submit, "aria-describedby": "rom-version" },
    h("p", { id: "rom-version" }, rom ? `Current: version ${rom.version}, saved ${when(rom.created_at)} by ${rom.created_by}.`
      : "No range saved yet on this robot: the device's limits apply."),
    h("div", { class: "rom-row", "aria-hidden": "true" },
      h("strong", {}, "Joint (device limits)"), h("strong", {}, "Lowest (°)"), h("strong", {}, "Highest (°)"),
      h("strong", {}, "Patient range within the device's")),
    rows.map((r) => r.el),
    twist.el,
    h("div", { class: "form-grid" },
      field("Speed limit (°/s)", h("input", { name: "max_velocity_deg_s", type: "number", min: 1, max: 180,
        step: 1, value: rom?.max_velocity_deg_s ?? 20 }), "Passive ROM training: 10 to 20 °/s"),
      field("Acceleration limit (°/s²)", h("input", { name: "max_acceleration_deg_s2", type: "number",
        min: 1, max: 1000, step: 1, value: rom?.max_acceleration_deg_s2 ?? 40 }))),
    message,
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Save as a new version")));
  return form;

  async function submit(event) {
    event.preventDefault();
    const joints = {};
    for (const r of rows) if (r.changed()) joints[r.id] = r.value();
    const body = { robot: robot.id, joints,
      max_velocity_deg_s: Number(form.elements.max_velocity_deg_s.value),
      max_acceleration_deg_s2: Number(form.elements.max_acceleration_deg_s2.value) };
    if (twist.changed()) body.humerus_twist = twist.value();
    try {
      const result = await busy(form, () => api.put(`/patients/${pid}/rom`, body));
      clear(message, notice("ok", `Saved as version ${result.version}.`));
      form.querySelector("#rom-version").textContent =
        `Current: version ${result.version}, saved ${when(result.created_at)} by ${result.created_by}.`;
      saved();
    } catch (error) {
      clear(message, notice("error", plainRefusal(error.body, error.status)));
    }
  }
}

function jointRow(joint, current, given) {
  const lo = current?.min_deg ?? joint.min_deg;
  const hi = current?.max_deg ?? joint.max_deg;
  const label = jointLabel(joint.id);
  const attrs = { type: "number", step: 1, min: joint.min_deg, max: joint.max_deg };
  const minInput = h("input", { ...attrs, name: `${joint.id}.min`, value: lo, "aria-label": `${label}: lowest angle in degrees` });
  const maxInput = h("input", { ...attrs, name: `${joint.id}.max`, value: hi, "aria-label": `${label}: highest angle in degrees` });
  const fill = h("span");
  const bar = h("div", { class: "rom-bar", role: "img" }, fill);
  const draw = () => {
    const span = joint.max_deg - joint.min_deg || 1;
    const a = Math.max(0, (Number(minInput.value) - joint.min_deg) / span);
    const b = Math.min(1, (Number(maxInput.value) - joint.min_deg) / span);
    fill.style.left = `${a * 100}%`;
    fill.style.width = `${Math.max(0, b - a) * 100}%`;
    bar.setAttribute("aria-label", `${label}: ${deg(Number(minInput.value), 0)} to ${deg(Number(maxInput.value), 0)} of the device's ${deg(joint.min_deg, 0)} to ${deg(joint.max_deg, 0)}`);
  };
  minInput.addEventListener("input", draw);
  maxInput.addEventListener("input", draw);
  draw();
  const el = h("div", { class: "rom-row", dataset: { joint: joint.id } },
    h("div", {}, h("strong", {}, label), h("div", { class: "hint" }, `device ${deg(joint.min_deg, 0)} to ${deg(joint.max_deg, 0)}`)),
    minInput, maxInput, bar);
  return {
    el, id: joint.id,
    value: () => ({ min_deg: Number(minInput.value), max_deg: Number(maxInput.value) }),
    changed: () => given || Number(minInput.value) !== joint.min_deg || Number(maxInput.value) !== joint.max_deg,
  };
}

function historyTable(versions) {
  if (!versions.length) return notice("info", "No version saved yet.");
  const ranges = (v) => {
    const set = v.given_joints.map((j) =>
      h("div", {}, `${jointLabel(j)}: ${deg(v.joints[j].min_deg, 0)} to ${deg(v.joints[j].max_deg, 0)}`));
    if (v.given_humerus_twist) set.push(h("div", {}, `${jointLabel("humerus_twist")}: ` +
      `${deg(v.humerus_twist.min_deg, 0)} to ${deg(v.humerus_twist.max_deg, 0)}`));
    return set.length ? set : "device limits";
  };
  return h("table", {},
    h("thead", {}, h("tr", {}, ["Version", "Saved", "By", "Ranges set", "Speed / acceleration"].map((t) => h("th", { scope: "col" }, t)))),
    h("tbody", {}, versions.map((v) => h("tr", {},
      h("td", { class: "num" }, v.version), h("td", {}, when(v.created_at)), h("td", {}, v.created_by),
      h("td", {}, ranges(v)),
      h("td", {}, `${v.max_velocity_deg_s} °/s, ${v.max_acceleration_deg_s2} °/s²`)))));
}
