"""Sampled-data closed-loop simulation of scenarios."""

from .._internal.lazy import lazy_names
from .scenario import ControllerSpec, Disturbance, Scenario, build_controller, load_scenario, scenario_from_dict

#: The runner's names, imported on first use: it loads the compiled loop (numba), which reading
#: and checking a scenario does not need.
_WHERE = dict.fromkeys(("AXES", "SimResult", "simulate", "table_columns"), "simulator")

__all__ = ["ControllerSpec", "Disturbance", "Scenario", "build_controller", "load_scenario",
           "scenario_from_dict", "AXES", "SimResult", "simulate", "table_columns"]


__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)

