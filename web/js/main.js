// @ts-check
// The dashboard: sign-in check, the hash router, the header (who, controller state, global stop).
// Each view is render(main, params, ctx) and may return a cleanup function, called on leaving.
// ctx.signal (an AbortSignal) aborts when the page is left, even while it is still rendering:
// views pass it to their fetches and start nothing (streams, key handlers) once it has aborted.

import { api, ApiError, hasCsrf, onUnauthorised, setCsrf } from "./api.js";
import { announce, byId, clear, h, notice } from "./dom.js";
import { referencesPanel } from "./drive_references.js";
import { plainRefusal } from "./labels.js";
import * as admin from "./views/admin.js";
import * as login from "./views/login.js";
import * as patient from "./views/patient.js";
import * as patients from "./views/patients.js";
import * as prescribe from "./views/prescribe.js";
import * as prescription from "./views/prescription.js";
import * as rom from "./views/rom.js";
import * as session from "./views/session.js";

/** @type {[RegExp, View | ImmediateView][]} */
const ROUTES = [
  [/^#\/login$/, login.render],
  [/^#\/patients$/, patients.render],
  [/^#\/patients\/(\d+)$/, patient.render],
  [/^#\/patients\/(\d+)\/rom$/, rom.render],
  [/^#\/patients\/(\d+)\/prescribe$/, prescribe.render],
  [/^#\/prescriptions\/(\d+)$/, prescription.render],
  [/^#\/sessions\/(\d+)$/, session.render],
  [/^#\/admin\/(users|tokens)$/, admin.render],
];
const CONTROLLER_POLL_MS = 2000;

/** @type {Omit<ViewContext, "signal">} */
const ctx = { me: null, refreshController, signedIn: signedInWith };
const main = byId("main");
let cleanup = null;
let shown = null;                      // the AbortController of the page shown

onUnauthorised(() => {
  ctx.me = null;
  setCsrf(null);
  showBar(false);
  if (location.hash !== "#/login") location.hash = "#/login";
});

async function route() {
  shown?.abort();                      // the page left: its fetches, stream and handlers end
  if (typeof cleanup === "function") cleanup();
  cleanup = null;
  const page = new AbortController();
  shown = page;
  const hash = location.hash || "#/patients";
  if (!ctx.me && hash !== "#/login") {
    if (!(await signedIn())) {
      location.hash = "#/login";
      return;
    }
  }
  for (const [pattern, render] of ROUTES) {
    const match = hash.match(pattern);
    if (match) {
      clear(main);
      const pageCtx = Object.assign(Object.create(ctx), { signal: page.signal });
      try {
        const done = await render(main, match.slice(1), pageCtx);
        if (!page.signal.aborted) cleanup = done;
        else if (typeof done === "function") done();      // left while it rendered
      } catch (error) {
        if (page.signal.aborted) return;                   // the page was left: nothing to say
        if (!(error instanceof ApiError && error.status === 401)) {
          main.append(notice("error", plainRefusal(error.body, error.status)));
        }
      }
      if (!page.signal.aborted) main.focus({ preventScroll: true });
      return;
    }
  }
  location.hash = "#/patients";
}

async function signedIn() {
  if (!hasCsrf()) return false;        // a new tab has no CSRF token for writes: sign in again
  try {
    ctx.me = await api.get("/auth/me", { quiet401: true });
  } catch {
    return false;
  }
  showBar(true);
  return true;
}

/** Called by the login view (as ctx.signedIn) once the user is in.
 * @param {{csrf_token: string}} answer the log-in's reply */
async function signedInWith(answer) {
  setCsrf(answer.csrf_token);
  ctx.me = await api.get("/auth/me");
  showBar(true);
}

/** @param {boolean} visible */
function showBar(visible) {
  const bar = byId("bar");
  const me = ctx.me;
  bar.hidden = !visible;
  if (!visible || !me) return;
  byId("who").textContent = `${me.name} (${me.role})`;
  for (const link of bar.querySelectorAll("[data-role=admin]")) /** @type {HTMLElement} */ (link).hidden = me.role !== "admin";
  refreshController();
}

let shownState = null;                 // the controller state drawn, as JSON

async function refreshController() {
  const box = byId("controller");
  if (!ctx.me) return;
  try {
    const state = await api.get("/controller");
    const key = JSON.stringify([state.alive, state.down, state.active_session, state.stopped_by,
      state.drive_references]);
    if (key === shownState) return;    // unchanged: the Resume button (and its focus) stays
    shownState = key;
    let text = state.alive ? "Controller ready"
      : state.down ? `Controller down: ${state.down}` : "Controller off: no motion";
    box.className = "controller " + (state.alive ? "ok" : "off");
    if (state.active_session) {
      text = `Session ${state.active_session} moving`;
      box.className = "controller moving";
    }
    const parts = [h("span", {}, text)];
    if (state.stopped_by) {
      box.className = "controller latched";
      parts.splice(0, 1, h("span", {}, `Motion stopped: ${state.stopped_by}`),
        h("button", { type: "button", class: "quiet", onclick: resume }, "Resume motion"));
    }
    const shown = /** @type {HTMLDetailsElement | null} */ (document.getElementById("drive-references"));
    const open = shown?.open;
    const references = referencesPanel(state.drive_references);
    if (references) references.open = Boolean(open);        // a redraw keeps it as it was
    clear(box, [...parts, references]);
  } catch (error) {
    shownState = null;
    if (error.status !== 401) clear(box, h("span", {}, "Controller state unknown"));
  }
}

async function resume() {
  try {
    const reply = await api.post("/controller/resume");
    announce(reply.resumed ? "Motion may resume." : `Resume refused: ${reply.reason}`);
  } catch (error) {
    announce(plainRefusal(error.body, error.status));
  }
  refreshController();
}

async function globalStop(event) {
  const button = event.currentTarget;
  const status = byId("estop-status");
  button.setAttribute("aria-pressed", "true");
  try {
    await api.post("/estop", { reason: `global stop by ${ctx.me?.name ?? "the dashboard"}` });
    status.textContent = "All motion stopped.";
  } catch (error) {
    status.textContent = `Stop failed: ${plainRefusal(error.body, error.status)}`;
  }
  announce(status.textContent);
  button.removeAttribute("aria-pressed");
  refreshController();
}

byId("estop").addEventListener("click", globalStop);
byId("logout").addEventListener("click", async () => {
  try { await api.post("/auth/logout"); } catch { /* signed out either way */ }
  ctx.me = null;
  setCsrf(null);
  showBar(false);
  location.hash = "#/login";
});
window.addEventListener("hashchange", route);
setInterval(() => { if (!document.hidden) refreshController(); }, CONTROLLER_POLL_MS);
route();
