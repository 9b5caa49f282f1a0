"""Typed stub of ``rmp``: the Reaction Mass Pendulum reduced model of humanoids.

Conventions: twists and wrenches angular-first (``[w; v]``, ``[m; f]``);
``base`` is the 4x4 world-from-base transform ``T0``; the base velocity is the
body twist ``T0^-1 dT0/dt``; ``q`` follows :attr:`Model.joint_names`; SI units.

Every array argument accepts any real array-like convertible to float64; shapes,
finiteness and rigidity are checked before any work and violations raise
``ValueError`` naming the argument (e.g. ``q must have shape (28,), got (3,)``).
"""

import os
from typing import Literal, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: Anything numpy converts to a float64 array.
ArrayLike = npt.ArrayLike
#: Float64 numpy array returned by rmp.
FloatArray = npt.NDArray[np.float64]
#: Frames a CRB inertia can be expressed in.
InertiaFrameName = Literal["world", "base", "centroidal"]

class Model:
    """A robot model loaded from URDF: a tree of rigid bodies with a floating
    (or fixed) base, the joint vector ``q`` of its movable 1-dof joints in
    :attr:`joint_names` order, and named frames for every URDF link.

    Immutable and thread-safe; the algorithms run with the GIL released.
    """

    # ---- construction ---------------------------------------------------
    @staticmethod
    def from_urdf(path: Union[str, "os.PathLike[str]"], floating_base: bool = True) -> "Model":
        """Loads a robot from a URDF file.

        Args:
            path: the URDF file.
            floating_base: a free-floating base (default) or one fixed in the world.

        Raises:
            FileNotFoundError: the file does not exist.
            ValueError: the URDF is malformed or not a physical robot tree; the
                message names the link, joint or value at fault.
        """

    @staticmethod
    def from_urdf_string(xml: str, floating_base: bool = True) -> "Model":
        """Builds a robot from URDF text.

        Raises:
            ValueError: malformed XML, unknown joint type, missing parent or
                child link, a cycle, several roots, duplicate names, negative or
                NaN mass, an inertia that is not positive definite or violates
                the triangle inequality, a zero joint axis; the message names it.
        """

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
        """``n``, the length of ``q``."""
    @property
    def total_mass(self) -> float:
        """Total mass ``M`` (kg)."""
    @property
    def joint_limits(self) -> FloatArray:
        """URDF limits, shape ``(nq, 2)``: ``[lower, upper]`` per joint of ``q``
        (``-inf, inf`` for continuous joints)."""

    # ---- crb_inertia ----------------------------------------------------
    def com(self, q: ArrayLike, base: ArrayLike) -> FloatArray:
        """The CoM ``r_G`` in world coordinates, shape ``(3,)``.

        Args:
            q: joint vector, shape ``(nq,)``.
            base: world-from-base 4x4 homogeneous transform.
        """

    def crb_inertia(self, q: ArrayLike, base: ArrayLike, frame: InertiaFrameName = "world") -> FloatArray:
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
            principal axes in world coordinates (the first two pointing to
            ``z >= 0``).
        """
