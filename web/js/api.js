// @ts-check
// The console's REST API, as the signed-in user: the session cookie travels by itself (HttpOnly),
// the CSRF token from the log-in goes in X-CSRF-Token on every write. Errors become ApiError,
// whose .body is the API's {detail, field, value, allowed, t_s, ...}.

const BASE = "/api/v1";
const CSRF_KEY = "rehab.csrf";
const WRITES = new Set(["POST", "PUT", "PATCH", "DELETE"]);
/** @type {(error: ApiError) => void} */
let unauthorisedHandler = () => {};

export class ApiError extends Error {
  /** @param {number} status the HTTP status, 0 when the console did not answer
   *  @param {any} body the API's JSON answer (any JSON: an error body names what it can) */
  constructor(status, body) {
    super(typeof body?.detail === "string" ? body.detail : `request failed (${status})`);
    this.status = status;
    this.body = body || {};
  }
}

export function setCsrf(token) {
  if (token) sessionStorage.setItem(CSRF_KEY, token);
  else sessionStorage.removeItem(CSRF_KEY);
}

export function hasCsrf() {
  return Boolean(sessionStorage.getItem(CSRF_KEY));
}

/** Called with the ApiError when the console answers 401 (signed out, or the session expired). */
export function onUnauthorised(handler) {
  unauthorisedHandler = handler;
}

/**
 * @typedef {object} RequestOptions
 * @property {AbortSignal} [signal] aborts the fetch (leaving the page)
 * @property {boolean} [quiet401] a 401 is the caller's to handle, not the sign-out handler's
 */

/** @param {string} method @param {string} path @param {unknown} [body]
 *  @param {RequestOptions} [options] */
export async function request(method, path, body, { signal, quiet401 = false } = {}) {
  /** @type {Record<string, string>} */
  const headers = { Accept: "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (WRITES.has(method)) headers["X-CSRF-Token"] = sessionStorage.getItem(CSRF_KEY) || "";
  let response;
  try {
    response = await fetch(BASE + path, {
      method, headers, signal, credentials: "same-origin",
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (error) {
    if (error.name === "AbortError") throw error;
    throw new ApiError(0, { detail: "The console did not answer. Check the network and try again." });
  }
  const text = await response.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = { detail: text };
  }
  if (!response.ok) {
    const error = new ApiError(response.status, data);
    if (response.status === 401 && !quiet401) unauthorisedHandler(error);
    throw error;
  }
  return data;
}

/** A multipart upload (a FormData: a file and its fields) as the signed-in user. */
export async function upload(path, form) {
  const response = await fetch(BASE + path, {
    method: "POST", credentials: "same-origin", body: form,
    headers: { Accept: "application/json", "X-CSRF-Token": sessionStorage.getItem(CSRF_KEY) || "" },
  });
  const text = await response.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = { detail: text }; }
  if (!response.ok) throw new ApiError(response.status, data);
  return data;
}

export const api = {
  get: (path, options) => request("GET", path, undefined, options),
  post: (path, body = {}, options) => request("POST", path, body, options),
  put: (path, body, options) => request("PUT", path, body, options),
  patch: (path, body, options) => request("PATCH", path, body, options),
  del: (path, options) => request("DELETE", path, undefined, options),
};

/** A query string from an object, leaving out empty values. */
export function query(params) {
  const pairs = Object.entries(params).filter(([, v]) => v !== undefined && v !== null && v !== "");
  return pairs.length ? "?" + new URLSearchParams(pairs).toString() : "";
}

export const exportLinks = (sid) => ({
  csv: `${BASE}/sessions/${sid}/samples?format=csv`,
  json: `${BASE}/sessions/${sid}/samples?format=json`,
  report: `${BASE}/sessions/${sid}/report.pdf`,
});
