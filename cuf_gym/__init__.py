"""cuf_gym: control-uncertainty fields, planners and Gymnasium environments for
differential-drive robots (after Kanarat, Virginia Tech, 2004)."""

from . import (
    _jit,  # noqa: F401  (first: the kernels' cache stamp, before any kernel is defined)
    envs,  # noqa: F401  (registers the Gymnasium environments; idempotent)
)
from .geometry import Robot, Workspace

__version__ = "0.1.0"
__all__ = ["Robot", "Workspace", "__version__"]
