// @ts-check
// The controller panel's drive references: per incremental axis of this station, whether its
// position is referenced, how (a clinician-confirmed pose or homing) and when, or why not
// (GET /controller's drive_references: each axis's newest stored state).

import { h } from "./dom.js";
import { jointLabel } from "./labels.js";

const METHODS = { confirmed_pose: "confirmed pose", homing: "homing" };

/** A disclosure listing ``references`` (null when the station has none stored). */
export function referencesPanel(references) {
  if (!references || !references.length) return null;
  const done = references.filter((r) => r.referenced).length;
  return h("details", { class: "references", id: "drive-references" },
    h("summary", {}, `Drives: ${done} of ${references.length} axes referenced`),
    h("ul", {}, references.map(axisItem)));
}

function axisItem(r) {
  const axis = `${r.robot} · ${jointLabel(r.joint)} (node ${r.node_id})`;
  const when = new Date(r.at).toLocaleString();
  if (!r.referenced) {
    return h("li", { dataset: { joint: r.joint, referenced: "no" } }, `${axis}: not referenced`,
      r.reason ? ` — ${r.reason}` : "", ` (${when}); reference it before motion`);
  }
  const how = METHODS[r.method] ?? r.method;
  const method = r.homing_method === null || r.homing_method === undefined ? how : `${how} (method ${r.homing_method})`;
  return h("li", { dataset: { joint: r.joint, referenced: "yes" } },
    `${axis}: referenced (${method}) on ${when}`, r.by_whom ? `, by ${r.by_whom}` : "");
}
