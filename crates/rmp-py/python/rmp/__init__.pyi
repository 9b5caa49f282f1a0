"""Typed stub of ``rmp``: the Reaction Mass Pendulum reduced model of humanoids.

Conventions: twists and wrenches angular-first (``[w; v]``, ``[m; f]``);
``base`` is the 4x4 world-from-base transform ``T0``; the base velocity is the
body twist ``T0^-1 dT0/dt``; ``q`` follows :attr:`Model.joint_names`; SI units.

Every array argument accepts any real array-like convertible to float64; shapes,
finiteness and rigidity are checked before any work and violations raise
``rmp.InputError`` (a ``ValueError``) naming the argument (e.g. ``q must have
shape (28,), got (3,)``). Every exception rmp defines derives from
``rmp.Error`` and keeps ``ValueError`` as a base.
"""

# Annotations stay unevaluated, so that a tool that executes this stub (pdoc)
# accepts forward references such as `-> Kinematics`.
from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from typing import Any, Callable, Dict, List, Literal, Optional, Sequence, Tuple, Union, final

from typing_extensions import Self

import numpy as np
import numpy.typing as npt

from . import control as control

__all__ = [
    "ArrayLike",
    "FloatArray",
    "ForceLaw",
    "Error",
    "InputError",
    "Kinematics",
    "LogError",
    "ModelError",
    "PhysicsWarning",
    "Model",
    "ReduceResult",
    "ReactionWheelPendulum",
    "Rmp3d",
    "RmpState",
    "ShapingResult",
    "Trajectory",
    "UndefinedError",
    "__version__",
    "control",
    "reduce_log",
    "reduce_mcap",
    "reduce_to_file",
]

__version__: str

#: Anything numpy converts to a float64 array.
ArrayLike = npt.ArrayLike
#: Float64 numpy array returned by rmp.
FloatArray = npt.NDArray[np.float64]
#: Frames a CRB inertia can be expressed in.
_InertiaFrameName = Literal["world", "base", "centroidal"]

class Error(Exception):
    """Base class of every exception rmp defines."""

class InputError(Error, ValueError):
    """A bad argument: wrong shape or dtype, NaN / inf, a non-rigid transform,
    or a frame or joint name the model does not have."""

class ModelError(Error, ValueError):
    """A robot file is malformed, or does not describe a usable, physical robot."""

class UndefinedError(Error, ValueError):
    """A physical quantity is undefined at this state, e.g. no CoP while the
    robot does not push on the ground (flight), or no CoM for a massless robot."""

class LogError(Error, ValueError):
    """A robot log is not readable (not MCAP, corrupt structure) or lacks what
    the reduction needs (joint states, a base pose, a robot description)."""

class PhysicsWarning(UserWarning):
    """A robot file was loaded with something that is probably a mistake: a
    link inertia no rigid body has (not positive semi-definite, or violating
    the triangle inequality), an inverted joint range, a mimic joint without a
    movable leader; or left out of the model: an MJCF free body beside the
    robot (a prop). The model uses the file as given (as Pinocchio does);
    ``strict=True`` refuses it instead. Emitted once per occurrence at load."""

@final
class Model:
    """A robot model loaded from URDF or MJCF: a tree of rigid bodies with a
    floating (or fixed) base, the joint vector ``q`` of its movable 1-dof joints
    in :attr:`joint_names` order, and named frames (every URDF link; every MJCF
    body and named site).

    Immutable and thread-safe; the algorithms run with the GIL released.
    """

    # ---- construction ---------------------------------------------------
    @staticmethod
    def from_urdf(
        path: Union[str, "os.PathLike[str]"], floating_base: bool = True, *, strict: bool = False
    ) -> "Model":
        """Loads a robot from a URDF file.

        Args:
            path: the URDF file.
            floating_base: a free-floating base (default) or one fixed in the world.
            strict: refuse (``ValueError``) what is otherwise a :class:`PhysicsWarning`.

        Warns:
            PhysicsWarning: once per link whose inertia is not physical (used as
                given, as Pinocchio does), per inverted joint range and per
                mimic joint without a movable leader.

        Raises:
            FileNotFoundError: the file does not exist.
            ValueError: the URDF is malformed or not a robot tree, a mass is
                negative or a number NaN/inf; the message names the link,
                joint or value at fault.
        """

    @staticmethod
    def from_urdf_string(xml: str, floating_base: bool = True, *, strict: bool = False) -> "Model":
        """Builds a robot from URDF text.

        Warns:
            PhysicsWarning: as :meth:`from_urdf`.

        Raises:
            ValueError: malformed XML, unknown joint type, missing parent or
                child link, a cycle, several roots, duplicate names, negative or
                NaN mass, a total mass that is not positive, a zero joint axis,
                and (strict) what :class:`PhysicsWarning` reports; the message
                names it.
        """

    @staticmethod
    def from_mjcf(
        path: Union[str, "os.PathLike[str]"], floating_base: Optional[bool] = None, *, strict: bool = False
    ) -> "Model":
        """Loads a robot from an MJCF (MuJoCo XML) file; ``<include>`` files are
        read relative to the including file.

        ``q`` is MuJoCo's ``qpos - qpos0`` of the hinge and slide joints in
        :attr:`joint_names` order (MuJoCo's ``qpos`` order without the free
        joint); the base is the top-level body's frame (for a free joint,
        ``qpos[:3]`` and the ``w x y z`` quaternion ``qpos[3:7]``); every body
        and named site is a frame (a site named like a body is ``site:<name>``).

        Beside other free top-level bodies (props such as a ball), the robot
        is the free body with the most bodies; the others are left out.

        Args:
            path: the MJCF file.
            floating_base: ``None``: floating when the top-level body has a free
                joint, else fixed; ``True`` / ``False`` override.
            strict: refuse (``ValueError``) what is otherwise a :class:`PhysicsWarning`.

        Warns:
            PhysicsWarning: once per free top-level body left out (not the robot's).

        Raises:
            FileNotFoundError: the file does not exist.
            OSError: an included file or a mesh file cannot be read.
            ValueError: malformed MJCF, a mesh MuJoCo refuses, an hfield or SDF
                geom whose inertia is needed, an inertia MuJoCo rejects, and
                (strict) what :class:`PhysicsWarning` reports; the message names it.
        """

    @staticmethod
    def from_mjcf_string(
        xml: str,
        base_dir: Optional[Union[str, "os.PathLike[str]"]] = None,
        floating_base: Optional[bool] = None,
        *,
        strict: bool = False,
    ) -> "Model":
        """Builds a robot from MJCF text, its ``<include>`` files read relative
        to ``base_dir`` (default: the current directory); as :meth:`from_mjcf`.

        Warns:
            PhysicsWarning: as :meth:`from_mjcf`.

        Raises:
            ValueError: as for :meth:`from_mjcf`.
        """

    @staticmethod
    def from_osim(path: Union[str, "os.PathLike[str]"]) -> "Model":
        """Loads an OpenSim model (``.osim``, OpenSim 4.x). The base is the
        ground, fixed at the world origin: the world is OpenSim's ground frame
        (Y up, :attr:`gravity`) and the root joint's coordinates (``pelvis_tx``,
        ``pelvis_tilt``, ...) are in ``q``, in radians and meters. ``q`` holds
        the coordinates that are neither locked (they stay at their default)
        nor the dependent ones of a coordinate coupler (they follow); every
        body is a frame.

        Raises:
            FileNotFoundError: the file does not exist.
            ValueError: malformed XML, an OpenSim 3.x document, an unknown
                function or joint type (``BallJoint`` is not supported), a
                coordinate declared twice, a non-finite number; the message
                names the element and its line.
        """

    @staticmethod
    def from_osim_string(xml: str) -> "Model":
        """Builds a model from OpenSim model text; as :meth:`from_osim`."""

    @property
    def gravity(self) -> Optional[npt.NDArray[np.float64]]:
        """The gravity the robot file states, world coordinates ``(3,)``: an
        OpenSim model's ``<gravity>`` (``(0, -9.80665, 0)``, Y up); ``None`` for
        URDF and MJCF (Z up)."""

    @staticmethod
    def humanoid() -> "Model":
        """The humanoid shipped with rmp (28 joints, floating base, sole frames
        ``left_sole`` and ``right_sole``); needs no file or download."""

    # ---- properties -----------------------------------------------------
    @property
    def name(self) -> str:
        """The URDF robot name."""
    @property
    def floating_base(self) -> bool:
        """Whether the base floats freely."""
    @property
    def joint_names(self) -> list[str]:
        """Names of the joints of ``q`` in order: movable 1-dof joints (revolute,
        continuous, prismatic; not mimic joints), depth-first from the URDF root."""
    @property
    def link_names(self) -> list[str]:
        """Names of the bodies: the base link, then every link with a movable
        parent joint (links welded by fixed joints are merged into their body)."""
    @property
    def frame_names(self) -> list[str]:
        """Every frame :meth:`frame_pose` accepts: every URDF link, welded ones
        included (e.g. Talos' ``left_sole_link``)."""
    @property
    def nq(self) -> int:
        """The length of ``q``: one per 1-dof joint, four per ball joint (its
        unit quaternion ``w, x, y, z``, MuJoCo's ``qpos`` order)."""
    @property
    def nqdot(self) -> int:
        """The length of ``qd`` and ``qdd``: one per 1-dof joint, three per ball
        joint (its child-frame angular velocity); ``nq`` without ball joints."""
    @property
    def nv(self) -> int:
        """``6 + nqdot``: the length of ``[v0; qdot]`` and the Jacobians' column count."""
    @property
    def velocity_names(self) -> list[str]:
        """Names of the entries of ``qd``: :attr:`joint_names`, but a ball joint
        ``b`` is ``b_wx, b_wy, b_wz`` (its quaternion in ``q``: ``b_qw .. b_qz``)."""
    @property
    def ball_joints(self) -> list[str]:
        """The names of the ball joints (MJCF ``type="ball"``)."""
    @property
    def ball_joint_limits(self) -> FloatArray:
        """The ball joints' cone limits, shape ``(len(ball_joints),)``, in
        :attr:`ball_joints` order: each one's largest rotation angle from the
        identity (rad; MJCF ``range="0 angle"``, MuJoCo's ``jnt_range[:, 1]``),
        ``inf`` when unlimited."""
    def neutral(self) -> FloatArray:
        """The neutral ``q``, shape ``(nq,)``: zeros, ball joints at the identity
        quaternion ``(1, 0, 0, 0)``. A ball joint's quaternion must be a unit one
        (to 1e-6; it is used normalized): any other is an :class:`InputError`."""
    @property
    def total_mass(self) -> float:
        """Total mass ``M`` (kg)."""
    @property
    def joint_limits(self) -> FloatArray:
        """Joint limits, shape ``(nq, 2)``: ``[lower, upper]`` per joint of ``q``
        (``-inf, inf`` for continuous joints and a ball joint's quaternion
        entries: its cone is :attr:`ball_joint_limits`)."""

    # ---- crb_inertia ----------------------------------------------------
    def com(self, q: ArrayLike, base: ArrayLike) -> FloatArray:
        """The CoM ``r_G`` in world coordinates, shape ``(3,)``.

        Args:
            q: joint vector, shape ``(nq,)``.
            base: world-from-base 4x4 homogeneous transform.
        """

    def crb_inertia(self, q: ArrayLike, base: ArrayLike, frame: _InertiaFrameName = "world") -> FloatArray:
        """The composite-rigid-body inertia (eq. 12), 6x6, angular-first
        ``[[I, m S(c)], [-m S(c), m 1]]`` (eq. 9).

        Args:
            q: joint vector, shape ``(nq,)``.
            base: world-from-base 4x4 transform.
            frame: ``"world"`` (about the world origin, world axes), ``"base"``
                (about and along the base frame) or ``"centroidal"`` (about the
                CoM, world axes: block-diagonal ``diag(I_G, M 1)``).

        Raises:
            ValueError: an unknown ``frame``, or bad ``q`` / ``base``.
        """

    # ---- kinematics -----------------------------------------------------
    def kinematics(self, q: ArrayLike, base: ArrayLike) -> Kinematics:
        """Runs the forward kinematics once at ``(q, base)``, for several
        quantities at one configuration: ``k = model.kinematics(q, base)``, then
        ``k.com()``, ``k.crb_inertia(frame)``, ``k.frame_jacobian(name)``, ...
        (see :class:`Kinematics`), each equal to the one-shot method's result.

        Args:
            q: joint vector, shape ``(nq,)``, in :attr:`joint_names` order.
            base: world-from-base 4x4 homogeneous transform.
        """
    def frame_jacobian(self, name: str, q: ArrayLike, base: ArrayLike) -> FloatArray:
        """The body Jacobian of a link or frame, shape ``(6, nv)``: its body
        twist (angular-first) is ``J [v0; qdot]`` (base columns zero for a
        fixed base).

        Raises:
            InputError: unknown frame name, or bad ``q`` / ``base``.
        """
    def frame_pose(self, name: str, q: ArrayLike, base: ArrayLike) -> FloatArray:
        """The world pose (4x4) of a link or frame (a name of
        :attr:`frame_names` or :attr:`link_names`).

        Raises:
            ValueError: unknown frame name, or bad ``q`` / ``base``.
        """

    # ---- jacobian -------------------------------------------------------
    def com_jacobian(self, q: ArrayLike, base: ArrayLike) -> FloatArray:
        """The CoM Jacobian, shape ``(3, 6 + nq)``: ``dr_G/dt = J [v0; qdot]``,
        columns ``[base body twist (angular-first); qdot]`` (the base columns
        are zero for a fixed base)."""

    # ---- momentum -------------------------------------------------------
    def centroidal_momentum_matrix(self, q: ArrayLike, base: ArrayLike) -> FloatArray:
        """The centroidal momentum matrix ``A_G``, shape ``(6, 6 + nq)``:
        ``h_G = [k_G; l] = A_G [v0; qdot]``, the momentum about the CoM with
        world axes (rows angular, then linear), ``v0`` the base body twist."""

    def mechanical_connection(self, q: ArrayLike) -> FloatArray:
        """The mechanical connection ``A(q)``, shape ``(6, nq)``, of eq. 17:
        ``0h = 0I (v0 + A qdot)``, with ``0h`` and ``0I`` the momentum and CRB
        inertia about and along the base frame. ``-A qdot`` is the base twist
        that keeps the total momentum zero. Depends on ``q`` only."""

    # ---- ellipsoid ------------------------------------------------------
    def equimomental_ellipsoid(self, q: ArrayLike, base: ArrayLike) -> Tuple[FloatArray, FloatArray]:
        """The equimomental ellipsoid of the centroidal CRB inertia (eq. 18):
        the uniform solid ellipsoid of mass ``M`` at the CoM with the robot's
        rotational inertia, ``sigma_i = M (a_j^2 + a_k^2) / 5``.

        Returns:
            ``(semi_axes, rotation)``: ``semi_axes`` shape ``(3,)``, sorted
            decreasing; ``rotation`` 3x3, right-handed, its columns the
            principal axes in world coordinates (each of the first two with
            its largest-magnitude component positive; near-equal moments,
            within ``1e-9``: the pair closest to the world axes).
        """

    # ---- crb_inertia_jacobian -------------------------------------------
    def crb_inertia_jacobian(
        self,
        q: ArrayLike,
        base: ArrayLike,
        contacts: Union[None, str, Sequence[str]] = None,
        frame: _InertiaFrameName = "world",
    ) -> FloatArray:
        """The CRB inertia Jacobian (eqs. 24-37): the derivative of the
        strung-out 9-vector ``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)``.

        - no contact: shape ``(9, 6 + nq)``, columns ``[base perturbation
          T0^-1 dT0 (angular-first); dq]`` (free floating, eqs. 30-31);
        - one contact (single support, eqs. 32-35): ``(9, nq)``, the base
          moving so that the contact stays still;
        - two or more: ``(9, nq)``, the base eliminated through the first
          contact; ``J @ contact_nullspace(...)`` is the reduced Jacobian.

        ``frame``: ``"world"``, ``"centroidal"`` (rotational part about the
        CoM; the last three rows stay ``m c`` in world, ``M`` times the CoM
        Jacobian) or ``"base"`` (the base columns vanish).
        """

    def contact_nullspace(self, q: ArrayLike, base: ArrayLike, contacts: Union[str, Sequence[str]]) -> FloatArray:
        """An orthonormal basis ``N``, shape ``(nq, k)``, of the joint motions
        that keep every contact still (base eliminated through the first),
        by SVD: right at singular postures such as straight knees. The
        identity with fewer than two contacts."""

    # ---- shaping --------------------------------------------------------
    def shape_inertia(
        self,
        q0: ArrayLike,
        base0: ArrayLike,
        target_inertia: Optional[ArrayLike] = None,
        target_com: Optional[ArrayLike] = None,
        frame: _InertiaFrameName = "centroidal",
        contacts: Union[None, str, Sequence[str]] = None,
        active_joints: Union[None, str, Sequence[str]] = None,
        weights: Optional[ArrayLike] = None,
        max_iters: int = 200,
        tol: float = 1e-12,
    ) -> "ShapingResult":
        """Inertia shaping (section 5.3, eq. 38): joint angles (and, with a free
        floating base, a base pose) giving a desired rotational inertia and/or
        CoM while the contacts stay put.

        Damped least squares with adaptive damping; joint limits hold at every
        iterate; contacts are re-imposed exactly after every step. An
        unreachable target returns the best effort with ``converged = False``.

        Args:
            q0, base0: the start.
            target_inertia: desired 3x3 rotational inertia in ``frame`` (about
                the world origin, the base frame or the CoM).
            target_com: desired CoM ``(3,)`` in ``frame`` coordinates (world for
                ``"world"`` / ``"centroidal"``, base for ``"base"``).
            contacts: link or frame names held fixed in the world.
            active_joints: joint names that may move (default all).
            weights: ``(9,)`` weights of ``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx,
                m cy, m cz)``; a zero deselects a component.
            max_iters, tol: iteration limit; converged when the relative
                cost (see :class:`ShapingResult`) reaches ``tol`` (``1e-12``:
                about ``1e-6`` of the robot's scale).

        Raises:
            ValueError: a non-physical or NaN target, no target, unknown
                contacts or joints, bad ``q0`` / ``base0``.
        """

    # ---- centroidal_momentum --------------------------------------------
    def centroidal_momentum(self, q: ArrayLike, base: ArrayLike, qd: ArrayLike, base_twist: ArrayLike) -> FloatArray:
        """The centroidal momentum ``h_G = [k_G; l]``, shape ``(6,)`` (about the
        CoM, world axes); ``base_twist`` is the base body twist, angular-first."""

    def centroidal_momentum_rate(
        self, q: ArrayLike, base: ArrayLike, qd: ArrayLike, base_twist: ArrayLike, qdd: ArrayLike, base_acc: ArrayLike
    ) -> FloatArray:
        """The analytic rate ``dh_G/dt = [dk_G/dt; dl/dt]``, shape ``(6,)``: one
        recursive pass, no finite differences; ``base_acc`` is the time
        derivative of ``base_twist``. It equals the total external wrench about
        the CoM (Newton-Euler)."""

    # ---- mass_matrix / bias_forces ----------------------------------------
    def mass_matrix(self, q: ArrayLike, base: ArrayLike) -> FloatArray:
        """The joint-space mass matrix ``M(q)`` (CRBA), kinetic energy
        ``1/2 nu^T M nu``: shape ``(6 + nq, 6 + nq)`` with a floating base
        (``nu = [v0; qd]``, ``v0`` the base body twist, angular-first),
        ``(nq, nq)`` with a fixed base. Independent of ``base``."""

    def bias_forces(
        self, q: ArrayLike, base: ArrayLike, qd: ArrayLike, base_twist: ArrayLike, gravity: Optional[ArrayLike] = None
    ) -> FloatArray:
        """The bias forces ``h = C(q, nu) nu + g(q)`` (RNEA at zero
        acceleration), so that ``M dnu/dt + h = tau``: shape ``(6 + nq,)``
        with a floating base (the base wrench ``[moment; force]`` in the base
        frame first), ``(nq,)`` with a fixed one. ``gravity`` is world
        coordinates, default ``(0, 0, -9.81)``."""

    def inverse_dynamics(
        self,
        q: ArrayLike,
        base: ArrayLike,
        qd: ArrayLike,
        base_twist: ArrayLike,
        qdd: ArrayLike,
        base_acc: ArrayLike,
        gravity: Optional[ArrayLike] = None,
    ) -> FloatArray:
        """Inverse dynamics ``tau = M(q) dnu/dt + h(q, nu)`` (RNEA), ordered as
        :meth:`bias_forces`; ``base_acc`` is the time derivative of ``base_twist``."""

    # ---- cop ------------------------------------------------------------
    def center_of_pressure(
        self,
        q: ArrayLike,
        base: ArrayLike,
        qd: ArrayLike,
        base_twist: ArrayLike,
        qdd: ArrayLike,
        base_acc: ArrayLike,
        gravity: Optional[ArrayLike] = None,
        normal: Optional[ArrayLike] = None,
        ground_height: float = 0.0,
    ) -> Tuple[FloatArray, FloatArray, float]:
        """The CoP, the ground reaction ``f_r = M (r_G'' - g)`` and the normal
        reaction moment ``normal . m_r`` (appendix 8.1) on the plane
        ``normal . x = ground_height``. Defaults: ``gravity = (0, 0, -9.81)``,
        ``normal = (0, 0, 1)``.

        Returns:
            ``(cop (3,), f_r (3,), m_n)``.

        Raises:
            UndefinedError: ``normal . f_r <= 0``: the robot does not push on the
                ground (flight), so there is no CoP.
        """

    # ---- rmp_state ------------------------------------------------------
    def rmp_state(
        self,
        q: ArrayLike,
        base: ArrayLike,
        cop: Optional[ArrayLike] = None,
        previous: Optional["RmpState"] = None,
        qd: Optional[ArrayLike] = None,
        base_twist: Optional[ArrayLike] = None,
        normal: Optional[ArrayLike] = None,
        ground_height: float = 0.0,
    ) -> "RmpState":
        """The RMP (Table 1, 3D) of the robot with its CoP at ``cop`` (on the
        ground plane); ``cop=None`` gives the flight state (``flight`` true,
        CoP and leg NaN). Pass the previous sample's state as ``previous`` to
        keep the axes from flipping or swapping, the quaternion's sign and the
        angles continuous. With ``qd`` (and ``base_twist``, default zero) the
        state carries ``angular_momentum`` ``k_G`` and ``angular_velocity``
        ``I_G^-1 k_G`` (world axes)."""

    # ---- batch ----------------------------------------------------------
    def com_batch(self, Q: ArrayLike, bases: ArrayLike) -> FloatArray:
        """:meth:`com` for ``N`` configurations, equal to the bit to :meth:`com`
        of each: ``Q`` ``(N, nq)``, ``bases`` ``(N, 4, 4)`` or one ``(4, 4)``;
        returns ``(N, 3)``. The configurations go through the kinematic tree
        side by side in vector lanes (``rmp_core::batch``), in chunks of 64,
        the chunks in parallel, with the GIL released."""

    def crb_inertia_batch(self, Q: ArrayLike, bases: ArrayLike, frame: _InertiaFrameName = "world") -> FloatArray:
        """:meth:`crb_inertia` for ``N`` configurations, equal to the bit to
        :meth:`crb_inertia` of each (vector lanes, chunks of 64 in parallel,
        GIL released, as :meth:`com_batch`): ``(N, 6, 6)``."""

    def crb_inertia_jacobian_batch(
        self,
        Q: ArrayLike,
        bases: ArrayLike,
        contacts: Union[None, str, Sequence[str]] = None,
        frame: _InertiaFrameName = "world",
    ) -> FloatArray:
        """:meth:`crb_inertia_jacobian` for ``N`` configurations (one
        :meth:`crb_inertia_jacobian` per configuration, in parallel, GIL
        released): ``(N, 9, 6 + nq)`` without contacts, else ``(N, 9, nq)``."""

    def rmp_sample_batch(
        self,
        Q: ArrayLike,
        bases: ArrayLike,
        Qd: ArrayLike,
        base_twists: ArrayLike,
        Qdd: ArrayLike,
        base_accs: ArrayLike,
        sequence: bool = True,
        gravity: Optional[ArrayLike] = None,
        normal: Optional[ArrayLike] = None,
        ground_height: float = 0.0,
    ) -> Dict[str, npt.NDArray[Any]]:
        """The RMP sample of ``N`` states: for each, what
        :meth:`center_of_pressure` and :meth:`rmp_state` (with ``qd``) give,
        in chunks of 64 side by side in vector lanes, one thread, GIL
        released. ``Q`` ``(N, nq)``, ``bases`` ``(N, 4, 4)`` or ``(4, 4)``,
        ``Qd`` and ``Qdd`` ``(N, nqdot)``, ``base_twists`` and ``base_accs``
        ``(N, 6)``; with ``sequence`` each row is continuous with the one
        before (``previous`` of :meth:`rmp_state`).

        Returns:
            Arrays with one row per sample: ``coordinates`` ``(N, 11)``;
            ``com``, ``cop``, ``force``, ``semi_axes``, ``angular_momentum``,
            ``angular_velocity`` ``(N, 3)``; ``rotation`` ``(N, 3, 3)``;
            ``quaternion`` ``(N, 4)`` (x, y, z, w); ``tilt`` ``(N, 2)``;
            ``normal_moment``, ``moment_gap`` ``(N,)``; ``momentum``,
            ``momentum_rate`` ``(N, 6)``; ``flight`` ``(N,)`` bool (then CoP,
            force, normal moment and leg coordinates are NaN).

        Raises:
            ValueError: bad shapes or values; UndefinedError / ValueError for
                the first sample the RMP is not defined for (``sample i: ...``).
        """

@final
class Kinematics:
    """The forward kinematics of a model at one configuration, made by
    :meth:`Model.kinematics`. Every method reads from it without running the
    kinematics again, and returns exactly (to the bit) what the one-shot
    method of :class:`Model` returns for the same ``q`` and ``base``.
    Immutable and thread-safe."""

    @property
    def model(self) -> Model:
        """The model these kinematics belong to."""
    @property
    def q(self) -> FloatArray:
        """The joint vector they were evaluated at (a copy), shape ``(nq,)``."""
    @property
    def base(self) -> FloatArray:
        """The world-from-base 4x4 transform they were evaluated at (a copy)."""
    def com(self) -> FloatArray:
        """The CoM ``r_G`` in world coordinates, shape ``(3,)``: as :meth:`Model.com`."""
    def crb_inertia(self, frame: _InertiaFrameName = "world") -> FloatArray:
        """The CRB inertia (eq. 12), 6x6, angular-first: as :meth:`Model.crb_inertia`."""
    def frame_pose(self, name: str) -> FloatArray:
        """The world pose (4x4) of a link or frame: as :meth:`Model.frame_pose`."""
    def frame_jacobian(self, name: str) -> FloatArray:
        """The body Jacobian of a link or frame, shape ``(6, nv)``: as :meth:`Model.frame_jacobian`."""
    def com_jacobian(self) -> FloatArray:
        """The CoM Jacobian, shape ``(3, nv)``: as :meth:`Model.com_jacobian`."""
    def centroidal_momentum_matrix(self) -> FloatArray:
        """The centroidal momentum matrix ``A_G``, shape ``(6, nv)``: as
        :meth:`Model.centroidal_momentum_matrix`."""
    def equimomental_ellipsoid(self) -> Tuple[FloatArray, FloatArray]:
        """The equimomental ellipsoid (eq. 18), ``(semi_axes, rotation)``: as
        :meth:`Model.equimomental_ellipsoid`."""

# ---------------------------------------------------------------------------
# the RMP as a mechanical model (section 4)
# ---------------------------------------------------------------------------
@final
class Trajectory:
    """A sampled motion returned by ``simulate``: sample ``i`` is the state at
    time ``t[i]`` (``t[0] = 0`` is the initial state)."""

    @property
    def t(self) -> FloatArray:
        """Sample times (s), shape ``(N,)``."""
    @property
    def x(self) -> FloatArray:
        """Generalized coordinates, shape ``(N, n)``."""
    @property
    def xd(self) -> FloatArray:
        """Generalized velocities, shape ``(N, n)``."""
    @property
    def energy(self) -> FloatArray:
        """Mechanical energy ``E_k + E_p`` at each sample, shape ``(N,)`` (without
        the work of the applied forces)."""
    def __len__(self) -> int: ...

#: ``forces`` of ``simulate``: None (passive), a constant array, or ``f(t, x, xd)``.
ForceLaw = Union[None, ArrayLike, Callable[[float, FloatArray, FloatArray], ArrayLike]]

@final
class ReactionWheelPendulum:
    """The 2D reaction wheel pendulum of section 4.2 (eqs. 19-23): a massless
    telescopic leg from the CoP (the origin) to the CoM and a bar of two point
    masses ``M/2`` at ``+-r`` about the CoM (rotational inertia ``M r^2``).

    Coordinates ``x = (theta, alpha, r_l, r)``: leg elevation, bar angle
    relative to the leg, leg length, bar half-length. Forces
    ``(tau_theta, tau, f_l, f)``. ``y`` is up, gravity ``(0, -g)``. Uses the
    corrected eq. 19 and balance torque ``tau = -M g r_l cos(theta_c)``.
    """

    def __new__(cls, mass: float, gravity: float = 9.81) -> Self:
        """Raises ``ValueError`` unless ``mass > 0`` and both are finite."""
    @property
    def mass(self) -> float:
        """Total mass ``M`` (kg)."""
    @property
    def gravity(self) -> float:
        """Gravity ``g`` (m/s^2)."""
    def inverse_dynamics(self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike) -> FloatArray:
        """Forces ``(tau_theta, tau, f_l, f)``, shape ``(4,)``, for accelerations ``xdd`` (eqs. 20-23)."""
    def forward_dynamics(self, x: ArrayLike, xd: ArrayLike, forces: ArrayLike) -> FloatArray:
        """Accelerations ``xdd``, shape ``(4,)``; ``ValueError`` at a singular
        mass matrix (``r_l = 0`` or ``r = 0``)."""
    def mass_matrix(self, x: ArrayLike) -> FloatArray:
        """Mass matrix ``M(x)``, 4x4."""
    def bias_forces(self, x: ArrayLike, xd: ArrayLike) -> FloatArray:
        """Bias forces ``b``: ``forces = M(x) xdd + b``."""
    def energy(self, x: ArrayLike, xd: ArrayLike) -> float:
        """Mechanical energy ``E_k + E_p`` (J)."""
    def kinetic_energy(self, x: ArrayLike, xd: ArrayLike) -> float:
        """Kinetic energy (corrected eq. 19)."""
    def potential_energy(self, x: ArrayLike) -> float:
        """``M g r_l sin(theta)``."""
    def balance_torque(self, theta: float, leg_length: float) -> float:
        """The wheel torque ``-M g r_l cos(theta_c)`` holding the leg still at
        ``theta_c`` with ``tau_theta = 0``."""
    def com_position(self, x: ArrayLike) -> FloatArray:
        """CoM relative to the CoP, shape ``(2,)``."""
    def point_mass_positions(self, x: ArrayLike) -> FloatArray:
        """The two point masses ``[p+, p-]``, shape ``(2, 2)``."""
    def centroidal_angular_momentum(self, x: ArrayLike, xd: ArrayLike) -> float:
        """``k_G = M r^2 (theta' + alpha')``."""
    def ground_reaction_force(self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike) -> FloatArray:
        """``f_r = M (r_G'' - g)``, shape ``(2,)``."""
    def simulate(
        self, x0: ArrayLike, xd0: ArrayLike, duration: float = 2.0, dt: float = 1e-3, forces: ForceLaw = None
    ) -> Trajectory:
        """Fixed-step RK4 from ``(x0, xd0)``; ``forces`` is None (passive), a
        constant ``(4,)`` array or ``forces(t, x, xd)``. An exception raised by
        ``forces`` propagates; a singular state raises ``ValueError``."""

@final
class Rmp3d:
    """The 3D Reaction Mass Pendulum of Table 1 with its own Lagrangian
    dynamics: a massless leg from the CoP to the CoM and an ellipsoid body of
    six point masses ``M/6`` at ``+-r_k`` along its principal axes.

    Coordinates (11): ``r1, r2, r3, alpha, beta, gamma, r_l, theta, phi,
    x_cop, y_cop`` (``R = Rz(alpha) Ry(beta) Rx(gamma)``). Actuator forces (9):
    ``f1, f2, f3, tau1, tau2, tau3, f_l, tau_theta, tau_phi``; the CoP is a
    kinematic input. ``z`` up, gravity ``(0, 0, -g)``.
    """

    def __new__(cls, mass: float, gravity: float = 9.81) -> Self:
        """Raises ``ValueError`` unless ``mass > 0`` and both are finite."""
    @property
    def mass(self) -> float:
        """Total mass ``M`` (kg)."""
    @property
    def gravity(self) -> float:
        """Gravity ``g`` (m/s^2)."""
    def inverse_dynamics(self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike) -> FloatArray:
        """The 11 generalized forces: nine actuator forces, then the horizontal
        ground reaction ``R_x, R_y``."""
    def forward_dynamics(
        self, x: ArrayLike, xd: ArrayLike, forces: ArrayLike, cop_acceleration: Optional[ArrayLike] = None
    ) -> FloatArray:
        """All 11 accelerations under the nine actuator ``forces``, the CoP
        accelerating at ``cop_acceleration`` (default zero); ``ValueError`` at a
        singular configuration."""
    def mass_matrix(self, x: ArrayLike) -> FloatArray:
        """Mass matrix ``M(x)``, 11x11 (rank 9)."""
    def bias_forces(self, x: ArrayLike, xd: ArrayLike) -> FloatArray:
        """Bias forces ``b``: ``forces = M(x) xdd + b``."""
    def energy(self, x: ArrayLike, xd: ArrayLike) -> float:
        """Mechanical energy (J)."""
    def kinetic_energy(self, x: ArrayLike, xd: ArrayLike) -> float:
        """``1/2 xd^T M(x) xd``."""
    def potential_energy(self, x: ArrayLike) -> float:
        """``M g r_l sin(theta)``."""
    def body_rotation(self, x: ArrayLike) -> FloatArray:
        """``Rz(alpha) Ry(beta) Rx(gamma)``, 3x3."""
    def com_position(self, x: ArrayLike) -> FloatArray:
        """The CoM, shape ``(3,)``."""
    def point_mass_positions(self, x: ArrayLike) -> FloatArray:
        """The six point masses, shape ``(6, 3)``."""
    def centroidal_inertia(self, x: ArrayLike) -> FloatArray:
        """Rotational inertia about the CoM (world axes), 3x3."""
    def centroidal_angular_momentum(self, x: ArrayLike, xd: ArrayLike) -> FloatArray:
        """Angular momentum about the CoM, shape ``(3,)``."""
    def ground_reaction_force(self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike) -> FloatArray:
        """``f_r = M (r_G'' - g)``, shape ``(3,)``."""
    def simulate(
        self, x0: ArrayLike, xd0: ArrayLike, duration: float = 2.0, dt: float = 1e-3, forces: ForceLaw = None
    ) -> Trajectory:
        """Fixed-step RK4; ``forces`` is None, a constant ``(9,)`` array or
        ``forces(t, x, xd)``; the CoP moves with zero acceleration. Integrated
        in a singularity-free chart (Cartesian leg vector, quaternion), so it
        runs from and through ``theta = pi/2``; reported in Table 1
        coordinates (``phi`` held on a vertical leg, undefined rates NaN)."""

# ---------------------------------------------------------------------------
# inertia shaping
# ---------------------------------------------------------------------------
@final
class ShapingResult:
    """The outcome of :meth:`Model.shape_inertia`."""

    @property
    def q(self) -> FloatArray:
        """Final joint vector ``(nq,)``, within the URDF limits."""
    @property
    def base(self) -> FloatArray:
        """Final base pose, 4x4."""
    @property
    def converged(self) -> bool:
        """Whether the cost reached ``tol``."""
    @property
    def termination(self) -> Literal["converged", "stalled", "iteration_limit", "contacts_not_held"]:
        """Why the solver stopped (``"stalled"``: no step lowers the cost, a
        local minimum or an unreachable target; ``"contacts_not_held"``: the
        contacts could not be held to 1e-12)."""
    @property
    def iterations(self) -> int:
        """Accepted iterations."""
    @property
    def cost(self) -> FloatArray:
        """The relative cost (weighted Frobenius inertia error over
        ``(M L^2)^2`` plus weighted CoM error over ``(M L)^2``, ``L`` the
        robot's RMS radius) before the first and after each accepted
        iteration, ``(iterations + 1,)``."""
    @property
    def contact_residual(self) -> float:
        """Largest contact pose error at the result (m and rad): at most 1e-12
        unless ``termination == "contacts_not_held"``."""

# ---------------------------------------------------------------------------
# the RMP state
# ---------------------------------------------------------------------------
@final
class RmpState:
    """The RMP of a robot at one instant (Table 1, 3D), from :meth:`Model.rmp_state`.

    ``CoM = CoP + leg_length (cos(theta) cos(phi), cos(theta) sin(phi), sin(theta))``
    (ground basis; world axes on the default ground); the centroidal inertia is
    that of three pairs of point masses ``M/6`` at ``+-r_k`` along the columns
    of ``rotation = Rz(alpha) Ry(beta) Rx(gamma)``. Axis order and signs: the
    signed permutation closest to ``previous.rotation`` (or to the world axes
    without a previous state); angles unwrapped to stay continuous.
    """

    #: Names of :attr:`coordinates`, in Table 1 order.
    coordinate_names: list[str]

    @property
    def coordinates(self) -> FloatArray:
        """``(r1, r2, r3, alpha, beta, gamma, r_l, theta, phi, x_cop, y_cop)``, shape ``(11,)``."""
    @property
    def mass(self) -> float:
        """Total mass ``M``."""
    @property
    def com(self) -> FloatArray:
        """CoM, world coordinates ``(3,)``."""
    @property
    def cop(self) -> FloatArray:
        """CoP on the ground, world coordinates ``(3,)``."""
    @property
    def radii(self) -> FloatArray:
        """``(r1, r2, r3)`` along the columns of :attr:`rotation`."""
    @property
    def semi_axes(self) -> FloatArray:
        """Equimomental ellipsoid semi-axes ``sqrt(5/3) radii`` (eq. 18)."""
    @property
    def rotation(self) -> FloatArray:
        """Principal axes as the columns of a rotation (world), 3x3."""
    @property
    def alpha(self) -> float:
        """Z-Y-X Euler angle about world z (rad)."""
    @property
    def beta(self) -> float:
        """Z-Y-X Euler angle about the intermediate y (rad)."""
    @property
    def gamma(self) -> float:
        """Z-Y-X Euler angle about the body x (rad)."""
    @property
    def quaternion(self) -> FloatArray:
        """The principal axes as a unit quaternion ``(x, y, z, w)`` ``(4,)``, sign continuous with ``previous`` (else ``w >= 0``)."""
    @property
    def tilt(self) -> FloatArray:
        """The unit leg vector's components along the ground's x and y axes ``(2,)``: smooth through upright (NaN in flight)."""
    @property
    def phi_held(self) -> bool:
        """Whether ``phi`` is held at the previous value (tilt norm below 0.01, released above 0.02)."""
    @property
    def moment_gap(self) -> float:
        """Smallest relative gap between the principal moments, ``min |sigma_i - sigma_j| / max sigma``."""
    @property
    def flight(self) -> bool:
        """No CoP (flight): the CoP and leg fields are NaN."""
    @property
    def angular_momentum(self) -> Optional[FloatArray]:
        """Centroidal angular momentum ``k_G`` (world) ``(3,)`` when ``qd`` was given, else ``None``."""
    @property
    def angular_velocity(self) -> Optional[FloatArray]:
        """``I_G^-1 k_G`` (world, rad/s) ``(3,)`` when ``qd`` was given, else ``None``."""
    @property
    def leg_length(self) -> float:
        """``|CoM - CoP|`` (m); NaN in flight."""
    @property
    def theta(self) -> float:
        """Leg elevation above the ground (rad)."""
    @property
    def phi(self) -> float:
        """Leg azimuth about the normal from the ground's x axis (rad)."""
    @property
    def x_cop(self) -> float:
        """CoP along the ground's x axis (m)."""
    @property
    def y_cop(self) -> float:
        """CoP along the ground's y axis (m)."""
    @property
    def ground_basis(self) -> FloatArray:
        """``[x_g, y_g, n]`` (columns)."""
    def centroidal_inertia(self) -> FloatArray:
        """The six point masses' rotational inertia about the CoM (the robot's), 3x3."""

# ---------------------------------------------------------------------------
# ROS 2 logs
# ---------------------------------------------------------------------------
def reduce_log(
    path: Union[str, "os.PathLike[str]"],
    urdf: Union[None, str, "os.PathLike[str]"] = None,
    joints_topic: Union[None, str, Sequence[str]] = None,
    base_topic: Optional[str] = None,
    base_frame: Optional[str] = None,
    world_frame: Optional[str] = None,
    fixed_base: bool = False,
    ground_height: float = 0.0,
    start: Optional[int] = None,
    end: Optional[int] = None,
    strict: bool = False,
    model: Union[None, str, "os.PathLike[str]"] = None,
    grf: Union[None, str, "os.PathLike[str]"] = None,
    speeds: Union[None, str, "os.PathLike[str]"] = None,
    angles: Optional[Literal["deg", "rad"]] = None,
) -> ReduceResult:
    """Reduces a ROS 2 log (a ``.mcap`` file, a ``.db3`` file or a rosbag2
    bag directory; ``sensor_msgs/JointState`` plus a base pose from ``/tf``,
    ``PoseStamped`` or ``Odometry``) to the RMP at every joint-state sample,
    with the same Rust code as ``rmp-cli reduce`` and the GIL released.
    ``joints_topic``: a topic or a list, merged by time (a joint missing from
    one message takes its latest value); ``None``: every JointState topic.

    Returns a :class:`ReduceResult` (attributes, also items as in a dict) of
    numpy arrays, one row per sample: ``log_time``,
    ``stamp`` (ns), ``time`` (s from the first sample), ``mass``, ``com``,
    ``cop``, ``inertia`` (N, 3, 3), ``semi_axes``, ``rotation`` (N, 3, 3),
    ``orientation`` (N, 4; x, y, z, w), ``leg_length``, ``theta``, ``phi``,
    ``coordinates`` (N, 11), ``angular_momentum``, ``tilt`` (N, 2),
    ``moment_gap``, ``angular_velocity`` (N, 3), ``measured_cop`` and
    ``measured_force`` (N, 3; the force plates', NaN without ``grf``),
    ``flight`` (bool); plus ``coordinate_names``,
    ``frame``, ``info`` (provenance, counts, skipped, damage) and
    ``warnings``. A truncated log is reduced as far as it reads (with a
    warning and ``info["damage"]``).

    An OpenSim motion table (``path`` ending in ``.mot`` / ``.sto``) is
    reduced with its ``.osim`` model (``model=`` or ``urdf=``), optionally its
    force plates (``grf=``, an external-loads ``.mot``), its speeds
    (``speeds=``) and an angle unit overriding the files' ``inDegrees``
    (``angles=``); outputs are in a Z-up world (OpenSim's Y-up ground turned
    +90 degrees about x: x forward, y = -OpenSim z, z = OpenSim y).

    Raises:
        FileNotFoundError: the log or the URDF does not exist (and the rest of
            the ``OSError`` family for files that cannot be read).
        LogError: not a ROS 2 log, no joint states, joints missing from the log, no
            sample reduced.
        ModelError: an unusable URDF.
        InputError: bad arguments (``start`` after ``end``, ...).
    """

reduce_mcap = reduce_log
"""The earlier name of :func:`reduce_log`."""

def reduce_to_file(
    path: Union[str, "os.PathLike[str]"],
    output: Union[str, "os.PathLike[str]"],
    urdf: Union[None, str, "os.PathLike[str]"] = None,
    joints_topic: Union[None, str, Sequence[str]] = None,
    base_topic: Optional[str] = None,
    base_frame: Optional[str] = None,
    world_frame: Optional[str] = None,
    fixed_base: bool = False,
    ground_height: float = 0.0,
    start: Optional[int] = None,
    end: Optional[int] = None,
    strict: bool = False,
    log_column: Optional[str] = None,
    model: Union[None, str, "os.PathLike[str]"] = None,
    grf: Union[None, str, "os.PathLike[str]"] = None,
    speeds: Union[None, str, "os.PathLike[str]"] = None,
    angles: Optional[Literal["deg", "rad"]] = None,
) -> Dict[str, Any]:
    """Reduces a log as :func:`reduce_log` does, streaming the trajectory into
    ``output`` (``.csv``, ``.parquet``, else MCAP) with bounded memory; returns
    ``{"info": ..., "warnings": [...]}``. ``log_column`` (Parquet only): a
    first column ``log`` holding this value on every row."""

class ReduceResult(Mapping[str, Any]):
    """The RMP at every joint-state sample of a log, one row per sample; every
    attribute is also an item (``result["com"]``)."""

    log_time: npt.NDArray[np.uint64]
    stamp: npt.NDArray[np.uint64]
    time: FloatArray
    mass: FloatArray
    com: FloatArray
    cop: FloatArray
    measured_cop: FloatArray
    measured_force: FloatArray
    inertia: FloatArray
    semi_axes: FloatArray
    orientation: FloatArray
    moment_gap: FloatArray
    leg_length: FloatArray
    theta: FloatArray
    phi: FloatArray
    tilt: FloatArray
    coordinates: FloatArray
    angular_momentum: FloatArray
    angular_velocity: FloatArray
    flight: npt.NDArray[np.bool_]
    rotation: FloatArray
    coordinate_names: List[str]
    frame: str
    info: Dict[str, Any]
    warnings: List[str]
    def __init__(
        self,
        log_time: npt.NDArray[np.uint64],
        stamp: npt.NDArray[np.uint64],
        time: FloatArray,
        mass: FloatArray,
        com: FloatArray,
        cop: FloatArray,
        measured_cop: FloatArray,
        measured_force: FloatArray,
        inertia: FloatArray,
        semi_axes: FloatArray,
        orientation: FloatArray,
        moment_gap: FloatArray,
        leg_length: FloatArray,
        theta: FloatArray,
        phi: FloatArray,
        tilt: FloatArray,
        coordinates: FloatArray,
        angular_momentum: FloatArray,
        angular_velocity: FloatArray,
        flight: npt.NDArray[np.bool_],
        rotation: FloatArray,
        coordinate_names: List[str],
        frame: str,
        info: Dict[str, Any],
        warnings: List[str],
    ) -> None: ...
    def __getitem__(self, key: str) -> Any: ...
    def __iter__(self) -> Iterator[str]: ...
    def __len__(self) -> int: ...
