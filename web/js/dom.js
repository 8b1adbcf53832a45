// @ts-check
// Small DOM helpers: build elements, label fields, announce to screen readers, format numbers.

/** h("button", {class: "big", onclick: f}, "Stop") -> HTMLElement. Children: nodes, text, arrays. */
export function h(tag, props = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(props || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith("on") && typeof value === "function") el.addEventListener(key.slice(2), value);
    else if (key === "class") el.className = value;
    else if (key === "dataset") Object.assign(el.dataset, value);
    else if (key in el && typeof value !== "string") el[key] = value;
    else el.setAttribute(key, value === true ? "" : value);
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
}

export function clear(el, ...children) {
  el.replaceChildren();
  append(el, children);
  return el;
}

let fieldCount = 0;

/** A labelled form field: the label, the control and an optional hint, tied by ids. */
export function field(label, control, hint) {
  const id = control.id || `f${++fieldCount}`;
  control.id = id;
  const parts = [h("label", { for: id }, label), control];
  if (hint) {
    const hintId = `${id}-hint`;
    control.setAttribute("aria-describedby", hintId);
    parts.push(h("small", { id: hintId, class: "hint" }, hint));
  }
  return h("div", { class: "field" }, parts);
}

/** A <select> of [value, text] pairs. */
export function select(name, options, value) {
  return h("select", { name }, options.map(([v, text]) =>
    h("option", { value: v, selected: String(v) === String(value) }, text)));
}

/** The page's element ``#id``, which index.html has (an error naming it if not).
 * @param {string} id @returns {HTMLElement} */
export function byId(id) {
  const el = document.getElementById(id);
  if (!el) throw new Error(`the dashboard page has no element #${id}: index.html and web/js disagree`);
  return el;
}

/** Say it to screen readers (the page's assertive live region). */
export function announce(text) {
  const region = document.getElementById("announce");
  if (!region) return;
  region.textContent = "";
  requestAnimationFrame(() => { region.textContent = text; });
}

/** A message box: kind "error" (role alert), "ok" or "info" (role status). */
export function notice(kind, ...children) {
  return h("div", { class: `notice ${kind}`, role: kind === "error" ? "alert" : "status" }, children);
}

export const deg = (v, digits = 1) => (v === null || v === undefined || Number.isNaN(v))
  ? "—" : `${Number(v).toFixed(digits)}°`;

export const num = (v, digits = 2, unit = "") => (v === null || v === undefined)
  ? "—" : `${Number(v).toFixed(digits)}${unit}`;

export function when(iso) {
  if (!iso) return "—";
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleString();
}

/** The values of a form's named controls; numbers parsed, empty fields left out. */
export function formValues(form) {
  const values = {};
  for (const el of form.elements) {
    if (!el.name || el.disabled) continue;
    if (el.type === "checkbox") values[el.name] = el.checked;
    else if (el.value === "") continue;
    else values[el.name] = el.type === "number" ? Number(el.value) : el.value;
  }
  return values;
}

/** Disable a form's controls while `work` runs (read its values first); returns its result. */
export async function busy(form, work) {
  const controls = [...form.querySelectorAll("button, input, select, textarea")];
  const before = controls.map((c) => c.disabled);
  controls.forEach((c) => { c.disabled = true; });
  form.setAttribute("aria-busy", "true");
  try {
    return await work();
  } finally {
    controls.forEach((c, i) => { c.disabled = before[i]; });
    form.removeAttribute("aria-busy");
  }
}
