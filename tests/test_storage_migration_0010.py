"""Migration 0010 (the interaction mode per sample) on a database recorded before it, on each
engine: its sample blocks keep their bytes and read as passive sessions (mode passive, the new
channels at their fill: assistance 1, commanded and patient torque NaN); blocks written after it
carry the mode and the new channels; the export has the old columns in their places."""

import json
import numpy as np
import pytest

from app.api.sample_export import table_names
from app.kinematics import load_robot
from app.motion.samples import MODES, SampleBlock
from app.storage import Storage
from app.storage import samples as sample_store
from tests.storage_fixtures import ENGINES, session_in_first_schema, storage_before

OLD_CHANNELS = ("q", "q_cmd", "qd", "qd_cmd", "tau_motor", "tau_interaction")
DOF, N = 6, 5


@pytest.fixture(params=ENGINES)
def before_0010(request, tmp_path) -> tuple[Storage, dict, np.ndarray]:
    """A database as every migration before 0010 left it, with a session's block of N samples
    in the old layout (six channels, no mode)."""
    storage = storage_before(request, tmp_path, request.param, 10)
    db = storage.connect()
    session = session_in_first_schema(db, mrn="OLD-10", status="completed")
    data = np.arange(len(OLD_CHANNELS) * N * DOF, dtype="<f8").reshape(len(OLD_CHANNELS), N,
                                                                       DOF)
    t_s = np.arange(N, dtype="<f8") * 0.01
    db.execute("INSERT INTO sample_blocks (session_id, k0, n, dof, t0_s, t1_s, channels, "
               "phases, t_s, phase, data) VALUES (?, 0, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
               (session["id"], N, DOF, 0.0, float(t_s[-1]), json.dumps(OLD_CHANNELS),
                json.dumps(["approach", "motion", "stop", "back_off"]), t_s.tobytes(),
                np.ones(N, np.uint8).tobytes(), data.tobytes()))
    if storage.engine == "sqlite":
        db.conn.commit()
    db.close()
    yield storage, session, data
    storage.close()


def test_old_blocks_read_as_passive_with_the_new_channels_at_their_fill(before_0010):
    storage, session, data = before_0010
    assert "0010_sample_modes" in storage.migrate()
    db = storage.connect()
    block = sample_store.read_samples(db, session["id"], DOF)
    assert block.n == N and set(block.mode_names()) == {"passive"}
    for i, name in enumerate(OLD_CHANNELS):
        assert np.array_equal(block.values[name], data[i])         # bit for bit
    assert (block.values["assistance"] == 1.0).all()
    assert np.isnan(block.values["tau_cmd"]).all() and np.isnan(block.values["tau_patient"]).all()
    [row] = list(sample_store.iter_samples(db, session["id"]))[:1]
    assert row["mode"] == "passive" and row["tau_cmd"] == [None] * DOF

    values = {name: np.full((3, DOF), 0.5) for name in block.values}
    new = SampleBlock(N, np.array([0.05, 0.06, 0.07]), np.ones(3, np.uint8), values,
                      mode=np.full(3, MODES.index("assist"), np.uint8))
    assert sample_store.append_blocks(db, session["id"], [new]) == 3
    both = sample_store.read_samples(db, session["id"], DOF)
    assert both.mode_names().tolist() == ["passive"] * N + ["assist"] * 3
    assert (both.values["assistance"][N:] == 0.5).all()
    db.close()


def test_the_export_keeps_the_old_columns_in_their_places_and_adds_the_new_ones():
    robot = load_robot("exo6")
    names = table_names(robot)
    old = ["k", "t_s", "phase"] + [f"{edge}[{j}]" for edge in (
        "q_deg", "q_cmd_deg", "qd_deg_s", "qd_cmd_deg_s", "tau_motor_nm", "tau_interaction_nm")
        for j in robot.joint_names]
    assert names[:len(old)] == old
    assert names[len(old):] == ([f"{edge}[{j}]" for edge in ("tau_cmd_nm", "assistance",
                                                             "tau_patient_nm")
                                 for j in robot.joint_names] + ["mode"])
