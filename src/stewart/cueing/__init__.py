"""Motion cueing: a vehicle's specific force and angular rate in, a platform motion out (the classical washout or
model-predictive cueing), checked against the platform's stroke, leg speed, singularity margin and force limit, and
scored on what the driver perceives (docs/cueing.md)."""

from .check import MotionCheck, check_motion, delivered
from .mpc import MpcStats, mpc_cueing
from .output import CueRun, cue_log, perceived_scores, write_cue
from .params import WashoutParams, load_washout_params, washout_params_from_dict
from .vehicle_log import VehicleLog, read_vehicle_log
from .vestibular import perceive, perception_scores
from .washout import Cue, classical_washout

__all__ = ["Cue", "CueRun", "MotionCheck", "MpcStats", "VehicleLog", "WashoutParams", "check_motion", "classical_washout",
           "cue_log", "delivered", "load_washout_params", "mpc_cueing", "perceive", "perceived_scores", "perception_scores",
           "read_vehicle_log", "washout_params_from_dict", "write_cue"]
