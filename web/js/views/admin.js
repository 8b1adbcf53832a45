// @ts-check
// Administration (admin role): users (add, role, disable, new password) and API tokens for
// hospital systems (issue: the secret is shown once; revoke).

import { api } from "../api.js";
import { busy, clear, field, formValues, h, notice, select, when } from "../dom.js";
import { plainRefusal } from "../labels.js";

const ROLES = [["clinician", "Clinician"], ["viewer", "Viewer (read only)"], ["admin", "Administrator"]];
const SCOPES = [["read", "read"], ["write", "write (and read)"], ["fhir", "fhir"]];

/** @type {View} */
export async function render(main, [page], ctx) {
  if (ctx.me?.role !== "admin") {
    main.append(notice("error", "Administration needs the admin role."));
    return;
  }
  main.append(h("h1", {}, page === "users" ? "Users" : "API tokens"),
    h("p", {}, h("a", { href: "#/admin/users" }, "Users"), " · ", h("a", { href: "#/admin/tokens" }, "API tokens")));
  const list = h("div", { "aria-live": "polite" });
  const message = h("div");
  if (page === "users") {
    main.append(h("section", {}, h("h2", {}, "Every user"), list), h("section", {}, h("h2", {}, "Add a user"), userForm()));
    await showUsers();
  } else {
    main.append(h("section", {}, h("h2", {}, "Every token"), list), h("section", {}, h("h2", {}, "Issue a token"), tokenForm()));
    await showTokens();
  }

  async function act(work, done) {
    clear(message);
    try {
      await work();
      await done();
    } catch (error) {
      clear(message, notice("error", plainRefusal(error.body, error.status)));
    }
  }

  async function showUsers() {
    const { users } = await api.get("/users");
    clear(list, message, h("table", {},
      h("thead", {}, h("tr", {}, ["User", "Role", "State", "Added", "Actions"].map((t) => h("th", { scope: "col" }, t)))),
      h("tbody", {}, users.map((u) => {
        const role = select("role", ROLES, u.role);
        role.setAttribute("aria-label", `Role of ${u.username}`);
        role.addEventListener("change", () => act(() => api.patch(`/users/${u.id}`, { role: role.value }), showUsers));
        const toggle = () => act(() => api.patch(`/users/${u.id}`, { disabled: !u.disabled }), showUsers);
        const password = async () => {
          const value = prompt(`New password for ${u.username} (at least the minimum length):`);
          if (value) await act(() => api.patch(`/users/${u.id}`, { password: value }), showUsers);
        };
        return h("tr", {}, h("td", {}, u.username), h("td", {}, role), h("td", {}, u.disabled ? "disabled" : "active"),
          h("td", {}, when(u.created_at)),
          h("td", { class: "actions" }, h("button", { type: "button", class: "quiet", onclick: toggle },
            u.disabled ? `Enable ${u.username}` : `Disable ${u.username}`),
          h("button", { type: "button", class: "quiet", onclick: password }, "New password")));
      }))));
  }

  function userForm() {
    const form = h("form", { onsubmit: (event) => {
      event.preventDefault();
      const values = formValues(form);
      busy(form, () => act(() => api.post("/users", values), async () => { form.reset(); await showUsers(); }));
    } },
    h("div", { class: "form-grid" },
      field("User name", h("input", { name: "username", required: true, autocomplete: "off" })),
      field("Password", h("input", { name: "password", type: "password", required: true, autocomplete: "new-password" })),
      field("Role", select("role", ROLES, "clinician"))),
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Add the user")));
    return form;
  }

  async function showTokens() {
    const { tokens } = await api.get("/tokens");
    clear(list, message, h("table", {},
      h("thead", {}, h("tr", {}, ["Name", "Scopes", "Issued", "Revoked", ""].map((t) => h("th", { scope: "col" }, t)))),
      h("tbody", {}, tokens.map((t) => h("tr", {}, h("td", {}, t.name), h("td", {}, t.scopes.join(", ")),
        h("td", {}, `${when(t.created_at)} by ${t.created_by}`), h("td", {}, t.revoked_at ? when(t.revoked_at) : "—"),
        h("td", {}, t.revoked_at ? "" : h("button", { type: "button", class: "quiet",
          onclick: () => confirm(`Revoke the token ${t.name}? Systems using it lose access.`)
            && act(() => api.del(`/tokens/${t.id}`), showTokens) }, `Revoke ${t.name}`)))))));
  }

  function tokenForm() {
    const secret = h("div");
    const form = h("form", { onsubmit: async (event) => {
      event.preventDefault();
      const scopes = [...form.querySelectorAll("input[name=scope]:checked")].map((c) => c.value);
      await busy(form, () => act(async () => {
        const issued = await api.post("/tokens", { name: form.elements.name.value, scopes });
        clear(secret, notice("ok", h("p", {}, `The token for ${issued.name}: copy it now, it is not shown again.`),
          h("output", { class: "secret", id: "token-secret" }, issued.token)));
      }, showTokens));
    } },
    field("What it is for", h("input", { name: "name", required: true, placeholder: "e.g. ehr" })),
    h("fieldset", {}, h("legend", {}, "Scopes"), SCOPES.map(([value, text]) =>
      h("label", { style: "margin-right: 18px" }, h("input", { type: "checkbox", name: "scope", value, checked: value === "read" }), ` ${text}`))),
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Issue the token")), secret);
    return form;
  }
}
