"""Typed stub of ``rmp.control``: balance control, the bindings of the Rust
crate ``rmp-control`` with its names and shapes.

Foot 0 is the left foot, 1 the right; twists angular-first; SI units. Bad
arguments (a wrong shape, NaN, an unknown frame or parameter) raise
``rmp.InputError`` naming them; a QP without a solution at a state raises
``rmp.UndefinedError``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, Dict, List, Literal, Optional, Sequence, Tuple, Union, final

from typing_extensions import Self, disjoint_base

from . import ArrayLike, FloatArray, Model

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

# ---------------------------------------------------------------------------
# the velocity level
# ---------------------------------------------------------------------------
@final
class DesiredMotion:
    """A desired RMP motion, the input of :meth:`BalanceController.tick`."""

    def __new__(
        cls,
        com: ArrayLike,
        com_velocity: ArrayLike,
        angular_momentum: ArrayLike,
        crb_inertia: Optional[ArrayLike] = None,
    ) -> Self:
        """``com`` (m, world; fed back with the controller's ``com_gain``),
        ``com_velocity`` (m/s), ``angular_momentum`` ``k_G`` (kg m^2/s, about
        the CoM, world axes), ``crb_inertia`` the target centroidal rotational
        CRB inertia (3x3, kg m^2; ``None`` skips level 3)."""
    @property
    def com(self) -> FloatArray:
        """CoM position reference (m), ``(3,)``."""
    @property
    def com_velocity(self) -> FloatArray:
        """CoM velocity (m/s), ``(3,)``."""
    @property
    def angular_momentum(self) -> FloatArray:
        """Centroidal angular momentum (kg m^2/s), ``(3,)``."""
    @property
    def crb_inertia(self) -> Optional[FloatArray]:
        """Target centroidal rotational CRB inertia (3x3), or ``None``."""

#: A :class:`DesiredMotion` or a dict with keys ``com``, ``com_velocity``,
#: ``angular_momentum`` and optionally ``crb_inertia``.
_Desired = Union[DesiredMotion, Mapping[str, Any]]
#: ``(frame name, angular_velocity (3,) or None, linear_velocity (3,) or None)``,
#: world axes (``None``: that part free), or a list of up to two of them.
_FrameMotion = Union[
    Tuple[str, Optional[ArrayLike], Optional[ArrayLike]],
    Sequence[Tuple[str, Optional[ArrayLike], Optional[ArrayLike]]],
]

@final
class BalanceController:
    """A control-rate balance controller: each tick, joint velocities and the
    base twist from a hierarchy of QPs with strict priorities (1. contacts
    held, 2. CoM velocity and centroidal angular momentum (and a frame's
    motion, e.g. a swing foot's), 3. rate of the
    centroidal CRB inertia toward a target, 4. posture), with joint position
    limits (as velocity bounds over the tick) and velocity limits at every
    level."""

    def __new__(
        cls,
        model: Model,
        contacts: Sequence[str],
        dt: float,
        *,
        point_contacts: Optional[Sequence[str]] = None,
        com_weight: float = 1.0,
        frame_weight: float = 1.0,
        angular_momentum_weight: float = 1.0,
        com_gain: float = 0.0,
        inertia_gain: float = 2.0,
        posture_gain: float = 2.0,
        velocity_limit: Union[None, float, ArrayLike] = None,
        position_margin: float = 0.01,
        inertia_damping: float = 1e-3,
        nominal_q: Optional[ArrayLike] = None,
        last_level: int = 4,
    ) -> Self:
        """``contacts``: flat (6D) foot frames; ``point_contacts``: point (3D)
        contact frames; ``dt`` the tick (s); weights per m/s; gains in 1/s;
        ``velocity_limit`` rad/s (one or per joint; default 5); the margin in
        rad; ``nominal_q`` the posture of level 4 (default: the first tick's
        ``q``); ``last_level`` 2, 3 or 4."""
    def tick(
        self,
        q: ArrayLike,
        base: ArrayLike,
        qd: ArrayLike,
        base_twist: ArrayLike,
        desired: _Desired,
        *,
        frame_motion: Optional[_FrameMotion] = None,
    ) -> Tuple[FloatArray, FloatArray]:
        """The commanded ``(qd (nq,), base_twist (6,))`` from the measured
        state (``base`` 4x4, ``base_twist`` the body twist ``[w; v]``).
        ``frame_motion=(frame, angular_velocity, linear_velocity)``, or a list
        of up to two, adds frames' velocities (rad/s, m/s of the origin, world
        axes; ``None`` leaves a part free) to level 2, e.g. a swing foot's (its
        contact released by :meth:`set_contact_active`) and the torso's
        angular velocity."""
    def step(
        self,
        q: ArrayLike,
        base: ArrayLike,
        qd: ArrayLike,
        base_twist: ArrayLike,
        regulator: BalanceRegulator,
        *,
        frame_motion: Optional[_FrameMotion] = None,
    ) -> Tuple[FloatArray, FloatArray]:
        """``regulator.desired(...)`` then :meth:`tick`."""
    def set_contact_active(self, frame: str, active: bool) -> None:
        """Holds (``True``) or releases (``False``) the contact at ``frame``
        from the next tick on; held again, it is fixed where it then is."""
    @property
    def contact_active(self) -> Dict[str, bool]:
        """The contacts and whether each is held."""
    def last_tick(self) -> Dict[str, Any]:
        """Diagnostics of the last tick: ``contact_residual``,
        ``task_residuals``, ``levels``, ``iterations``, and the measured
        ``com``, ``com_velocity``, ``angular_momentum``, ``crb_inertia``."""
    @property
    def nominal_q(self) -> FloatArray:
        """The nominal posture of level 4, ``(nq,)``."""
    def set_nominal_q(self, q: ArrayLike) -> None:
        """Sets the nominal posture of level 4."""
    @property
    def dt(self) -> float:
        """The tick (s)."""

@final
class BalanceRegulator:
    """The desired RMP motion for balance: capture-point feedback, CoM height
    hold, damping of ``k_G`` (and the hip strategy), and the nominal CRB
    inertia as the level-3 target; the nominal state is recorded at the
    first call."""

    def __new__(
        cls,
        model: Model,
        contacts: Sequence[str],
        *,
        capture_point_gain: float = 3.0,
        height_stiffness: float = 100.0,
        height_damping: float = 20.0,
        angular_momentum_damping: float = 5.0,
        hip_strategy: float = 1.0,
        cop_margin: float = 0.05,
        gravity: float = 9.81,
        horizon: float = 0.002,
        support_points: Optional[Sequence[Tuple[str, ArrayLike]]] = None,
    ) -> Self:
        """Gains: ``capture_point_gain`` (1/s), ``height_stiffness`` (1/s^2),
        ``height_damping`` (1/s), ``angular_momentum_damping`` (1/s),
        ``hip_strategy`` (0 to 1), ``cop_margin`` (m), ``gravity`` (m/s^2),
        ``horizon`` (s, the controller's tick). ``support_points``: (frame
        name, point in that frame) pairs bounding the CoP, e.g. the soles'
        corners (default: the contacts' origins)."""
    def set_support_points(self, points: Sequence[Tuple[str, ArrayLike]]) -> None:
        """Replaces the support points, e.g. by the stance foot's alone
        during a step; the nominal state is kept."""
    def desired(self, q: ArrayLike, base: ArrayLike, qd: ArrayLike, base_twist: ArrayLike) -> DesiredMotion:
        """The desired motion at the measured state."""
    def reset(self) -> None:
        """Forgets the nominal state: the next call records it anew."""
    @property
    def capture_point(self) -> FloatArray:
        """The capture point of the last call (m, world), ``(3,)``."""

# ---------------------------------------------------------------------------
# the stepping configuration
# ---------------------------------------------------------------------------
@final
class FootConfig:
    """One foot: its frame and its sole polygon."""

    def __new__(cls, frame: str, sole: ArrayLike) -> Self:
        """``frame`` the foot frame's name (origin on the sole's plane, x
        forward, z up); ``sole`` the convex contact polygon in its xy plane
        (m), shape ``(n, 2)``, 3 to 16 vertices."""
    @property
    def frame(self) -> str:
        """The foot frame's name."""
    @property
    def sole(self) -> FloatArray:
        """The sole polygon, ``(n, 2)``."""

@final
class StepParams:
    """The dimensionless stepping parameters (lengths in leg lengths ``l``,
    times in ``1/omega0``, speeds in ``sqrt(g l)``, rates in ``omega0``,
    stiffnesses in ``omega0^2``); keywords override the G1-tuned defaults."""

    def __new__(cls, **params: float) -> Self: ...
    def replace(self, **params: float) -> StepParams:
        """A copy with the keywords changed."""
    def as_dict(self) -> Dict[str, float]:
        """The fields by name."""
    @property
    def first_trigger(self) -> float:
        """Hull scale the capture point must leave for the first step."""
    @property
    def next_trigger(self) -> float:
        """The same for a later step."""
    @property
    def dwell(self) -> float:
        """Time after a landing before another step (``1/omega0``)."""
    @property
    def side_step(self) -> float:
        """Sideways capture-point distance for a side step (``l``)."""
    @property
    def swing_time(self) -> float:
        """Swing duration (``1/omega0``)."""
    @property
    def swing_height(self) -> float:
        """Swing apex height (``l``)."""
    @property
    def swing_drop(self) -> float:
        """CoM lowering during a capture step's swing (``l``)."""
    @property
    def step_margin(self) -> float:
        """Distance beyond the predicted capture point (``l``)."""
    @property
    def min_width(self) -> float:
        """Least lateral distance between the feet (``l``)."""
    @property
    def max_width(self) -> float:
        """Largest lateral distance (``l``)."""
    @property
    def max_reach(self) -> float:
        """Largest fore-aft reach from the stance foot (``l``)."""
    @property
    def sink(self) -> float:
        """Target depth below the floor (``l``)."""
    @property
    def spin_capture(self) -> float:
        """Weight of the angular momentum term in the capture point."""
    @property
    def close_width(self) -> float:
        """Foot distance after a landing beyond which the other foot closes in (``l``)."""
    @property
    def close_reach(self) -> float:
        """Capture-point distance to the landed foot before a closing step (``l``)."""
    @property
    def close_to(self) -> float:
        """Lateral distance the closing foot lands at (``l``)."""
    @property
    def close_shift(self) -> float:
        """Largest fore-aft shift of a closing step (``l``)."""
    @property
    def touchdown_speed(self) -> float:
        """Downward speed after the swing's end (``sqrt(g l)``)."""
    @property
    def min_swing_fraction(self) -> float:
        """Fraction of the swing before which no touchdown is accepted."""
    @property
    def replan_fraction(self) -> float:
        """Fraction of the swing during which the target is re-planned."""
    @property
    def touchdown_height(self) -> float:
        """Sole height under which a foot without a sensor touches (``l``)."""
    @property
    def touchdown_rest_speed(self) -> float:
        """Downward speed under which such a foot has landed (``sqrt(g l)``)."""
    @property
    def swing_feedback(self) -> float:
        """Feedback rate of the swing path on the measured foot (``omega0``)."""
    @property
    def swing_kp(self) -> float:
        """Stiffness of the swing acceleration task (``omega0^2``)."""
    @property
    def swing_kd(self) -> float:
        """Damping of the swing acceleration task (``omega0``)."""
    @property
    def inertia_weight(self) -> float:
        """Weight of the torque QP's CRB inertia rate task, on ``d2 I_G/dt2 / (M l)``
        relative to the CoM task's (0: off)."""
    @property
    def inertia_stiffness(self) -> float:
        """Stiffness of the inertia task (``omega0^2``)."""
    @property
    def inertia_damping(self) -> float:
        """Damping of the inertia task (``omega0``)."""

@final
class StepLimits:
    """The stepping parameters in SI units (:meth:`StepConfig.resolve`)."""

    def replace(self, **fields: float) -> StepLimits:
        """A copy with the keywords changed."""
    def as_dict(self) -> Dict[str, float]:
        """The fields by name."""
    @property
    def omega0(self) -> float:
        """``sqrt(g / l)`` (1/s)."""
    @property
    def mass(self) -> float:
        """``M`` (kg)."""
    @property
    def leg_length(self) -> float:
        """``l`` (m)."""
    @property
    def first_trigger(self) -> float: ...
    @property
    def next_trigger(self) -> float: ...
    @property
    def dwell(self) -> float:
        """(s)"""
    @property
    def side_step(self) -> float:
        """(m)"""
    @property
    def swing_time(self) -> float:
        """(s)"""
    @property
    def swing_height(self) -> float:
        """(m)"""
    @property
    def swing_drop(self) -> float:
        """(m)"""
    @property
    def step_margin(self) -> float:
        """(m)"""
    @property
    def min_width(self) -> float:
        """(m)"""
    @property
    def max_width(self) -> float:
        """(m)"""
    @property
    def max_reach(self) -> float:
        """(m)"""
    @property
    def sink(self) -> float:
        """(m)"""
    @property
    def spin_capture(self) -> float: ...
    @property
    def close_width(self) -> float:
        """(m)"""
    @property
    def close_reach(self) -> float:
        """(m)"""
    @property
    def close_to(self) -> float:
        """(m)"""
    @property
    def close_shift(self) -> float:
        """(m)"""
    @property
    def touchdown_speed(self) -> float:
        """(m/s)"""
    @property
    def min_swing_fraction(self) -> float: ...
    @property
    def replan_fraction(self) -> float: ...
    @property
    def touchdown_height(self) -> float:
        """(m)"""
    @property
    def touchdown_rest_speed(self) -> float:
        """(m/s)"""
    @property
    def swing_feedback(self) -> float:
        """(1/s)"""
    @property
    def swing_kp(self) -> float:
        """(1/s^2)"""
    @property
    def swing_kd(self) -> float:
        """(1/s)"""
    @property
    def inertia_weight(self) -> float:
        """(per (kg m^2/s^2)^2)"""
    @property
    def inertia_stiffness(self) -> float:
        """(1/s^2)"""
    @property
    def inertia_damping(self) -> float:
        """(1/s)"""

@final
class StepConfig:
    """The stepping configuration: the feet, mass, leg length ``l``, gravity
    and the dimensionless :class:`StepParams`; validated on construction;
    TOML in and out."""

    def __new__(
        cls,
        left: FootConfig,
        right: FootConfig,
        mass: float,
        leg_length: float,
        gravity: float = ...,
        params: Optional[StepParams] = None,
    ) -> Self:
        """``gravity`` defaults to 9.81 m/s^2."""
    @staticmethod
    def from_model(
        model: Model,
        q: ArrayLike,
        base: ArrayLike,
        left: FootConfig,
        right: FootConfig,
        params: Optional[StepParams] = None,
    ) -> StepConfig:
        """The configuration of ``model`` standing at ``(q, base)``: its mass,
        the leg length as the CoM's height above the lower foot frame."""
    @staticmethod
    def from_toml(text: str) -> StepConfig:
        """Reads and validates a TOML configuration."""
    def to_toml(self) -> str:
        """The configuration as TOML text."""
    def resolve(self) -> StepLimits:
        """The parameters in SI units."""
    def check_frames(self, model: Model) -> None:
        """Checks that ``model`` has both feet's frames."""
    @property
    def left(self) -> FootConfig: ...
    @property
    def right(self) -> FootConfig: ...
    @property
    def mass(self) -> float: ...
    @property
    def leg_length(self) -> float: ...
    @property
    def gravity(self) -> float: ...
    @property
    def params(self) -> StepParams: ...

# ---------------------------------------------------------------------------
# the reaction mass as a flywheel
# ---------------------------------------------------------------------------
@final
class Lipm:
    """The LIPM of a standing robot: ``M``, ``omega0 = sqrt(g / z)``, ``g``."""

    def __new__(cls, mass: float, omega0: float, gravity: float = 9.81) -> Self: ...
    @property
    def mass(self) -> float: ...
    @property
    def omega0(self) -> float: ...
    @property
    def gravity(self) -> float: ...

@final
class ReactionMass:
    """What the reaction mass can do about one horizontal axis: ``|dk/dt| <=
    max_torque`` (N m), ``|int k dt| <= angular_budget`` (kg m^2 rad)."""

    def __new__(cls, max_torque: float, angular_budget: float) -> Self: ...
    @property
    def max_torque(self) -> float: ...
    @property
    def angular_budget(self) -> float: ...
    def profile(self, momentum: float = 0.0, displacement: float = 0.0) -> Optional[Tuple[float, float]]:
        """``(accelerate, brake)`` (s) of the largest reach, or ``None``."""
    def reach(self, lipm: Lipm, momentum: float = 0.0, displacement: float = 0.0) -> Optional[float]:
        """How far beyond the CoP's bound the capture point may lie (m), or ``None``."""
    def capture_impulse(self, lipm: Lipm, distance: float, height: float) -> float:
        """The largest impulse (N s) at ``height`` above the CoM captured with the CoP ``distance`` ahead."""

# ---------------------------------------------------------------------------
# swing
# ---------------------------------------------------------------------------
@final
class SwingShape:
    """The swing's shape."""

    def __new__(cls, duration: float, height: float, touchdown_speed: float, min_segment: float) -> Self: ...
    @property
    def duration(self) -> float: ...
    @property
    def height(self) -> float: ...
    @property
    def touchdown_speed(self) -> float: ...
    @property
    def min_segment(self) -> float: ...

@final
class SwingTrajectory:
    """A swing foot's reference, re-targetable mid-swing."""

    def __new__(cls, shape: SwingShape, start: ArrayLike, target: ArrayLike) -> Self: ...
    @staticmethod
    def with_start_velocity(
        shape: SwingShape, start: ArrayLike, velocity: ArrayLike, target: ArrayLike
    ) -> SwingTrajectory: ...
    @property
    def target(self) -> FloatArray: ...
    @property
    def end_time(self) -> float: ...
    @property
    def shape(self) -> SwingShape: ...
    def sample(self, t: float) -> Tuple[FloatArray, FloatArray, FloatArray]:
        """``(position, velocity, acceleration)`` at ``t`` s after lift-off."""
    def retarget(self, t: float, target: ArrayLike) -> None:
        """Moves the target at time ``t``."""

@final
class FootSignal:
    """What is measured of a swing foot."""

    def __new__(cls, contact: Optional[bool], height: float, vertical_speed: float) -> Self: ...
    @property
    def contact(self) -> Optional[bool]: ...
    @property
    def height(self) -> float: ...
    @property
    def vertical_speed(self) -> float: ...

@final
class TouchdownThresholds:
    """The thresholds that tell contact release and touchdown."""

    def __new__(cls, earliest: float, height: float, rest_speed: float) -> Self: ...
    @property
    def earliest(self) -> float: ...
    @property
    def height(self) -> float: ...
    @property
    def rest_speed(self) -> float: ...
    def touching(self, foot: FootSignal) -> bool: ...
    def landed(self, t: float, foot: FootSignal) -> bool: ...
    def released(self, foot: FootSignal) -> bool: ...

# ---------------------------------------------------------------------------
# the step planner
# ---------------------------------------------------------------------------
@final
class CentroidalState:
    """The CoM, its velocity and ``k_G``."""

    def __new__(cls, com: ArrayLike, com_velocity: ArrayLike, angular_momentum: ArrayLike) -> Self: ...
    @property
    def com(self) -> FloatArray: ...
    @property
    def com_velocity(self) -> FloatArray: ...
    @property
    def angular_momentum(self) -> FloatArray: ...

@final
class FootState:
    """One measured foot."""

    def __new__(
        cls, position: ArrayLike, yaw: float, vertical_speed: float, contact: Optional[bool] = None
    ) -> Self: ...
    @property
    def position(self) -> FloatArray: ...
    @property
    def yaw(self) -> float: ...
    @property
    def vertical_speed(self) -> float: ...
    @property
    def contact(self) -> Optional[bool]: ...

@final
class MeasuredState:
    """The centroidal state and the feet ``(left, right)``."""

    def __new__(cls, centroidal: CentroidalState, feet: Tuple[FootState, FootState]) -> Self: ...
    @property
    def centroidal(self) -> CentroidalState: ...
    @property
    def feet(self) -> Tuple[FootState, FootState]: ...

@final
class StepKind:
    """What a step is for."""

    Capture: ClassVar[StepKind]
    Closing: ClassVar[StepKind]
    def __int__(self) -> int: ...

@final
class PlannedStep:
    """A planned step."""

    @property
    def foot(self) -> int: ...
    @property
    def kind(self) -> StepKind: ...
    @property
    def target(self) -> FloatArray: ...

@final
class PlannerEvent:
    """What :meth:`StepPlanner.update` did this tick."""

    @property
    def kind(self) -> Literal["none", "started", "replanned", "landed"]: ...
    @property
    def step(self) -> Optional[PlannedStep]: ...
    @property
    def foot(self) -> Optional[int]: ...

@final
class ActiveSwing:
    """The swing in progress."""

    @property
    def step(self) -> PlannedStep: ...
    @property
    def trajectory(self) -> SwingTrajectory: ...
    @property
    def elapsed(self) -> float: ...
    @property
    def floor(self) -> float: ...

@final
class StepPlanner:
    """The step planner's state machine."""

    def __new__(cls, config: StepConfig) -> Self: ...
    def update(self, state: MeasuredState, dt: float) -> PlannerEvent:
        """One tick of ``dt`` s."""
    @property
    def limits(self) -> StepLimits: ...
    @property
    def swing(self) -> Optional[ActiveSwing]: ...
    @property
    def steps_taken(self) -> int: ...
    def inside_support(self, state: MeasuredState, point: ArrayLike, scale: float) -> bool: ...
    def clamp_to_reach(self, stance: FootState, foot: int, origin: ArrayLike) -> FloatArray: ...

def capture_point(state: CentroidalState, limits: StepLimits, spin: float) -> FloatArray:
    """The capture point with the body's spin (xy), ``(2,)``."""

def convex_hull(points: ArrayLike) -> FloatArray:
    """The convex hull, counter-clockwise, ``(m, 2)``."""

def inside_convex(hull: ArrayLike, point: ArrayLike) -> bool:
    """Whether ``point`` is inside or on the counter-clockwise convex polygon."""

# ---------------------------------------------------------------------------
# the torque QP
# ---------------------------------------------------------------------------
@disjoint_base
class ContactShape:
    """A contact's support: ``ContactShape.Point(edges)`` or
    ``ContactShape.Rectangle(half_length, half_width)``."""

    @final
    class Point(ContactShape):
        """A point contact in a friction pyramid of ``edges`` faces."""

        __match_args__ = ("edges",)
        def __new__(cls, edges: int) -> Self: ...
        @property
        def edges(self) -> int: ...

    @final
    class Rectangle(ContactShape):
        """A flat sole centred on the frame's origin."""

        __match_args__ = ("half_length", "half_width")
        def __new__(cls, half_length: float, half_width: float) -> Self: ...
        @property
        def half_length(self) -> float: ...
        @property
        def half_width(self) -> float: ...

@final
class TorqueContact:
    """A contact frame (z the surface normal into the robot) of the QP."""

    def __new__(cls, frame: str, shape: ContactShape, friction: float, min_normal_force: float = 0.0) -> Self: ...
    @property
    def frame(self) -> str: ...
    @property
    def shape(self) -> ContactShape: ...
    @property
    def friction(self) -> float: ...
    @property
    def min_normal_force(self) -> float: ...

@final
class TorqueQpParams:
    """The QP's fixed parameters; keywords override the defaults."""

    def __new__(
        cls,
        *,
        gravity: ArrayLike = ...,
        com_weight: float = ...,
        angular_momentum_weight: float = ...,
        posture_weight: float = ...,
        posture_stiffness: float = ...,
        posture_damping: float = ...,
        acceleration_regularization: float = ...,
        force_regularization: float = ...,
        inertia_weight: float = ...,
        inertia_stiffness: float = ...,
        inertia_damping: float = ...,
        contact_damping: float = ...,
        relax_effort_limits: bool = ...,
    ) -> Self: ...
    @property
    def gravity(self) -> FloatArray: ...
    @property
    def com_weight(self) -> float: ...
    @property
    def angular_momentum_weight(self) -> float: ...
    @property
    def posture_weight(self) -> float: ...
    @property
    def posture_stiffness(self) -> float: ...
    @property
    def posture_damping(self) -> float: ...
    @property
    def acceleration_regularization(self) -> float: ...
    @property
    def force_regularization(self) -> float: ...
    @property
    def inertia_weight(self) -> float: ...
    @property
    def inertia_stiffness(self) -> float: ...
    @property
    def inertia_damping(self) -> float: ...
    @property
    def contact_damping(self) -> float: ...
    @property
    def relax_effort_limits(self) -> bool: ...

@final
class TorqueState:
    """The measured state ``(q, base, qdot, v0)``."""

    def __new__(cls, q: ArrayLike, base: ArrayLike, qdot: ArrayLike, v0: ArrayLike) -> Self: ...
    @property
    def q(self) -> FloatArray: ...
    @property
    def base(self) -> FloatArray: ...
    @property
    def qdot(self) -> FloatArray: ...
    @property
    def v0(self) -> FloatArray: ...

@final
class FrameAccelerationTask:
    """A frame's body acceleration ``[alpha; a]`` (frame axes) toward a target."""

    def __new__(cls, frame: str, acceleration: ArrayLike, angular_weight: float, linear_weight: float) -> Self: ...
    @property
    def frame(self) -> str: ...
    @property
    def acceleration(self) -> FloatArray: ...
    @property
    def angular_weight(self) -> float: ...
    @property
    def linear_weight(self) -> float: ...

@final
class TorqueTargets:
    """This tick's task targets."""

    def __new__(
        cls,
        com_acceleration: ArrayLike,
        angular_momentum_rate: ArrayLike,
        nominal_q: ArrayLike,
        frames: Sequence[FrameAccelerationTask] = ...,
    ) -> Self: ...
    @property
    def com_acceleration(self) -> FloatArray: ...
    @property
    def angular_momentum_rate(self) -> FloatArray: ...
    @property
    def nominal_q(self) -> FloatArray: ...
    @property
    def frames(self) -> List[FrameAccelerationTask]: ...

@final
class TorqueSolution:
    """The solution of a tick."""

    @property
    def tau(self) -> FloatArray:
        """Joint torques, ``(nq,)``."""
    @property
    def nu_dot(self) -> FloatArray:
        """``[a0; qdd]``, ``(nv,)``."""
    @property
    def wrenches(self) -> FloatArray:
        """Contact wrenches ``[tau; f]`` in each contact's frame, ``(contacts, 6)``."""
    @property
    def effort_limits_relaxed(self) -> bool:
        """Whether the effort limits were left out of this tick."""
    @property
    def cop(self) -> List[Optional[FloatArray]]:
        """Each contact's CoP (xy in its frame) or ``None``."""

@final
class TorqueQp:
    """The torque-level whole-body QP."""

    def __new__(
        cls, model: Model, contacts: Sequence[TorqueContact], params: Optional[TorqueQpParams] = None
    ) -> Self: ...
    @property
    def contacts(self) -> List[TorqueContact]: ...
    @property
    def contact_active(self) -> List[bool]: ...
    def set_contact_active(self, index: int, active: bool) -> None: ...
    def solve(self, state: TorqueState, targets: TorqueTargets) -> TorqueSolution: ...

@final
class TorqueBalanceController:
    """The torque-level balance loop of Rust's ``TorqueBalanceController``."""

    def __new__(
        cls,
        model: Model,
        config: StepConfig,
        *,
        dt: float = 0.001,
        horizon: float = 0.05,
        capture_point_gain: float = 3.0,
        height_stiffness: float = 100.0,
        height_damping: float = 20.0,
        angular_momentum_damping: float = 5.0,
        hip_strategy: float = 1.0,
        cop_margin: float = 0.05,
        qp: Optional[TorqueQpParams] = None,
        friction: float = 0.7,
        min_normal_force: float = 5.0,
        swing_weight: float = 100.0,
        stepping: bool = True,
        upright: Optional[str] = None,
        upright_stiffness: float = 7.0,
        upright_weight: float = 10.0,
    ) -> Self: ...
    @staticmethod
    def from_toml(model: Model, config: StepConfig, text: str) -> TorqueBalanceController:
        """The controller with every setting from TOML text (Rust's ``TorqueBalanceSettings``)."""
    def settings_toml(self) -> str:
        """The settings as TOML text."""
    def tick(self, time: float, state: TorqueState) -> TorqueSolution: ...
    @property
    def last_event(self) -> PlannerEvent: ...
    @property
    def desired(self) -> DesiredMotion:
        """The last tick's desired motion (the regulator's)."""
    @property
    def planner(self) -> StepPlanner: ...
    @property
    def contact_active(self) -> List[bool]: ...
    @property
    def dt(self) -> float: ...
