"""stewart: bounded-input control of six-degree-of-freedom Stewart platforms.

The public names below are a stable contract; arrays in, arrays out, SI units and radians.

Each name is imported on first use (PEP 562), so that ``import stewart`` and the command line's
start-up load nothing heavy (numba, scipy, pydantic, matplotlib): ``from stewart import simulate``
and ``stewart.simulate`` work as ever, and load what that name needs.
"""

from importlib import import_module

from ._internal.version import __version__ as __version__  # the public name; its home is _internal.version
from .errors import ForwardKinematicsError, SingularPoseError, StewartError, ValidationError

#: Where each lazily imported public name lives: the module, relative to this package.
_WHERE = {
    **dict.fromkeys(("Platform", "RigidBody", "LegBody"), ".platform"),
    **dict.fromkeys(("leg_lengths", "leg_vectors", "leg_unit_vectors", "jacobian", "rotation", "euler_rate_matrix",
                     "forward_kinematics", "singularity_measures", "scan_path"), ".kinematics"),
    **dict.fromkeys(("mass_matrix", "coriolis_matrix", "bias_forces", "gravity", "gravity_regressor",
                     "forward_dynamics", "inverse_dynamics", "kinetic_energy", "potential_energy",
                     "total_energy"), ".dynamics"),
    **dict.fromkeys(("load_scenario", "simulate", "SimResult"), ".simulation"),
    # python-control (and scipy.signal with it) costs about a second to import
    **dict.fromkeys(("linearize", "Linearization"), ".analysis.linearize"),
}
_MODULES = ("presets",)  #: public submodules, imported on first use too

__all__ = [
    "presets", "Platform", "RigidBody", "LegBody",
    "leg_lengths", "leg_vectors", "leg_unit_vectors", "jacobian", "rotation", "euler_rate_matrix",
    "forward_kinematics", "singularity_measures", "scan_path",
    "mass_matrix", "coriolis_matrix", "bias_forces", "gravity", "gravity_regressor",
    "forward_dynamics", "inverse_dynamics", "kinetic_energy", "potential_energy", "total_energy",
    "StewartError", "ValidationError", "ForwardKinematicsError", "SingularPoseError",
    "load_scenario", "simulate", "SimResult", "linearize", "Linearization",
]


def __getattr__(name: str):
    if name in _MODULES:
        value = import_module(f".{name}", __name__)
    elif name in _WHERE:
        value = getattr(import_module(_WHERE[name], __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # the next look-up is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
