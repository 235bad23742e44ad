"""The built-in controller types, one module each: its params model (keys, units, defaults), its
families, its design space, its plot colour and its compiled kind (:class:`~stewart.control.ControllerType`).

A new built-in type is one module here and one entry in :data:`BUILT_IN`; a plug-in is the same
module outside the package (docs/control.md, "Adding a controller in one file").
"""

from .ac import AC
from .pd import PD
from .pid import PID
from .tcac import TCAC
from .tpd import TPD

__all__ = ["BUILT_IN", "TCAC", "AC", "TPD", "PD", "PID"]

#: In the order the docs and the error messages list them.
BUILT_IN = (TCAC, AC, TPD, PD, PID)
