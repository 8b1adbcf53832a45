"""``TwinDriver``: the MuJoCo twin behind the :class:`app.control.driver.Driver` protocol.

The drive is what a real one does in cyclic synchronous position mode: ``command(q, qd)`` sets
the servo's set-points, a stiff PD on position and velocity plus the drive's gravity torque
offset (the twin's own mass model, ``servo.gravity_feedforward`` of it), the total saturated at
the joint's torque limit. ``sync()`` advances the physics by one control period (``period_s``, a
whole number of ``timestep_s`` steps): at once in fast mode, paced to the wall clock in real-time
mode. The patient's spastic and end-range torques are evaluated at every physics step into
``qfrc_applied``; their passive tone is native joint stiffness and damping.

Sensors, as on the robot: encoders (q, qd: the physics state after the period), the motor torque
(the total actuator torque at each joint during the last physics step, after the clamp), and the
interaction torque, the torque the robot exerts on the arm through the cuffs: inverse dynamics of
an arm-only copy of the chain (:class:`ArmDynamics`: the patient's segments and passive tone) at
the measured q, qd and the last step's acceleration, minus the patient's spastic and end-range
torque. A real robot
estimates the acceleration from its encoders; the twin uses the physics' own.

States: constructed unpowered; ``enable()`` powers the joints and holds the measured pose;
``disable()`` removes motor torque (gravity offset included: the arm sags); a fault (a physics
state MuJoCo had to reset, a non-finite set-point, ``inject_fault``) removes power and latches
until ``reset_fault()``, after which the drive is unpowered until ``enable()``.

In fast mode the twin is also a :class:`app.control.driver.BlockDriver`: ``run_block`` runs a
block of periods in one call of a compiled loop (:mod:`app.twin.block_loop`: the tick path's
C calls and arithmetic, bit for bit) and returns every sample (the controller checks them with
the supervisor afterwards), and ``rewind(k)`` puts the physics back at sample k exactly: the
block's start state is restored (``mj_setState``) and its first k periods run again on the same
set-points (MuJoCo is deterministic).

Only MuJoCo calls that keep the GIL are used (``mj_step1``/``mj_step2``, the state copies, and
the compiled block loop and arm RNE, which hold it): ``mj_step`` and ``mj_inverse`` through the
bindings release it, and in a process with another busy Python thread each release costs up to
a GIL switch interval to win it back.
"""

from __future__ import annotations

import math
import sys

import mujoco
import numpy as np

from app.motion.drivers import DriverFault, JointState, JointStates
from app.motion.interaction import InteractionCommand, InteractionLaw, robot_torque
from app.exceptions import InvalidInput
from app.twin import block_loop
from app.twin.active_patient import ActivePatient, PatientIntent, voluntary_torque
from app.twin.arm import ArmDynamics
from app.twin.device import DeviceParameters, load_device_parameters
from app.twin.mjcf import DEFAULT_BODY_MASS_KG, DEFAULT_TIMESTEP_S, home_pose, twin_mjcf
from app.twin.pacing import PacingStats, WallClockPacer
from app.twin.patient import PatientModel, PatientTorque, as_patient_model

_ACTUATION = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
_BAD_QPOS = int(mujoco.mjtWarning.mjWARN_BADQPOS)
_BAD_QVEL = int(mujoco.mjtWarning.mjWARN_BADQVEL)
_BAD_QACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_STATE = int(mujoco.mjtState.mjSTATE_INTEGRATION)
# The split step keeps the GIL (mj_step releases it).
_step1, _step2 = mujoco.mj_step1, mujoco.mj_step2


class TwinDriver:
    """The twin of ``robot`` (already fitted to the patient's segments) with a patient's arm.

    ``patient``: a :class:`PatientModel` or preset name; ``body_mass_kg`` sizes the arm;
    ``realtime``: pace ``sync()`` to the wall clock; ``period_s``: the control period;
    ``timestep_s``: the physics step (``period_s`` must be a whole number of them); ``q0``: start
    pose (dof,) [rad], default the middle of the device limits (exo6's anatomical neutral lies on
    its elbow limit, and any neutral is a choice, so we take none); ``device``: parameters,
    default ``models/twin/<robot>.toml``; ``gil_switch_interval_s``: real-time mode lowers the
    process's GIL switch interval to at most this (None leaves it).
    """

    def __init__(self, robot, *, patient: PatientModel | str = "relaxed",
                 body_mass_kg: float = DEFAULT_BODY_MASS_KG, realtime: bool = False,
                 period_s: float = 1e-3, timestep_s: float = DEFAULT_TIMESTEP_S, q0=None,
                 device: DeviceParameters | None = None,
                 gil_switch_interval_s: float | None = 1e-4):
        if not isinstance(period_s, (int, float)) or not 1e-4 <= period_s <= 0.1:
            raise InvalidInput("period_s", period_s, "a control period from 1e-4 to 0.1 s")
        steps = round(period_s / timestep_s) if isinstance(timestep_s, (int, float)) else 0
        if steps < 1 or abs(steps * timestep_s - period_s) > 1e-9:
            raise InvalidInput("timestep_s", timestep_s,
                               f"a whole fraction of the control period {period_s} s")
        self.robot = robot
        self.device = device or load_device_parameters(robot)
        self.patient = as_patient_model(patient)
        self.dof, self.period_s, self.realtime = robot.dof, float(period_s), bool(realtime)
        self.joint_names = robot.joint_names
        self.torque_limits_nm = self.device.array("torque_limit_nm")
        self.q0 = home_pose(robot, q0)
        options = dict(patient=self.patient, body_mass_kg=body_mass_kg, device=self.device,
                       timestep_s=timestep_s, q0=self.q0)
        self.model = mujoco.MjModel.from_xml_string(twin_mjcf(robot, **options))
        self.data = mujoco.MjData(self.model)
        self.arm = ArmDynamics(robot, **options)
        self._tone = PatientTorque(self.patient, robot)
        self._steps = steps
        self._loop = block_loop.BlockLoop(self.model, self.data, steps=steps,
                                          tone=self._tone.table())
        self._pacer = WallClockPacer(self.period_s) if self.realtime else None
        if self.realtime and gil_switch_interval_s:
            sys.setswitchinterval(min(sys.getswitchinterval(), gil_switch_interval_s))
        self._body_mass_kg = float(body_mass_kg)
        self._servo_gains = self.model.actuator_gainprm[:2 * self.dof, 0].copy()
        self._patient_bodies = [b for b in range(self.model.nbody)
                                if self.model.body(b).name.startswith("patient_")]
        self._law: np.ndarray | None = None
        self._law_on = False
        self._weight_support = 0.0
        self._row = np.zeros(5 * self.dof)
        self._motor = np.zeros(self.dof)
        self._intent: PatientIntent | None = None
        self._bind_views()
        self._fault: str | None = None
        self._diverged = False
        self._closed = False
        self._start(self.q0)

    # -- the Driver protocol ------------------------------------------------------------------
    def enable(self) -> JointState:
        self._check_open()
        if self._fault is not None:
            raise DriverFault(f"latched fault: {self._fault}; reset_fault() first")
        self.model.opt.disableflags &= ~_ACTUATION
        self._powered = True
        self.hold()
        # The sensors now see the powered hold (acceleration, motor torque), not the limp arm.
        mujoco.mj_forward(self.model, self.data)
        self._state = None
        if self._pacer is not None:
            self._pacer.start()
        return self.read()

    def read(self) -> JointState:
        if self._state is None:
            self._state = self._measure()
        return self._state

    def command(self, q: np.ndarray, qd: np.ndarray) -> None:
        if not self._powered:
            self._refuse("command")
        if len(q) != self.dof or len(qd) != self.dof:
            raise InvalidInput("command", (len(q), len(qd)), f"q and qd of {self.dof} joints")
        if self._law_on:
            self._position_mode()
        self._ctrl_q[:] = q
        self._ctrl_qd[:] = qd
        ctrl = self._ctrl
        if not math.isfinite(ctrl.dot(ctrl)):
            ctrl[:] = 0.0
            self.inject_fault("non-finite set-point")
            raise DriverFault("non-finite set-point refused; the drive faulted")

    def sync(self) -> None:
        self._check_open()
        if self._advance(self._steps):
            self._physics_fault()
        if self._pacer is not None:
            missed = self._pacer.wait()
            # the wall clock went on, and so does the arm, on the held set-points
            if missed and self._advance(missed * self._steps):
                self._physics_fault()
        self._seq += 1
        self._state = None

    def hold(self) -> None:
        if not self._powered:
            self._refuse("hold")
        if self._law_on:
            self._position_mode()
        self._ctrl_q[:] = self._qpos
        self._ctrl_qd[:] = 0.0

    def disable(self) -> None:
        if self._closed:
            return
        self.model.opt.disableflags |= _ACTUATION
        self._powered = False
        self._ctrl[:] = 0.0

    def reset_fault(self) -> None:
        self._check_open()
        self._fault, self._diverged = None, False
        self._warnings[:] = 0
        self._state = None

    def close(self) -> None:
        self.disable()
        self._closed = True

    # -- interaction (app.motion.interaction) -------------------------------------------------
    def configure_interaction(self, law: InteractionLaw, *, weight_support: float = 0.0,
                              inertia_kg_m2=None) -> None:
        """The walls and compensation for interaction commands; ``weight_support`` 0..1: the
        share of the patient's arm weight the robot carries in them (0: the robot carries only
        its own links); ``inertia_kg_m2``: for the protocol (the twin's position servo stays
        its own)."""
        if not 0.0 <= weight_support <= 1.0:
            raise InvalidInput("weight_support", weight_support, "a share from 0 to 1")
        self._law = law.table()
        self._weight_support = float(weight_support)

    def compensation(self) -> tuple[np.ndarray, np.ndarray]:
        """The drive friction the interaction law compensates, from the model: Coulomb
        friction [N·m] and viscous damping [N·m·s/rad] (dof,)."""
        return self.device.array("friction_nm"), self.device.array("damping_nm_s_rad")

    def command_interaction(self, command: InteractionCommand) -> None:
        """Interaction set-points for the coming period (each (dof,)), under the configured
        law: the drive's torque input carries it; the position servo is off."""
        if not self._powered:
            self._refuse("command_interaction")
        row = command.rows()[0] if self._law is not None else None
        if row is None:
            raise DriverFault("command_interaction before configure_interaction")
        if row.shape != (5 * self.dof,) or not np.isfinite(row).all():
            self.inject_fault("non-finite or misshapen interaction command")
            raise DriverFault("interaction command refused; the drive faulted")
        if not self._law_on:
            self._interaction_mode()
        self._row[:] = row
        self._ctrl_q[:] = row[:self.dof]

    def run_block_interaction(self, command: InteractionCommand) -> JointStates:
        """:meth:`run_block` for interaction set-points (each field (k, dof))."""
        if self._law is None:
            raise DriverFault("run_block_interaction before configure_interaction")
        if not self._powered:
            self._refuse("run_block_interaction")
        if not self._law_on:
            self._interaction_mode()
        return self._run_rows(command.rows(), command.q, command.qd)

    def set_patient(self, patient: ActivePatient, intent_rows: np.ndarray, *,
                    t0_s: float) -> None:
        """An active patient (voluntary torques) following ``intent_rows`` ((n, 3 dof),
        :func:`app.twin.active_patient.intent_rows`) from driver time ``t0_s``."""
        joints = patient.joint_table(self.joint_names, self._body_mass_kg)
        self._intent = PatientIntent(patient, joints, intent_rows, t0_s=t0_s,
                                     period_s=self.period_s,
                                     timestep_s=float(self.model.opt.timestep),
                                     q=self._qpos.copy(), qd=self._qvel.copy())
        self._loop.set_patient(self._intent)
        self._state = None

    @property
    def patient_work_j(self) -> float:
        """The active patient's positive work so far [J] (0 without one)."""
        return 0.0 if self._intent is None else float(self._intent.state[5])

    def _interaction_mode(self) -> None:
        n, m = self.dof, self.model
        m.actuator_gainprm[:2 * n, 0] = 0.0
        m.actuator_biasprm[:2 * n, 1:3] = 0.0
        m.body_gravcomp[self._patient_bodies] = (self.device.gravity_feedforward
                                                 * self._weight_support)
        self._ctrl[:2 * n] = 0.0
        self._loop.set_interaction(self._law)
        self._law_on = True

    def _position_mode(self) -> None:
        n, m = self.dof, self.model
        m.actuator_gainprm[:2 * n, 0] = self._servo_gains
        m.actuator_biasprm[:n, 1] = -self._servo_gains[:n]
        m.actuator_biasprm[n:2 * n, 2] = -self._servo_gains[n:]
        m.body_gravcomp[self._patient_bodies] = self.device.gravity_feedforward
        self._ctrl_tau[:] = 0.0
        self._loop.set_interaction(None)
        self._law_on = False

    # -- beyond the protocol ------------------------------------------------------------------
    def inject_fault(self, reason: str) -> None:
        """Latch a drive fault (for tests and demonstrations): power off until reset_fault()."""
        self.disable()
        self._fault = str(reason)
        self._state = None

    def move_by_hand(self, q) -> JointState:
        """The therapist moves the arm with the power removed (for tests and demonstrations):
        the drive is disabled and the joints come to rest at ``q`` (dof,) [rad]. A hand can
        take an arm where no set-point would, outside the patient's ROM included."""
        self._check_open()
        q = np.asarray(q, dtype=float)
        if q.shape != (self.dof,) or not np.all(np.isfinite(q)):
            raise InvalidInput("q", np.asarray(q).tolist(), f"{self.dof} finite joint angles "
                               "[rad]")
        self.disable()
        self._qpos[:], self._qvel[:] = q, 0.0
        self._patient_torque()
        mujoco.mj_forward(self.model, self.data)
        self._seq += 1
        self._state = None
        return self.read()

    @property
    def fault(self) -> str | None:
        return self._fault

    @property
    def powered(self) -> bool:
        return self._powered

    def pacing_stats(self) -> PacingStats | None:
        """Real-time mode: period error and lateness since enable(); None in fast mode."""
        return None if self._pacer is None else self._pacer.stats()

    def reset(self, q0=None) -> JointState:
        """Back to rest at ``q0`` (default the start pose), unpowered, fault cleared, clock 0;
        an active patient's intent is unbound (it was timed for the run before)."""
        self._check_open()
        self.disable()
        self._intent = None
        self._loop.set_patient(None)
        self._fault, self._diverged = None, False
        self._start(self.q0 if q0 is None else home_pose(self.robot, q0))
        return self.read()

    # -- fast mode: a block of periods in one call ---------------------------------------------
    def run_block(self, q: np.ndarray, qd: np.ndarray) -> JointStates:
        """Fast mode: per row of the set-points q, qd ((k, dof)), measure, apply, advance one
        period; sample i is the state before set-point i. Ends early at a fault (that sample
        is the last; its set-point is not applied). Non-finite set-points are refused whole."""
        if self.realtime:
            raise DriverFault("run_block is for fast mode; a real-time twin runs tick by tick")
        if not self._powered:
            self._refuse("run_block")
        if q.shape[1:] != (self.dof,) or qd.shape != q.shape:
            raise InvalidInput("run_block", (q.shape, qd.shape), f"(k, {self.dof}) set-points")
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            raise DriverFault("non-finite set-points refused")
        if self._law_on:
            self._position_mode()
        return self._run_rows(np.concatenate((q, qd), axis=1), q, qd)

    def _run_rows(self, rows: np.ndarray, q: np.ndarray, qd: np.ndarray) -> JointStates:
        if not np.isfinite(rows).all():
            raise DriverFault("non-finite set-points refused")
        k, seq0 = len(rows), self._seq
        mujoco.mj_getState(self.model, self.data, self._snapshot, _STATE)
        # What the sensors read besides the state: results of the step before the block.
        patient = None if self._intent is None else self._intent.snapshot()
        self._block = (seq0, rows, self._law_on, patient, self._qacc.copy(),
                       self._actuator.copy(), self._applied.copy())
        out = block_loop.buffers(k, self.dof)
        set_points = np.ascontiguousarray(rows)
        taken, diverged = self._loop.run(set_points, 0, k, out)
        applied = taken
        if diverged:            # in the period after sample taken - 1, whose set-point applied
            q_m, qd_m = out[1], out[2]
            self._last_good = (q_m[taken - 1].copy(), qd_m[taken - 1].copy())
            self._physics_fault()
            if taken < k:       # the faulted state ends the block, its set-point not applied
                taken, _ = self._loop.run(set_points, taken, taken + 1, out, advance=False)
        self._seq += applied
        self._state = None
        t, q_m, qd_m, tau_m, applied_m, qacc_m = (a[:taken] for a in out)
        rne = np.empty_like(q_m)
        self.arm.rne_rows(q_m, qd_m, qacc_m, rne)
        patient = applied_m if self._patient_torque_on else None
        return JointStates(t, np.arange(seq0, seq0 + taken), q_m, qd_m, tau_m,
                           self._interaction(rne, q_m, qd_m, patient), self._fault,
                           None if patient is None else patient.copy())

    def rewind(self, k: int) -> JointState:
        """Back to sample ``k`` of the last block, exactly; returns that state."""
        if self._block is None:
            raise DriverFault("rewind needs a block run first")
        seq0, rows, law_on, patient, qacc0, actuator0, applied0 = self._block
        if not 0 <= k <= len(rows):
            raise InvalidInput("k", k, f"a sample of the last block, 0..{len(rows)}")
        external_fault = self._fault is not None and not self._diverged
        if self._seq - seq0 != k and not external_fault:
            mujoco.mj_setState(self.model, self.data, self._snapshot, _STATE)
            # The block started powered and fault-free; a divergence in it comes after k.
            self._fault, self._diverged = None, False
            self._warnings[:] = 0
            self.model.opt.disableflags &= ~_ACTUATION
            self._powered = True
            self._qacc[:], self._actuator[:], self._applied[:] = qacc0, actuator0, applied0
            if patient is not None:
                self._intent.restore(patient)
            if law_on != self._law_on:
                self._interaction_mode() if law_on else self._position_mode()
            n = self.dof
            for i in range(k):
                if law_on:
                    self._row[:] = rows[i]
                else:
                    self._ctrl_q[:] = rows[i, :n]
                    self._ctrl_qd[:] = rows[i, n:2 * n]
                if self._advance(self._steps):
                    self._physics_fault()
            self._seq = seq0 + k
        self._block = None
        self._state = None
        return self.read()

    # -- internals ----------------------------------------------------------------------------
    def _bind_views(self) -> None:
        d, n = self.data, self.dof
        self._qpos, self._qvel, self._qacc = d.qpos, d.qvel, d.qacc
        self._ctrl, self._ctrl_q, self._ctrl_qd = d.ctrl, d.ctrl[:n], d.ctrl[n:2 * n]
        self._ctrl_tau = d.ctrl[2 * n:]
        self._applied, self._actuator = d.qfrc_applied, d.qfrc_actuator
        self._warnings = d.warning.number
        self._snapshot = np.empty(mujoco.mj_stateSize(self.model, _STATE))
        self._block = None

    def _start(self, q0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.model.opt.disableflags |= _ACTUATION
        self._powered = False
        self._qpos[:] = q0
        self._patient_torque()
        mujoco.mj_forward(self.model, self.data)
        self._last_good = (q0.copy(), np.zeros(self.dof))
        self._seq = 0
        self._state = None

    def _advance(self, steps: int) -> bool:
        """Run ``steps`` physics steps; True when the physics diverged (the caller faults)."""
        m, d = self.model, self.data
        nonlinear = self._tone.nonlinear_torque if self._tone.has_nonlinear else None
        law, row, motor, intent = self._law if self._law_on else None, self._row, self._motor, self._intent
        qpos, qvel, applied = self._qpos, self._qvel, self._applied
        t0 = d.time
        for step in range(steps):
            if law is not None:
                robot_torque(row, qpos, qvel, law, motor)
                self._ctrl_tau[:] = motor
            _step1(m, d)
            _step2(m, d)
            if intent is not None:
                applied[:] = 0.0
            if nonlinear is not None:
                nonlinear(qpos, qvel, applied)
            if intent is not None:
                # the block loop's time expression, so both paths index the intent alike
                voluntary_torque(t0 + (step + 1) * intent.timestep_s, qpos, qvel, intent.rows,
                                 intent.joints, intent.ring, intent.state, applied)
        w = self._warnings
        return bool(w[_BAD_QPOS] or w[_BAD_QVEL] or w[_BAD_QACC])

    def _patient_torque(self) -> None:
        if self._tone.has_nonlinear:
            self._tone.nonlinear_torque(self._qpos, self._qvel, self._applied)

    def _physics_fault(self) -> None:
        """MuJoCo reset a diverged state to qpos0: put the arm back where it was last measured."""
        q, qd = self._last_good
        self.inject_fault("physics state not finite (the twin diverged)")
        self._diverged = True
        t = self.data.time
        mujoco.mj_resetData(self.model, self.data)
        self.data.time = t
        self.model.opt.disableflags |= _ACTUATION
        self._qpos[:], self._qvel[:] = q, 0.0
        self._patient_torque()
        mujoco.mj_forward(self.model, self.data)

    def _measure(self) -> JointState:
        q, qd = self._qpos.copy(), self._qvel.copy()
        rne = np.empty(self.dof)
        self.arm.rne_into(q, qd, self._qacc, rne)
        applied = self._applied.copy() if self._patient_torque_on else None
        self._last_good = (q, qd)
        return JointState(self.data.time, self._seq, q, qd, self._actuator.copy(),
                          self._interaction(rne, q, qd, applied), self._fault, applied)

    @property
    def _patient_torque_on(self) -> bool:
        return self._tone.has_nonlinear or self._intent is not None

    def _interaction(self, rne: np.ndarray, q: np.ndarray, qd: np.ndarray,
                     applied: np.ndarray | None) -> np.ndarray:
        """The interaction-torque sensor from the arm's RNE at (q, qd) (each (..., dof)):
        minus its passive tone and minus the patient's spastic and end-range torque
        (``applied``, None for a relaxed arm); ``rne`` is updated in place and returned."""
        self.arm.subtract_passive(q, qd, rne)
        if applied is not None:
            rne -= applied
        return rne

    def _refuse(self, request: str) -> None:
        self._check_open()
        if self._fault is not None:
            raise DriverFault(f"{request} refused: latched fault: {self._fault}")
        raise DriverFault(f"{request} refused: the drive is not enabled")

    def _check_open(self) -> None:
        if self._closed:
            raise DriverFault("the twin is closed")
