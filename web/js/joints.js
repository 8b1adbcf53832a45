// @ts-check
// Joint angles as the views show them: which joints an exercise moves, and the robot's mapping
// from joint coordinates to anatomical degrees (GET /robots/{robot}).

const ACTIVE_MIN_DEG = 1;

/** Indices of the joints whose angle changes by more than ACTIVE_MIN_DEG over rows (n, dof). */
export function activeJoints(rows) {
  if (!rows.length) return [];
  return rows[0].map((_, j) => j).filter((j) => {
    const values = rows.map((r) => r[j]);
    return Math.max(...values) - Math.min(...values) > ACTIVE_MIN_DEG;
  });
}

/** q_deg (dof,) in joint coordinates -> anatomical degrees, by the robot's mapping. */
export const anatomicalFrom = (robot) => (q) =>
  q.map((v, j) => robot.joints[j].anatomical_offset_deg + robot.joints[j].anatomical_sign * v);
