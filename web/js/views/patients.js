// @ts-check
// Patients: search by name or MRN, the list, and registering a new patient.

import { api, query } from "../api.js";
import { busy, clear, field, h, notice } from "../dom.js";
import { plainRefusal } from "../labels.js";
import { patientFields, patientValues } from "../patient_form.js";

const SEARCH_DELAY_MS = 250;

/** @type {View} */
export async function render(main) {
  const results = h("div", { "aria-live": "polite" });
  const search = h("input", { type: "search", name: "q", placeholder: "Name or MRN",
    autocomplete: "off" });
  let timer = null;
  let controller = null;
  search.addEventListener("input", () => {
    clearTimeout(timer);
    timer = setTimeout(load, SEARCH_DELAY_MS);
  });
  const newForm = h("form", { onsubmit: create }, patientFields(), h("div", { id: "new-message" }),
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Register patient")));
  main.append(
    h("h1", {}, "Patients"),
    h("section", { "aria-labelledby": "search-title" },
      h("h2", { id: "search-title" }, "Find a patient"),
      field("Search", search, "Part of the name or of the medical record number"), results),
    h("section", { "aria-labelledby": "new-title" },
      h("details", {}, h("summary", { id: "new-title" }, "Register a new patient"), newForm)));
  await load();
  search.focus();

  async function load() {
    controller?.abort();
    controller = new AbortController();
    try {
      const page = await api.get("/patients" + query({ q: search.value.trim(), limit: 50 }),
        { signal: controller.signal });
      clear(results, table(page));
    } catch (error) {
      if (error.name !== "AbortError") clear(results, notice("error", plainRefusal(error.body, error.status)));
    }
  }

  async function create(event) {
    event.preventDefault();
    const message = newForm.querySelector("#new-message");
    try {
      const values = patientValues(newForm);
      const patient = await busy(newForm, () => api.post("/patients", values));
      location.hash = `#/patients/${patient.id}`;
    } catch (error) {
      clear(message, notice("error", plainRefusal(error.body, error.status)));
    }
  }

  return () => { clearTimeout(timer); controller?.abort(); };
}

function table(page) {
  if (!page.patients.length) return notice("info", "No patient matches.");
  return h("table", {},
    h("caption", { class: "visually-hidden" }, `${page.total} patients`),
    h("thead", {}, h("tr", {}, ["MRN", "Name", "Treated arm", "Birth date"].map((t) => h("th", { scope: "col" }, t)))),
    h("tbody", {}, page.patients.map((p) => h("tr", {},
      h("td", {}, p.mrn),
      h("td", {}, h("a", { href: `#/patients/${p.id}` }, p.name)),
      h("td", {}, p.side),
      h("td", {}, p.birth_date ?? "—")))),
    page.total > page.patients.length
      ? h("tfoot", {}, h("tr", {}, h("td", { colspan: 4 }, `${page.total - page.patients.length} more: refine the search`)))
      : null);
}
