// @ts-check
// What the planner changed, said to a clinician: one sentence in clinical words, with the
// planner's own technical text (angles, scale factors, caps) behind a disclosure.

import { h } from "./dom.js";
import { jointLabel, withJointNames } from "./labels.js";

/** The planner's adjustment texts (app/trajectory/planner.py, fit.py) by their prefix.
 * @type {[RegExp, (match: RegExpMatchArray) => string][]} */
const CLINICAL = [
  [/^fit: every joint already within/,
    () => "Every posture was already inside this patient's range: nothing was moved."],
  [/^fit: (\w+) keyframes .*\((scaled|shifted)/,
    (m) => `${jointLabel(m[1])}: the postures were ${m[2] === "scaled" ? "narrowed" : "moved"} to fit inside this patient's range.`],
  [/^warm-up: /,
    () => "The first repetitions stop short of the full range (a warm-up); the rest use all of it."],
  [/^approach: /,
    () => "The arm first moves from where it is now to the exercise's starting posture."],
  [/^time scaling: /,
    () => "The movements are slower than the exercise's default, to stay within this patient's speed limits."],
  [/^held: (\w+) at (-?[\d.]+) deg/,
    (m) => `${jointLabel(m[1])} is held at ${m[2]}°, the angle nearest to the exercise's posture that this patient's range allows.`],
  [/^ik fallback: /,
    () => "A posture could not be reached exactly with this arm; the closest reachable one is used."],
];

/** One adjustment as a list item: the clinical sentence, and "Details" with the planner's text.
 * An adjustment the table does not know is shown as the planner wrote it.
 * @param {string} text */
export function adjustmentItem(text) {
  for (const [pattern, say] of CLINICAL) {
    const match = text.match(pattern);
    if (match) {
      return h("li", {}, say(match), " ",
        h("details", { class: "technical" }, h("summary", {}, "Details"),
          h("span", { class: "detail" }, withJointNames(text))));
    }
  }
  return h("li", {}, withJointNames(text));
}
