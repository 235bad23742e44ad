"""Motion cueing: a vehicle's specific force and angular rate in, a platform motion out, checked against the
platform's stroke, leg speed, singularity margin and force limit (docs/cueing.md)."""

from .check import MotionCheck, check_motion, delivered
from .output import CueRun, cue_log, write_cue
from .params import WashoutParams, load_washout_params, washout_params_from_dict
from .vehicle_log import VehicleLog, read_vehicle_log
from .washout import Cue, classical_washout

__all__ = ["Cue", "CueRun", "MotionCheck", "VehicleLog", "WashoutParams", "check_motion", "classical_washout",
           "cue_log", "delivered", "load_washout_params", "read_vehicle_log", "washout_params_from_dict", "write_cue"]
