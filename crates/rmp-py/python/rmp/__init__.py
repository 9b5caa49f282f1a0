"""rmp: the Reaction Mass Pendulum (Lee & Goswami) reduced model of humanoid robots.

A robot loaded from URDF is reduced at each instant to a CoP, a CoM and the
equimomental ellipsoid of its centroidal composite-rigid-body (CRB) inertia.

Conventions
-----------
* Twists and wrenches are angular-first: ``v = [w; v]``, ``f = [m; f]``.
* Spatial inertia about a frame: ``[[I, m S(c)], [-m S(c), m 1]]`` (eq. 9).
* ``base`` is the 4x4 homogeneous transform world-from-base ``T0``; the base
  velocity is the body twist ``T0^-1 dT0/dt``.
* ``q`` holds the movable 1-dof joints in ``Model.joint_names`` order.
* SI units, radians.

Example
-------
>>> import numpy as np, rmp
>>> m = rmp.Model.humanoid()
>>> q = np.zeros(m.nq)
>>> semi_axes, rotation = m.equimomental_ellipsoid(q, np.eye(4))
"""

from typing import Callable, Union

import numpy as np
import numpy.typing as npt

from ._errors import (
    Error,
    InputError,
    LogError,
    ModelError,
    PhysicsWarning,
    UndefinedError,
)
from ._rmp import (
    Kinematics,
    Model,
    ReactionWheelPendulum,
    Rmp3d,
    RmpState,
    ShapingResult,
    Trajectory,
    __version__,
)
from ._reduce import ReduceResult, reduce_log, reduce_mcap, reduce_to_file
from . import control

#: Anything numpy converts to a float64 array.
ArrayLike = npt.ArrayLike
#: Float64 numpy array returned by rmp.
FloatArray = npt.NDArray[np.float64]
#: External forces of a pendulum simulation: none, constant, or ``f(t, x, xd)``.
ForceLaw = Union[None, ArrayLike, Callable[[float, FloatArray, FloatArray], ArrayLike]]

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
