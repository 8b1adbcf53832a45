"""1000 randomized interactive runs on the exo6 twin against a narrow ROM (shoulder and elbow
flexion 40-80°): every mode, a random capacity and a patient aiming up to 30° past the
keyframes; on the recorded samples no joint ever leaves the commanded range by more than 2°.
A seeded loop (the same 1000 runs every time), each a short single-joint stroke to the range's
edge so the whole stays under a minute on the fast dry-run twin."""

from __future__ import annotations

import numpy as np

from interaction_runs import NARROW_ROM, InteractiveRig, rom_excursion_deg

RUNS = 1000
MODES = ("passive", "transparent", "assist", "resist")


def test_a_thousand_randomized_interactive_runs_never_leave_a_narrow_rom_by_2_deg():
    rig, rng = InteractiveRig(), np.random.default_rng(18)
    worst, at_wall, statuses = 0.0, 0, {}
    for i in range(RUNS):
        mode = MODES[i % len(MODES)]
        run = rig.run(str(rng.choice(["elbow_flexion", "shoulder_flexion"])), mode=mode,
                      capacity=float(rng.uniform(0.0, 1.0)),
                      overshoot_deg=float(rng.uniform(0.0, 30.0)), rom=NARROW_ROM,
                      duration_s=float(rng.choice([1.5, 2.0])), repetitions=1, hold_s=0.1,
                      fraction=float(rng.choice([0.8, 1.0])), max_velocity_deg_s=40.0)
        excursion = rom_excursion_deg(run)
        assert excursion <= 2.0, (i, mode, excursion, run["stop_reason"])
        worst = max(worst, excursion)
        reached = run["rom_achieved_deg"]
        at_wall += any(lo <= 40.5 or hi >= 79.5 for lo, hi in
                       (reached["shoulder_flexion"], reached["elbow_flexion"]))
        statuses[run["status"]] = statuses.get(run["status"], 0) + 1
    # the runs did test the walls: many reached the range's edge, and some ran to completion
    assert at_wall >= RUNS // 4, at_wall
    assert statuses.get("completed", 0) >= RUNS // 10, statuses
