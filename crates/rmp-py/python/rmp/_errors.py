"""The exceptions rmp raises. Every one derives from :class:`rmp.Error`, and
each keeps the builtin base it had before (``ValueError``), so both
``except rmp.Error`` and ``except ValueError`` catch them. Files that cannot be
read raise Python's own ``OSError`` family (``FileNotFoundError``,
``PermissionError``, ``IsADirectoryError``)."""


class Error(Exception):
    """Base class of every exception rmp defines."""


class InputError(Error, ValueError):
    """An argument has the wrong shape or dtype, holds NaN / inf, or is not a
    rigid transform; or a name (frame, joint) the model does not have."""


class ModelError(Error, ValueError):
    """A robot file is malformed, or does not describe a usable, physical robot."""


class UndefinedError(Error, ValueError):
    """A physical quantity is undefined at this state, e.g. no center of
    pressure while the robot does not push on the ground (flight), or no CoM
    for a massless robot."""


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
