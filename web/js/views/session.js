// @ts-check
// A session: its status, the large Stop, the live joint plot (commanded vs measured) and the live
// 3D view while it runs; when it has ended, why, its metrics, its exports and the 3D replay.

import { api, exportLinks } from "../api.js";
import { anglePlot, assistancePlot, curveChart } from "../charts.js";
import { announce, clear, h } from "../dom.js";
import { FINAL, JOINT_COLOURS, STATUS, jointLabel, plainRefusal, withJointNames } from "../labels.js";
import { LiveStream } from "../live.js";
import { viewerFrame } from "../viewer.js";
import { metricsList } from "../history.js";
import { activeJoints, anatomicalFrom } from "../joints.js";

const RATE_WINDOW_MS = 2000;
const REPLAY_PLOT_HZ = 20;

/** @type {View} */
export async function render(main, [sid], ctx) {
  const { signal } = ctx;               // aborts when the page is left, even mid-render
  const get = (path) => api.get(path, { signal });
  let session = await get(`/sessions/${sid}`);
  const rx = await get(`/prescriptions/${session.prescription_id}`);
  const [robot, patient] = await Promise.all([get(`/robots/${rx.robot}`), get(`/patients/${rx.patient_id}`)]);
  const joints = robot.joints.map((j) => j.id);
  const toAnatomical = anatomicalFrom(robot);
  const active = activeJoints(rx.keyframes.map((k) => toAnatomical(k.q_deg)));
  const banner = h("div", { class: "status-banner", role: "status", "aria-live": "assertive", id: "session-status" });
  const stopButton = h("button", { type: "button", class: "stop", id: "stop", onclick: stop,
    "aria-keyshortcuts": "Escape" }, "STOP");
  const stopNote = h("p", { class: "hint" }, "Protective stop of this session (Esc). The global stop is at the top of every page.");
  const connection = h("p", { class: "connection", id: "connection", role: "status" });
  const plotBox = h("div", { class: "chart", id: "live-chart", role: "img",
    "aria-label": `Measured (solid) and commanded (dashed) angles of ${active.map((j) => jointLabel(joints[j])).join(", ")}` });
  const mode = session.metrics?.mode ?? rx.interaction?.mode ?? "passive";
  const assistBox = h("div", { class: "chart", id: "assist-chart", role: "img",
    "aria-label": `Assistance level of ${active.map((j) => jointLabel(joints[j])).join(", ")}, 0 to 1` });
  const viewBox = h("div");
  const endBox = h("div");
  main.append(
    h("h1", {}, `Session ${sid} · ${rx.exercise_name} · ${patient.name}`),
    h("p", {}, h("a", { href: `#/patients/${patient.id}` }, "Patient and session history"), " · ",
      h("a", { href: `#/prescriptions/${rx.id}` }, "The prescription")),
    banner, h("div", { class: "actions" }, stopButton), stopNote, connection,
    h("p", { id: "session-mode" }, "Interaction mode: ", h("strong", {}, mode)),
    h("div", { class: "columns" },
      h("section", { "aria-labelledby": "plot-title" }, h("h2", { id: "plot-title" }, "Joint angles: measured and commanded"), plotBox),
      h("section", { "aria-labelledby": "view-title" }, h("h2", { id: "view-title" }, "3D view"), viewBox)),
    h("section", { "aria-labelledby": "assist-title" }, h("h2", { id: "assist-title" }, "Assistance"),
      h("p", { class: "hint" }, "How much the robot guides each joint along the path: 1 is position control (passive, the approach, stops), the adapting level in assist, 0 in transparent and resist."),
      assistBox),
    endBox);
  showStatus(session.status, session.stop_reason);

  let plot = null;
  let assist = null;
  let stream = null;
  let rateTimer = null;
  let releaseRecorded = null;
  const arrivals = [];
  const onKey = (event) => { if (event.key === "Escape" && !stopButton.disabled) stop(); };
  signal.addEventListener("abort", release, { once: true });
  if (FINAL.has(session.status)) {
    await ended(session);
  } else {
    const frame = await viewerFrame("live", sid);
    if (signal.aborted) return release;            // left while the 3D view was asked for
    viewBox.append(frame);
    plot = anglePlot(plotBox, { joints, active, toAnatomical });
    assist = assistancePlot(assistBox, { joints, active });
    stream = new LiveStream(sid, { onMessage, onState });
    stream.start();
    document.addEventListener("keydown", onKey);
    stopButton.focus();
  }

  function onMessage(message) {
    if (message.q_deg) {
      plot.push(message);
      if (message.assistance) assist.push(message);
      const now = performance.now();
      arrivals.push(now);
      while (arrivals.length && now - arrivals[0] > RATE_WINDOW_MS) arrivals.shift();
    }
    // An ended session stays ended: a message sent before the end and delivered after it (a
    // backlog, a reconnect) never turns the banner back to Moving.
    if (message.status && message.status !== session.status && !FINAL.has(session.status)) {
      session = { ...session, status: message.status, stop_reason: message.stop_reason ?? session.stop_reason };
      showStatus(session.status, session.stop_reason);
    }
  }

  function onState(state) {
    connection.className = state === "reconnecting" ? "connection lost" : "connection";
    connection.textContent = {
      connecting: "Connecting to the live data…", live: "Live data connected.",
      reconnecting: "Live data lost: reconnecting… (the arm keeps its safety limits; Stop still works)",
      ended: "The session has ended.",
    }[state];
    connection.dataset.state = state;
    if (state === "live") rateTimer ??= setInterval(showRate, 1000);
    if (state === "ended") {
      clearInterval(rateTimer);
      get(`/sessions/${sid}`).then(ended, (error) => { if (error.name !== "AbortError") throw error; });
    }
  }

  function showRate() {
    if (connection.dataset.state !== "live" || arrivals.length < 2) return;
    const rate = (arrivals.length - 1) / ((arrivals.at(-1) - arrivals[0]) / 1000);
    connection.textContent = `Live data: ${rate.toFixed(0)} samples/s.`;
  }

  function showStatus(status, reason) {
    banner.className = `status-banner ${status}`;
    clear(banner, STATUS[status] || status, reason ? h("div", { class: "reason" }, `Reason: ${withJointNames(reason)}`) : null);
    banner.dataset.status = status;
    stopButton.disabled = FINAL.has(status);
  }

  async function stop() {
    stopButton.textContent = "STOPPING…";
    try {
      await api.post(`/sessions/${sid}/stop`, { reason: `Stop pressed on the dashboard by ${ctx.me?.name}` });
      announce("Stop sent.");
      confirmStopped();
    } catch (error) {
      announce(`Stop failed: ${plainRefusal(error.body, error.status)}. Use STOP ALL MOTION.`);
      stopButton.textContent = "STOP";
    }
  }

  // The live stream says when the session ends; the stored status says it too, so a stream
  // that is slow or reconnecting never leaves the clinician unsure whether the arm stopped.
  async function confirmStopped() {
    for (let i = 0; i < 40 && !FINAL.has(session.status); i += 1) {
      await new Promise((resolve) => { setTimeout(resolve, 250); });
      try {
        if (signal.aborted) return;
        const stored = await get(`/sessions/${sid}`);
        if (FINAL.has(stored.status) && !FINAL.has(session.status)) {
          session = { ...session, status: stored.status, stop_reason: stored.stop_reason };
          showStatus(session.status, session.stop_reason);
        }
      } catch { /* the stream or the next try tells */ }
    }
  }

  async function ended(final) {
    // The stream's last message can come before the store has the end (it is committed a
    // moment later): read it again rather than show an ended session as Moving.
    for (let i = 0; i < 30 && !FINAL.has(final.status) && FINAL.has(session.status); i += 1) {
      await new Promise((resolve) => { setTimeout(resolve, 100); });
      if (signal.aborted) return;
      final = await get(`/sessions/${sid}`);
    }
    session = final;
    ctx.refreshController();
    showStatus(final.status, final.stop_reason);
    stopButton.textContent = "STOP";
    const links = exportLinks(sid);
    clear(endBox, h("section", { "aria-labelledby": "results-title" }, h("h2", { id: "results-title" }, "Results"),
      metricsList(final.metrics),
      final.events?.length ? h("div", {}, h("h3", {}, "Safety events"),
        h("ul", {}, final.events.map((e) => h("li", {}, withJointNames(e.message))))) : null,
      h("div", { class: "actions" },
        h("a", { class: "button quiet", href: links.csv, download: "" }, "Samples (CSV)"),
        h("a", { class: "button quiet", href: links.json, target: "_blank", rel: "noopener" }, "Samples (JSON)"),
        h("a", { class: "button quiet", href: links.report, target: "_blank", rel: "noopener" }, "Report (PDF)"),
        h("a", { class: "button", href: `#/patients/${patient.id}`, id: "history-link" }, "Session history"))));
    const frame = await viewerFrame("replay", sid);
    if (signal.aborted) return;
    clear(viewBox, frame);
    if (final.samples) await recordedPlot();
  }

  async function recordedPlot() {
    const samples = await get(`/sessions/${sid}/samples`);
    if (signal.aborted) return;
    plot?.destroy();
    plot = null;
    assist?.destroy();
    assist = null;
    clear(plotBox);
    clear(assistBox);
    const step = Math.max(1, Math.round(samples.t_s.length / Math.max(1, samples.t_s.at(-1) - samples.t_s[0]) / REPLAY_PLOT_HZ));
    const pick = (rows) => rows.filter((_, i) => i % step === 0);
    const measured = pick(samples.q_deg).map(toAnatomical);
    const commanded = pick(samples.q_cmd_deg).map(toAnatomical);
    const series = active.flatMap((j, k) => [
      { label: `${jointLabel(joints[j])} measured`, colour: colourOf(k), values: measured.map((r) => r[j]) },
      { label: `${jointLabel(joints[j])} commanded`, colour: colourOf(k), dash: [8, 6], values: commanded.map((r) => r[j]) }]);
    const angles = curveChart(plotBox, { t: pick(samples.t_s), series, yLabel: "anatomical angle (°)" });
    const levels = pick(samples.assistance ?? []);
    const assisted = levels.length ? curveChart(assistBox, { t: pick(samples.t_s), yLabel: "assistance (0 to 1)",
      series: active.map((j, k) => ({ label: `${jointLabel(joints[j])} assistance`, colour: colourOf(k), values: levels.map((r) => r[j]) })) }) : null;
    releaseRecorded = () => { angles(); assisted?.(); };
  }

  /** Leaving the page: the live stream closed, the key handler removed, the plots freed. */
  function release() {
    stream?.stop();
    stream = null;
    plot?.destroy();
    plot = null;
    assist?.destroy();
    assist = null;
    releaseRecorded?.();
    releaseRecorded = null;
    clearInterval(rateTimer);
    document.removeEventListener("keydown", onKey);
  }

  return release;
}

const colourOf = (k) => JOINT_COLOURS[k % JOINT_COLOURS.length];
