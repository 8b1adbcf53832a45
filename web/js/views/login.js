// @ts-check
// Sign in: username and password; the console sets its session cookie and gives a CSRF token.

import { request } from "../api.js";
import { busy, field, formValues, h, notice } from "../dom.js";

/** @type {ImmediateView} */
export function render(main, params, ctx) {
  if (ctx.me) {
    location.hash = "#/patients";
    return;
  }
  const message = h("div");
  const form = h("form", { class: "panel", onsubmit: submit, "aria-labelledby": "login-title" },
    h("h1", { id: "login-title" }, "Sign in to the rehab console"),
    field("User name", h("input", { name: "username", autocomplete: "username", required: true })),
    field("Password", h("input", { name: "password", type: "password",
      autocomplete: "current-password", required: true })),
    message,
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Sign in")));
  main.append(h("div", { style: "max-width: 560px; margin: 40px auto" }, form));
  form.elements.username.focus();

  async function submit(event) {
    event.preventDefault();
    message.replaceChildren();
    try {
      const values = formValues(form);
      const answer = await busy(form, () => request("POST", "/auth/login", values,
        { quiet401: true }));
      await ctx.signedIn(answer);
      location.hash = "#/patients";
    } catch (error) {
      const text = error.status === 401 ? "Wrong user name or password."
        : error.body?.detail || "Signing in failed.";
      message.replaceChildren(notice("error", text));
      form.elements.password.select();
    }
  }
}
