// @ts-check
// A session's live stream (WS /api/v1/sessions/{sid}/live): JSON messages {t_s, phase, mode,
// q_deg, q_cmd_deg, assistance, tau_cmd_nm, tau_interaction_nm, status} while it runs, then its
// final status. When the connection drops or goes
// silent, it reconnects with back-off, asking the REST API first whether the session has ended.

import { api } from "./api.js";
import { FINAL } from "./labels.js";

const SILENT_MS = 3000;
const BACKOFF_MS = [250, 500, 1000, 2000, 4000];

export class LiveStream {
  /**
   * @param {number | string} sid
   * @param {object} handlers
   * @param {(message: any) => void} handlers.onMessage each JSON message as it comes
   * @param {(state: "connecting" | "live" | "reconnecting" | "ended", detail?: any) => void} handlers.onState
   */
  constructor(sid, { onMessage, onState }) {
    this.sid = sid;
    this.onMessage = onMessage;
    this.onState = onState;
    /** @type {WebSocket | undefined} */
    this.ws = undefined;
    /** @type {ReturnType<typeof setTimeout> | undefined} */
    this.silence = undefined;
    /** @type {ReturnType<typeof setTimeout> | undefined} */
    this.timer = undefined;
    this.attempt = 0;
    this.closed = false;
    this.messages = 0;
  }

  start() {
    this.onState("connecting");
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const ws = new WebSocket(`${scheme}://${location.host}/api/v1/sessions/${this.sid}/live`);
    this.ws = ws;
    ws.onopen = () => { this.attempt = 0; this.onState("live"); this.watch(); };
    ws.onmessage = (event) => {
      this.watch();
      const message = JSON.parse(event.data);
      this.messages += 1;
      this.onMessage(message);
      if (FINAL.has(message.status)) this.finish(message);
    };
    ws.onclose = () => { if (!this.closed) this.retry(); };
  }

  watch() {
    clearTimeout(this.silence);
    this.silence = setTimeout(() => this.ws?.close(), SILENT_MS);
  }

  async retry() {
    clearTimeout(this.silence);
    this.onState("reconnecting");
    const wait = BACKOFF_MS[Math.min(this.attempt, BACKOFF_MS.length - 1)];
    this.attempt += 1;
    await new Promise((resolve) => { this.timer = setTimeout(resolve, wait); });
    if (this.closed) return;
    try {
      const session = await api.get(`/sessions/${this.sid}`);
      if (FINAL.has(session.status)) {
        this.onMessage({ status: session.status, stop_reason: session.stop_reason });
        this.finish(session);
        return;
      }
    } catch (error) {
      if (error.status === 401) { this.stop(); return; }
    }
    if (!this.closed) this.start();
  }

  finish(message) {
    this.stop();
    this.onState("ended", message);
  }

  /** Stop listening (leaving the page, or the session has ended). */
  stop() {
    this.closed = true;
    clearTimeout(this.silence);
    clearTimeout(this.timer);
    if (this.ws && this.ws.readyState <= 1) this.ws.close();
  }
}
