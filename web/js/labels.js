// @ts-check
// Words for ids: joints, statuses, and an API refusal said plainly.

export const JOINTS = {
  shoulder_abduction: "Shoulder abduction (plane of elevation)",
  shoulder_flexion: "Shoulder flexion",
  shoulder_rotation: "Shoulder internal rotation",
  elbow_flexion: "Elbow flexion",
  forearm_rotation: "Forearm pronation",
  wrist_flexion: "Wrist flexion",
  wrist_deviation: "Wrist radial deviation",
  humerus_twist: "Humerus twist (internal rotation from neutral, any elevation)",
};

export const jointLabel = (id) => JOINTS[id] || String(id).replaceAll("_", " ");

// Okabe-Ito colours: distinguishable with the common colour-vision deficiencies.
export const JOINT_COLOURS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9",
  "#000000"];

export const STATUS = {
  pending: "Preparing (rehearsal on the twin)",
  running: "Moving",
  completed: "Completed",
  stopped: "Stopped",
  aborted: "Aborted",
  interrupted: "Interrupted",
};

export const FINAL = new Set(["completed", "stopped", "aborted", "interrupted"]);

const ROBOTS = { exo6: "exo6 (cable-driven, 6 joints)", exo7: "exo7 (7 joints)" };
export const robotLabel = (id) => ROBOTS[id] || id;

/** Joint ids inside a message, replaced by their names. */
export function withJointNames(text) {
  let out = String(text ?? "");
  for (const [id, label] of Object.entries(JOINTS)) out = out.replaceAll(id, label.toLowerCase());
  return out;
}

/**
 * What a refused request means, in plain words. body: the API's error body
 * ({detail, field, value, allowed, t_s, quantity}).
 */
export function plainRefusal(body, status) {
  const b = body || {};
  if (status === 422 && b.t_s !== undefined && b.field in JOINTS) {
    const joint = jointLabel(b.field).toLowerCase();
    if (b.quantity === "twist") {
      return `The planned motion is refused: the upper arm would twist to ` +
        `${Number(b.value).toFixed(1)}° (internal positive) ${Number(b.t_s).toFixed(1)} s into ` +
        `the exercise, beyond the allowed ${b.allowed}. Change the held posture or the range of ` +
        "the shoulder joints, or narrow the exercise.";
    }
    if (b.quantity === "velocity" || b.quantity === "acceleration") {
      return `The planned motion is refused: ${joint} would move too fast (${b.quantity} ` +
        `${Number(b.value).toFixed(1)}, allowed ${b.allowed}) ${Number(b.t_s).toFixed(1)} s ` +
        "into the exercise. Raise the speed limits in the range of motion, or give the exercise " +
        "more time.";
    }
    const range = String(b.allowed).match(/(-?\d+(?:\.\d+)?)\.\.(-?\d+(?:\.\d+)?)/);
    const allowed = range ? `${Number(range[1]).toFixed(1)}° to ${Number(range[2]).toFixed(1)}°`
      : b.allowed;
    return `The planned motion is refused: ${joint} would reach ${Number(b.value).toFixed(1)}° ` +
      `${Number(b.t_s).toFixed(1)} s into the exercise, but this patient's range allows ` +
      `${allowed}. Widen the range of motion if that is safe, use a smaller part of the range, ` +
      "or fit the exercise into it.";
  }
  if (status === 422 && b.field && b.allowed) {
    return `${withJointNames(b.field).replaceAll("_", " ")}: ${withJointNames(b.allowed)}. ` +
      `(${withJointNames(b.detail)})`;
  }
  if (status === 403) return `Not allowed: ${b.detail}`;
  if (status === 409) return `Not now: ${withJointNames(b.detail)}`;
  if (status === 503) return `Motion is not available: ${b.detail}`;
  return withJointNames(b.detail || "The console refused the request.");
}
