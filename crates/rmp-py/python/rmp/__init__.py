from ._rmp import *  # noqa: F401,F403
from ._rmp import __version__  # noqa: F401
