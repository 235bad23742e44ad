"""Controllers: TCAC (17), AC (22), PD and terminal PD with gravity compensation, per-leg PID."""

from .._internal.lazy import lazy_names
from .controllers import BoundedController, Controller, LegPID, LinearPD
from .functions import Tanh, ln_cosh, sig, tanh_sig_integral
from .gains import BoundedGains, diagonal, real
from .laws import adaptive_rate, bounded_wrench, lift_to_legs, project_step
from .registry import CONTROLLER_TYPES, ENTRY_POINT_GROUP, ControllerType, DesignSpace, family, lookup, register

#: The compiled kind codes, imported on first use: they live beside the kernels (numba's cache
#: sees only the kernel's own file), and importing them loads numba, which building and checking
#: a scenario's controllers does not need.
_WHERE = dict.fromkeys(("KIND_BOUNDED", "KIND_LINEAR_PD", "KIND_PID"), "controllers")

__all__ = ["KIND_BOUNDED", "KIND_LINEAR_PD", "KIND_PID", "BoundedController", "Controller", "LegPID",
           "LinearPD", "Tanh", "ln_cosh", "sig", "tanh_sig_integral", "BoundedGains", "diagonal", "real",
           "adaptive_rate", "bounded_wrench", "lift_to_legs", "project_step", "CONTROLLER_TYPES", "ControllerType",
           "DesignSpace", "ENTRY_POINT_GROUP", "family", "lookup", "register"]


__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
