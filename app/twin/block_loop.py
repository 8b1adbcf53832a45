"""The twin's fast-mode block of control periods as one compiled loop over MuJoCo's C API.

In the dry run the Python around the physics cost more than the physics: per tick two bound
calls for the split step and a dozen array copies, besides the arm's dynamics.
:meth:`BlockLoop.run` does that work in one call per block: per set-point row it takes the
sample (time, q, qd, motor torque, the patient's applied torque, the last step's acceleration),
writes the set-point into ``ctrl`` and runs the period's physics steps (``mj_step1``,
``mj_step2``, then the patient's spastic and end-range torque into ``qfrc_applied`` for the
next step). These are the C functions the Python bindings call on the tick-by-tick path, in the
same order on the same inputs, and the patient's torque is the same arithmetic as
:meth:`PatientTorque.nonlinear_torque`, so a block's samples are those of the tick-by-tick path
bit for bit (tested); the driver then runs the arm's RNE (:mod:`app.twin.arm_rne`) over the
block's rows at once.

The loop is compiled by numba (nopython, cached on disk; compiling it once takes a few seconds,
loading the cache well under one). MuJoCo's functions are bound by symbol from the library the
bindings loaded, so the model and data are the bindings' own (``_address``); pointers are passed
as integers, which the C calling convention of every platform MuJoCo ships for passes alike.
The compiled loop keeps the GIL, as the split step through the bindings does.
"""

from __future__ import annotations

from pathlib import Path

import llvmlite.binding as llvm
import mujoco
import numba
import numpy as np
from numba import types

from app.motion.interaction import robot_torque
from app.twin.active_patient import STATE_SIZE, voluntary_torque


def _libmujoco() -> str:
    """The MuJoCo library inside the ``mujoco`` package (the one its bindings loaded)."""
    here = Path(mujoco.__file__).parent
    found = sorted(p for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
                   for p in here.glob(pattern))
    if not found:
        raise ImportError(f"no MuJoCo library in {here}: the twin's block loop needs it")
    return str(found[0])


llvm.load_library_permanently(_libmujoco())
_ptr, _void = types.intp, types.void
_mj_step1 = types.ExternalFunction("mj_step1", _void(_ptr, _ptr))
_mj_step2 = types.ExternalFunction("mj_step2", _void(_ptr, _ptr))
_mj_getState = types.ExternalFunction("mj_getState", _void(_ptr, _ptr, _ptr, types.intc))

_TIME = int(mujoco.mjtState.mjSTATE_TIME)
_BAD = np.array([int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQVEL),
                 int(mujoco.mjtWarning.mjWARN_BADQACC)], dtype=np.int64)
_F8 = 8                     # bytes of a float64: sample i of the (k,) time buffer by address

# Signatures given, so the loop is compiled (or loaded from the cache) at import, never inside a
# run, where the first call's compile would stall the control loop for seconds.
_vec, _mat = types.float64[::1], types.float64[:, ::1]
_PATIENT_SIG = _void(_mat, _vec, _vec, _vec)
_RUN_SIG = types.Tuple((types.intp, types.boolean))(
    _ptr, _ptr, _mat, types.intp, types.intp, types.intp, types.boolean,
    types.UniTuple(_vec, 6), types.Array(types.int32, 1, "A"), types.int64[::1], _mat,
    types.boolean, _mat, _vec, types.boolean, _mat, _mat, _mat, _vec,
    _vec, _mat, _mat, _mat, _mat, _mat)

# The columns of a patient tone table (PatientTorque.table()), one row per joint with terms.
TONE_COLUMNS = ("joint", "catch_rad_s", "gain_up", "gain_down", "q_lo", "q_hi", "k_end")


@numba.njit(_PATIENT_SIG, cache=True)
def _patient_torque(tone, qpos, qvel, applied):       # pragma: no cover - compiled
    # PatientTorque.nonlinear_torque, expression for expression.
    for r in range(tone.shape[0]):
        i = int(tone[r, 0])
        catch, gain_up, gain_down = tone[r, 1], tone[r, 2], tone[r, 3]
        q_lo, q_hi, k_end = tone[r, 4], tone[r, 5], tone[r, 6]
        v, x = qvel[i], qpos[i]
        tau = 0.0
        if v > catch:
            tau = gain_up * (catch - v)
        elif v < -catch:
            tau = gain_down * (-catch - v)
        if x < q_lo:
            tau += k_end * (q_lo - x)
        elif x > q_hi:
            tau += k_end * (q_hi - x)
        applied[i] = tau


@numba.njit(_RUN_SIG, cache=True)
def _run(m, d, set_points, steps, first, stop, advance, views, warnings, bad, tone,
         interaction, law, motor, active, intent, joints, ring, pstate,
         t, q_m, qd_m, tau_m, applied_m, qacc_m):             # pragma: no cover - compiled
    qpos, qvel, qacc, actuator, applied, ctrl = views
    dof = q_m.shape[1]
    for i in range(first, stop):
        _mj_getState(m, d, t.ctypes.data + _F8 * i, _TIME)
        for j in range(dof):
            q_m[i, j] = qpos[j]
            qd_m[i, j] = qvel[j]
            tau_m[i, j] = actuator[j]
            applied_m[i, j] = applied[j]
            qacc_m[i, j] = qacc[j]
        if not advance:
            return i + 1, False
        if not interaction:
            for j in range(2 * dof):
                ctrl[j] = set_points[i, j]
        for step in range(steps):
            if interaction:
                robot_torque(set_points[i], qpos, qvel, law, motor)
                for j in range(dof):
                    ctrl[2 * dof + j] = motor[j]
            _mj_step1(m, d)
            _mj_step2(m, d)
            if active:
                for j in range(dof):
                    applied[j] = 0.0
            if tone.shape[0]:
                _patient_torque(tone, qpos, qvel, applied)
            if active:
                voluntary_torque(t[i] + (step + 1) * pstate[6], qpos, qvel, intent, joints, ring, pstate,
                                 applied)
        if warnings[bad[0]] or warnings[bad[1]] or warnings[bad[2]]:
            return i + 1, True
    return stop, False


class BlockLoop:
    """The compiled block loop bound to a twin's physics (``model``, ``data``) with ``steps``
    physics steps a period and the patient's tone table ((r, 7) with :data:`TONE_COLUMNS`;
    r = 0 for a relaxed arm). :meth:`set_interaction` switches the set-point rows from position
    (q, qd: 2 dof columns) to interaction commands (5 dof, :mod:`app.motion.interaction`) under
    a law table; :meth:`set_patient` binds an active patient's intent
    (:class:`app.twin.active_patient.PatientIntent`)."""

    def __init__(self, model, data, *, steps: int, tone: np.ndarray):
        if model.nu != 3 * model.nv:
            raise ValueError("the twin's model must have three actuators a joint")
        self.dof = model.nv
        # The structures themselves, their addresses taken at each call (never stored).
        self._model, self._data = model, data
        self._views = (data.qpos, data.qvel, data.qacc, data.qfrc_actuator, data.qfrc_applied,
                       data.ctrl)
        self._warnings = data.warning.number
        self._steps = int(steps)
        self._tone = np.ascontiguousarray(tone, dtype=float).reshape(-1, len(TONE_COLUMNS))
        self._law: np.ndarray | None = None
        self._motor = np.zeros(self.dof)
        self._patient = None
        self._none = np.zeros((1, 1))

    def set_interaction(self, law: np.ndarray | None) -> None:
        """Interaction rows under ``law`` ((dof, 8) table), or position rows (None)."""
        self._law = None if law is None else np.ascontiguousarray(law, dtype=float)

    def set_patient(self, intent) -> None:
        self._patient = intent

    @property
    def columns(self) -> int:
        return (5 if self._law is not None else 2) * self.dof

    def run(self, set_points: np.ndarray, first: int, stop: int, out, *,
            advance: bool = True) -> tuple[int, bool]:
        """Samples ``first``..``stop - 1`` into ``out`` (:func:`buffers`: t (k,); q, qd,
        tau_motor, the applied patient torque, the last step's acceleration (k, dof)), each
        followed, with ``advance``, by its set-point row (``set_points`` (k, :attr:`columns`))
        and one period of physics. Returns (the sample after the last one taken, whether the
        physics diverged in the last period run)."""
        # The compiled loop does not check bounds: every shape is checked here.
        k = len(set_points)
        if (set_points.shape != (k, self.columns) or not 0 <= first <= stop <= k
                or out[0].shape != (k,) or any(a.shape != (k, self.dof) for a in out[1:])):
            raise ValueError(f"set-points (k, {self.columns}), buffers for k samples and "
                             f"0 <= first <= stop <= k; got {set_points.shape}, {first}..{stop}")
        p, none = self._patient, self._none
        law = self._law if self._law is not None else none
        patient = (p.rows, p.joints, p.ring, p.state) if p is not None else (
            none, none, none, np.zeros(STATE_SIZE))
        return _run(self._model._address, self._data._address, set_points, self._steps,
                    first, stop, advance, self._views, self._warnings, _BAD, self._tone,
                    self._law is not None, law, self._motor, p is not None, *patient, *out)


def buffers(k: int, dof: int) -> tuple[np.ndarray, ...]:
    """Empty output buffers for :meth:`BlockLoop.run` of ``k`` samples."""
    return (np.empty(k),) + tuple(np.empty((k, dof)) for _ in range(5))
