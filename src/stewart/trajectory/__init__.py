"""Reference trajectories q_d(t): what the closed loop tracks, with q_d' and q_d''.

Built-in types (scenario ``[task.reference] type``): ``sine``, ``table`` and ``demo``; a scenario
without ``[task.reference]`` regulates to ``[task] qd``, a :class:`SetPoint`. Every module in this
package is imported here, so a reference type that registers itself
(:func:`register_reference`) in a new file of this folder is available with no other change
(docs/trajectories.md).
"""

import importlib as _importlib
import pkgutil as _pkgutil

from .base import AXES, MAX_BOUND_ORDER, Reference, ReferenceBounds, ReferenceParams, Vec6, check_times, six_numbers
from .demo import Demo
from .ramp import smooth_ramp
from .registry import REFERENCE_TYPES, reference_from_dict, register_reference
from .setpoint import SetPoint
from .sine import Sine
from .table import Table


def import_reference_modules() -> None:
    """Import every module of this package (each registers the types it defines)."""
    for info in _pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            _importlib.import_module(f"{__name__}.{info.name}")


import_reference_modules()

__all__ = [
    "AXES",
    "REFERENCE_TYPES",
    "Demo",
    "MAX_BOUND_ORDER",
    "Reference",
    "ReferenceBounds",
    "ReferenceParams",
    "SetPoint",
    "Sine",
    "Table",
    "Vec6",
    "check_times",
    "import_reference_modules",
    "reference_from_dict",
    "register_reference",
    "six_numbers",
    "smooth_ramp",
]
