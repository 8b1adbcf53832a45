// @ts-check
// The live 3D view in an iframe: the API says where the viewer listens and gives the ticketed
// websocket path of the scene (a prescription's preview, a session live or replayed).

import { api, query } from "./api.js";
import { h, notice } from "./dom.js";

const TITLES = { preview: "3D preview of the planned motion", live: "Live 3D view of the arm",
  replay: "3D replay of the recorded session" };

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
  const host = viewerHost(location.hostname);
  const origin = `${location.protocol}//${host}:${scene.port}`;
  const socket = `${location.protocol === "https:" ? "wss" : "ws"}://${host}:${scene.port}${scene.path}`;
  box.append(h("iframe", { class: "viewer-frame", title: TITLES[mode],
    src: `${origin}/?websocket=${encodeURIComponent(socket)}`, loading: "eager" }),
  h("p", { class: "hint" }, "Drag to turn the view, scroll to zoom. ",
    mode === "live" ? "Blue: the measured arm; green ghost: the commanded pose." : ""));
  return box;
}
