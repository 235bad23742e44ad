"""Sampled-data closed-loop simulation of scenarios."""

from .scenario import (ControllerSpec, Disturbance, Scenario, build_controller, load_scenario,
                       scenario_from_dict)
from .simulate import AXES, SimResult, simulate, table_columns

__all__ = ["ControllerSpec", "Disturbance", "Scenario", "build_controller", "load_scenario",
           "scenario_from_dict", "AXES", "SimResult", "simulate", "table_columns"]
