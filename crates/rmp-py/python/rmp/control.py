"""Balance control: the bindings of the Rust crate ``rmp-control``, with its
names and shapes, and :class:`StepBalance`, which ties its torque-level pieces
into one controller tick.

Velocity level: :class:`BalanceController` (a hierarchy of QPs: contacts,
CoM and ``k_G``, CRB inertia rate, posture), :class:`BalanceRegulator` (the
desired motion for balance), :class:`DesiredMotion`.

Torque level: :class:`TorqueBalanceController` (the whole loop of Rust's
``rmp_control::torque_balance``: planner, regulator, hierarchy and torque QP
in one tick), :class:`TorqueQp` (joint torques from weighted acceleration
tasks under the floating base's Newton-Euler rows, contact wrench cones and
effort limits), with :class:`TorqueContact`, :class:`ContactShape`,
:class:`TorqueQpParams`, :class:`TorqueState`, :class:`TorqueTargets`,
:class:`FrameAccelerationTask` and :class:`TorqueSolution`.

Stepping: :class:`StepConfig` (one TOML-serialisable configuration made from
the robot, its :class:`StepParams` dimensionless, scaled by the leg length),
:class:`StepPlanner` (when to step, which foot, where: the capture point with
the centroidal angular momentum), :class:`SwingTrajectory` and
:class:`TouchdownThresholds`.

Foot 0 is the left foot, 1 the right; twists are angular-first; SI units.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np

from ._rmp import (
    ActiveSwing,
    BalanceController,
    BalanceRegulator,
    CentroidalState,
    ContactShape,
    DesiredMotion,
    FootConfig,
    FootSignal,
    FootState,
    FrameAccelerationTask,
    Lipm,
    MeasuredState,
    PlannedStep,
    PlannerEvent,
    ReactionMass,
    StepConfig,
    StepKind,
    StepLimits,
    StepParams,
    StepPlanner,
    SwingShape,
    SwingTrajectory,
    TorqueBalanceController,
    TorqueContact,
    TorqueQp,
    TorqueQpParams,
    TorqueSolution,
    TorqueState,
    TorqueTargets,
    TouchdownThresholds,
    capture_point,
    convex_hull,
    inside_convex,
)
from ._errors import InputError, UndefinedError

__all__ = [
    "ActiveSwing",
    "BalanceController",
    "BalanceRegulator",
    "CentroidalState",
    "ContactShape",
    "DesiredMotion",
    "FootConfig",
    "FootSignal",
    "FootState",
    "FrameAccelerationTask",
    "Lipm",
    "MeasuredState",
    "PlannedStep",
    "PlannerEvent",
    "ReactionMass",
    "StepBalance",
    "StepConfig",
    "StepKind",
    "StepLimits",
    "StepParams",
    "StepPlanner",
    "SwingShape",
    "SwingTrajectory",
    "TorqueBalanceController",
    "TorqueContact",
    "TorqueQp",
    "TorqueQpParams",
    "TorqueSolution",
    "TorqueState",
    "TorqueTargets",
    "TouchdownThresholds",
    "capture_point",
    "convex_hull",
    "inside_convex",
]


def _rotation_vector(r: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle, rad) of a rotation matrix."""
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r) - 1.0))))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-9:
        return 0.5 * axis
    return angle / (2.0 * math.sin(angle)) * axis


def _yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class StepBalance:
    """A torque-level balance controller that steps: one :meth:`tick` runs
    the :class:`StepPlanner` on the measured state, releases a foot that
    starts a swing and holds one that lands (:meth:`TorqueQp.set_contact_active`),
    and solves the :class:`TorqueQp` for these tasks:

    - the CoM acceleration of the LIPM ``c'' = omega0^2 (c - p)`` (``omega0``
      from the configuration's leg length) with the CoP ``p`` placed for
      capture-point feedback, ``p = xi + (k_xi / omega0) (xi - xi_0)``
      (``xi = c + c' / omega0``, ``xi_0`` the standing CoM; ``k_xi =
      capture_point_gain omega0``) in double support, at the point of the
      stance sole nearest ``xi`` in single support; the CoM height held at
      its standing value (stiffness ``height_stiffness omega0^2``, critically
      damped), lowered by the configuration's ``swing_drop`` during a
      capture step's swing (the stance leg bends and the swing leg reaches
      farther; a closing step keeps the height);
    - ``dk_G/dt = -angular_momentum_damping omega0 k_G``;
    - the swing foot along its :class:`SwingTrajectory` (PD with the
      configuration's ``swing_kp``, ``swing_kd``, weight ``swing_weight``),
      its sole kept level at its lift-off heading;
    - the torso (``torso``, if given) back to its standing orientation
      (stiffness ``torso_stiffness omega0^2``, critically damped, weight
      ``torso_weight``);
    - posture toward ``nominal_q`` (the :class:`TorqueQpParams`).

    Where the effort limits leave the QP no solution (a state the held
    soles' cones and the joints' efforts cannot hold), the tick is solved
    without them on ``unlimited_model`` (the same robot without effort
    limits; the actuators then saturate) if one is given, and counted in
    :attr:`unlimited_ticks`; else ``rmp.UndefinedError``.

    The gains are dimensionless (rates in ``omega0``, stiffnesses in
    ``omega0^2``), as the configuration's parameters; the standing CoM and
    torso orientation are recorded at the first tick.

    Args:
        model: the robot (floating base).
        config: the stepping configuration; its feet's frames are the
            contact frames (origin at the sole's centre, z up).
        soles: ``(left, right)`` :class:`ContactShape` of the feet.
        nominal_q: the posture, shape ``(nq,)``.
        dt: the tick (s).
        torso: a frame held upright, or ``None``.
        friction: Coulomb friction of the soles.
        min_normal_force: least normal force of a stance sole (N).
        params: the :class:`TorqueQpParams`.
        unlimited_model: the same robot without effort limits, or ``None``.
        swing_com_weight: the QP's CoM weight while a foot swings, or
            ``None`` (the ``params``' weight). With the default 10 against the
            swing foot's 1000 the QP lifts the swing foot partly by pushing the
            whole body up: the stance sole unloads, lifts and turns. 100 on the
            G1 in MuJoCo (1 N s grid, 3 s runs): forward 17 against 8 N s
            survived, backward 10 against 11, to the left 12 against 15.
        stepping: ``False`` balances in stance: the planner is not run
            (:attr:`event` stays ``None``), both soles stay held and the CoP
            is placed for capture-point feedback as in double support.
    """

    model: "object"
    config: StepConfig
    dt: float
    torso: Optional[str]
    limits: StepLimits
    feet: Tuple[str, str]
    qp: TorqueQp
    unlimited: Optional[TorqueQp]
    swing_qp: TorqueQp
    unlimited_ticks: int
    planner: StepPlanner
    nominal_q: np.ndarray
    event: Optional[PlannerEvent]
    capture: np.ndarray
    stepping: bool

    def __init__(
        self,
        model,
        config: StepConfig,
        soles: Tuple[ContactShape, ContactShape],
        nominal_q,
        dt: float,
        *,
        torso: Optional[str] = None,
        friction: float = 0.7,
        min_normal_force: float = 0.0,
        params: Optional[TorqueQpParams] = None,
        capture_point_gain: float = 0.3,
        height_stiffness: float = 7.0,
        angular_momentum_damping: float = 1.3,
        swing_weight: float = 1000.0,
        torso_stiffness: float = 7.0,
        torso_weight: float = 10.0,
        swing_com_weight: Optional[float] = None,
        unlimited_model=None,
        stepping: bool = True,
    ):
        if not (math.isfinite(dt) and dt > 0.0):
            raise InputError(f"dt must be positive, got {dt}")
        config.check_frames(model)
        #: The robot, the configuration, the tick (s), the torso frame.
        self.model, self.config, self.dt, self.torso = model, config, float(dt), torso
        #: The configuration in SI units; the feet's (contact) frames.
        self.limits = config.resolve()
        self.feet = (config.left.frame, config.right.frame)
        contacts = [TorqueContact(f, s, friction, min_normal_force) for f, s in zip(self.feet, soles)]
        #: The torque QP (contact 0 the left sole, 1 the right).
        self.qp = TorqueQp(model, contacts, params)
        self.unlimited = None if unlimited_model is None else TorqueQp(unlimited_model, contacts, params)
        #: The torque QPs of the ticks with a foot in the air: ``qp`` and
        #: ``unlimited`` unless ``swing_com_weight`` is given.
        self.swing_qp, self._swing_unlimited = self.qp, self.unlimited
        if swing_com_weight is not None:
            if not (math.isfinite(swing_com_weight) and swing_com_weight >= 0.0):
                raise InputError(f"swing_com_weight must be finite and >= 0, got {swing_com_weight}")
            base = TorqueQpParams() if params is None else params
            swing_params = TorqueQpParams(
                gravity=base.gravity, com_weight=float(swing_com_weight),
                angular_momentum_weight=base.angular_momentum_weight, posture_weight=base.posture_weight,
                posture_stiffness=base.posture_stiffness, posture_damping=base.posture_damping,
                acceleration_regularization=base.acceleration_regularization,
                force_regularization=base.force_regularization)
            self.swing_qp = TorqueQp(model, contacts, swing_params)
            if unlimited_model is not None:
                self._swing_unlimited = TorqueQp(unlimited_model, contacts, swing_params)
        #: The ticks solved without the effort limits.
        self.unlimited_ticks = 0
        #: The step planner.
        self.planner = StepPlanner(config)
        self.nominal_q = np.array(nominal_q, dtype=float)
        if self.nominal_q.shape != (model.nq,):
            raise InputError(f"nominal_q must have shape ({model.nq},), got {self.nominal_q.shape}")
        omega = self.limits.omega0
        self._gains = {
            "capture_point": capture_point_gain * omega,
            "height_kp": height_stiffness * omega**2,
            "height_kd": 2.0 * math.sqrt(height_stiffness) * omega,
            "angular_momentum": angular_momentum_damping * omega,
            "torso_kp": torso_stiffness * omega**2,
            "torso_kd": 2.0 * math.sqrt(torso_stiffness) * omega,
        }
        self._swing_weight, self._torso_weight = float(swing_weight), float(torso_weight)
        self._standing_com: Optional[np.ndarray] = None
        self._torso_upright: Optional[np.ndarray] = None
        self._swing_heading = 0.0
        #: The planner's event of the last tick.
        self.event: Optional[PlannerEvent] = None
        #: The capture point (xy, with the body's spin) of the last tick.
        self.capture = np.zeros(2)
        #: Whether the planner may step (``stepping``).
        self.stepping = bool(stepping)

    def tick(self, q, base, qdot, v0, contacts: Optional[Sequence[Optional[bool]]] = None) -> TorqueSolution:
        """One tick at the measured state (``q`` (nq,), ``base`` 4x4, ``qdot``
        (nq,), the base body twist ``v0`` (6,)) and the feet's contact
        sensors ``(left, right)`` (each ``True``, ``False`` or ``None``: no
        sensor, the height and speed tell): the :class:`TorqueSolution`.

        Raises:
            InputError: a wrong shape or a NaN, naming the argument.
            UndefinedError: the QP has no solution at this state.
        """
        state = TorqueState(q, base, qdot, v0)
        q, base, qdot, v0 = state.q, state.base, state.qdot, state.v0
        if q.shape != (self.model.nq,) or qdot.shape != (self.model.nq,):
            raise InputError(f"q and qdot must have shape ({self.model.nq},), got {q.shape} and {qdot.shape}")
        signals = (None, None) if contacts is None else tuple(contacts)
        if len(signals) != 2:
            raise InputError(f"contacts must be (left, right), got {len(signals)} values")
        kin = self.model.kinematics(q, base)
        nu = np.concatenate([v0, qdot])
        h = kin.centroidal_momentum_matrix() @ nu
        com, com_velocity, spin = kin.com(), h[3:] / self.limits.mass, h[:3]
        if self._standing_com is None:
            self._standing_com = com.copy()
        poses = [kin.frame_pose(f) for f in self.feet]
        twists = [kin.frame_jacobian(f) @ nu for f in self.feet]
        feet = tuple(
            FootState(p[:3, 3], math.atan2(p[1, 0], p[0, 0]), float((p[:3, :3] @ t[3:])[2]), s)
            for p, t, s in zip(poses, twists, signals)
        )
        centroidal = CentroidalState(com, com_velocity, spin)
        self.event = event = self.planner.update(MeasuredState(centroidal, feet), self.dt) if self.stepping else None
        if event is not None and event.kind in ("started", "landed"):
            for qp in {id(q): q for q in (self.qp, self.unlimited, self.swing_qp, self._swing_unlimited)}.values():
                if qp is not None:
                    qp.set_contact_active(event.foot, event.kind == "landed")
        if event is not None and event.kind == "started":
            self._swing_heading = feet[event.foot].yaw
        self.capture = capture_point(centroidal, self.limits, self.limits.spin_capture)
        swing = self.planner.swing
        tasks = []
        if swing is not None:
            tasks.append(self._swing_task(swing, poses, twists))
        if self.torso is not None:
            tasks.append(self._torso_task(kin, nu))
        targets = TorqueTargets(
            self._com_acceleration(com, com_velocity, poses, swing),
            -self._gains["angular_momentum"] * spin,
            self.nominal_q,
            tasks,
        )
        qp, unlimited = (self.qp, self.unlimited) if swing is None else (self.swing_qp, self._swing_unlimited)
        try:
            return qp.solve(state, targets)
        except UndefinedError:
            if unlimited is None:
                raise
            self.unlimited_ticks += 1
            return unlimited.solve(state, targets)

    def _com_acceleration(self, com, com_velocity, poses, swing) -> np.ndarray:
        omega, g = self.limits.omega0, self._gains
        xi = self.capture
        if swing is None:
            cop = xi + g["capture_point"] / omega * (xi - self._standing_com[:2])
        else:
            stance = poses[1 - swing.step.foot]
            local = stance[:3, :3].T @ np.array([*(xi - stance[:2, 3]), 0.0])
            shape = self.qp.contacts[1 - swing.step.foot].shape
            if isinstance(shape, ContactShape.Rectangle):
                local[0] = np.clip(local[0], -shape.half_length, shape.half_length)
                local[1] = np.clip(local[1], -shape.half_width, shape.half_width)
            else:
                local[:2] = 0.0
            cop = (stance[:3, :3] @ local)[:2] + stance[:2, 3]
        acc = np.zeros(3)
        acc[:2] = omega**2 * (com[:2] - cop)
        height = self._standing_com[2]
        if swing is not None and swing.step.kind == StepKind.Capture:
            height -= self.limits.swing_drop
        acc[2] = g["height_kp"] * (height - com[2]) - g["height_kd"] * com_velocity[2]
        return acc

    def _swing_task(self, swing: ActiveSwing, poses, twists) -> FrameAccelerationTask:
        """PD on the swing path (world), the sole level at its lift-off
        heading, as the foot frame's body acceleration."""
        foot = swing.step.foot
        p_ref, v_ref, a_ref = swing.trajectory.sample(swing.elapsed)
        rot, twist = poses[foot][:3, :3], twists[foot]
        omega_w, v_w = rot @ twist[:3], rot @ twist[3:]
        kp, kd = self.limits.swing_kp, self.limits.swing_kd
        linear = a_ref + kd * (v_ref - v_w) + kp * (p_ref - poses[foot][:3, 3])
        angular = kp * _rotation_vector(_yaw_rotation(self._swing_heading) @ rot.T) - kd * omega_w
        body = np.concatenate([rot.T @ angular, rot.T @ linear - np.cross(twist[:3], twist[3:])])
        return FrameAccelerationTask(self.feet[foot], body, self._swing_weight, self._swing_weight)

    def _torso_task(self, kin, nu) -> FrameAccelerationTask:
        """The torso's orientation back to its standing one (angular rows only)."""
        rot = kin.frame_pose(self.torso)[:3, :3]
        if self._torso_upright is None:
            self._torso_upright = rot.copy()
        omega_b = (kin.frame_jacobian(self.torso) @ nu)[:3]
        g = self._gains
        angular = g["torso_kp"] * _rotation_vector(self._torso_upright @ rot.T) - g["torso_kd"] * (rot @ omega_b)
        return FrameAccelerationTask(self.torso, np.concatenate([rot.T @ angular, np.zeros(3)]), self._torso_weight, 0.0)
