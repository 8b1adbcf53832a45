"""Every benchmark suite module by its name in :data:`app.bench.SUITE_NAMES`; imported only by
``rehab bench`` when it runs, so that the command line starts without them."""

from app.bench import (accuracy, api, control, drives, interaction, kinematics, mocap,
                       recording, reports, session_start, trajectory, twin)

SUITES = {"kinematics": kinematics, "accuracy": accuracy, "trajectory": trajectory,
          "twin": twin, "api": api, "control": control, "reports": reports, "drives": drives,
          "recording": recording, "mocap": mocap, "sessions": session_start,
          "interaction": interaction}
