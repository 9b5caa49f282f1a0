"""Balance control: the bindings of the Rust crate ``rmp-control``, with its
names and shapes.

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

