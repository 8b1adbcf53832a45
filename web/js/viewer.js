// @ts-check
// The live 3D view in an iframe: the API says where the viewer listens and gives the ticketed
// websocket path of the scene (a prescription's preview, a session live or replayed, the
// composer's posture).

import { api, query } from "./api.js";
import { h, notice } from "./dom.js";
import { withJointNames } from "./labels.js";

const TITLES = { preview: "3D preview of the planned motion", live: "Live 3D view of the arm",
  replay: "3D replay of the recorded session", posture: "3D view of the composed posture" };

/**
 * The host to reach the viewer by. The viewer's page renders WebGL on its own main thread; a
 * same-site iframe shares the dashboard's renderer process, and where WebGL is software-rendered
 * (no GPU) it then starves the dashboard's plots. On the console's own machine the loopback
 * has two names, 127.0.0.1 and localhost, which are different sites: using the other one puts
 * the 3D view in a process of its own.
 */
export function viewerHost(hostname) {
  if (hostname === "127.0.0.1") return "localhost";
  if (hostname === "localhost") return "127.0.0.1";
  return hostname.includes(":") ? `[${hostname}]` : hostname;
}

/** An element holding the viewer's iframe (or why there is none). */
export async function viewerFrame(mode, id) {
  const box = h("div", { class: "viewer", dataset: { mode } });
  let scene;
  try {
    scene = await api.get("/viewer/scene" + query({ mode, id }));
  } catch (error) {
    box.append(notice("info", error.status === 503
      ? "The 3D view is not running on this console." : `No 3D view: ${error.message}`));
    return box;
  }
  return sceneFrame(box, scene);
}

/** ``box`` holding the iframe of ``scene`` ({mode, port, path}, as the API answers). */
export function sceneFrame(box, scene) {
  const mode = scene.mode;
  const host = viewerHost(location.hostname);
  const origin = `${location.protocol}//${host}:${scene.port}`;
  const socket = `${location.protocol === "https:" ? "wss" : "ws"}://${host}:${scene.port}${scene.path}`;
  box.append(h("iframe", { class: "viewer-frame", title: TITLES[mode],
    src: `${origin}/?websocket=${encodeURIComponent(socket)}`, loading: "eager" }),
  h("p", { class: "hint" }, "Drag to turn the view, scroll to zoom. ",
    mode === "live" ? "Blue: the measured arm; green ghost: the commanded pose." : ""));
  return box;
}

/**
 * The composer's 3D view: the patient ``pid``'s arm on ``robotId`` in ``posture`` ({joint id:
 * anatomical deg}). Returns {el, follow(posture)}: ``follow`` sends a new pose with one request
 * in flight at a time; poses set meanwhile wait, and only the newest of them is sent.
 */
export async function postureView(pid, robotId, posture) {
  const box = h("div", { class: "viewer", dataset: { mode: "posture" } });
  let scene;
  try {
    scene = await api.post("/viewer/postures", { patient_id: Number(pid), robot: robotId, posture_deg: posture });
  } catch (error) {
    box.append(notice("info", error.status === 503 ? "The 3D view is not running on this console."
      : `No 3D view of the posture: ${withJointNames(error.body?.detail ?? error.message)}`));
    return { el: box, follow: () => {} };
  }
  const status = h("p", { class: "hint", id: "posture-status", role: "status" });
  sceneFrame(box, scene).append(status);
  let pending = null;
  let inFlight = false;
  async function follow(next) {
    pending = next;
    if (inFlight) return;
    inFlight = true;
    try {
      while (pending) {
        const sent = pending;
        pending = null;
        try {
          await api.put(`/viewer/postures/${scene.id}`, { posture_deg: sent });
          status.textContent = "";
        } catch (error) {
          status.textContent = `The 3D view keeps the last posture: ${withJointNames(error.body?.detail ?? error.message)}`;
        }
      }
    } finally {
      inFlight = false;
    }
  }
  return { el: box, follow };
}
