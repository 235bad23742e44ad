"""Scenario files (TOML): the plant, the task, disturbances and the controllers to compare.

Layout::

    name = "paper"
    [plant]
    preset = "mathworks"            # or file = "my_plant.toml"
    # overrides of the nominal model (both the controllers' model and the plant):
    # m_top, m_lower, m_upper, home_height
    m_top_range = [1095.2, 1338.6]  # optional: the payload's range [kg], holding the plant's m_top (certify covers it)
    [plant.actual]                  # optional mismatch: the plant's true masses differ
    m_top = 1416.9
    [task]
    q0 = [0.6, 0.4, 1.2, 0.4, 1.0, 0.0]  # optional with a reference: then q(0) = q_d(0), q'(0) = q_d'(0)
    qd = [0.3, 0.2, 0.6, 0.2, 0.5, 1.0]  # a set point, or a [task.reference] table instead
    duration = 4.0
    control_period = 5e-4
    force_limit = 5e5
    tolerance = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3]  # optional settling tolerance per axis [m, rad]
    transient = 1.0                 # optional: tracking metrics leave out t < transient [s]
    [task.reference]                # optional, instead of qd (see docs/trajectories.md)
    type = "sine"                   # sine | table | demo
    offset = [0, 0, 0, 0, 0, 0]
    amplitude = [0.1, 0, 0, 0, 0, 0]
    omega = [3, 3, 3, 3, 3, 3]
    [actuator]                      # optional actuator dynamics and end-stops
    bandwidth = 50.0                # first-order force lag [Hz]
    rate_limit = 1e7                # force-rate limit [N/s]
    stroke = [2.0, 4.5]             # leg-length end-stops [m] (default: the platform's stroke)
    [simulation]                    # optional
    integrator = "rk4"              # or "dop853" (adaptive reference, one interval at a time)
    substeps = 2                    # 1..1000
    rtol = 1e-10                    # dop853 only: in [1e-13, 1)
    atol = 1e-12                    # dop853 only: in [1e-15, 1)
    max_rows = 1000000              # optional row budget (default: 1/4 of physical memory)
    singular_cond = 1e6
    stop_error = 10.0               # optional stop condition on max |q - q_d| [m or rad]
    [sensor]                        # optional, seeded
    measure = "pose"                # or "legs": leg lengths and rates, q by forward kinematics
    noise_q = 0.0                   # additive noise on q [m, rad] (legs: on L [m]), scalar or six: std or amplitude
    noise_qdot = 0.0                # the same on q' (legs: on L' [m/s])
    noise_distribution = "gaussian" # or "uniform": each sample's noise uniform on [-a, a], a = noise_q, noise_qdot
    bias_q = 0.0                    # constant offsets, same units
    bias_qdot = 0.0
    stale_start = 1.0               # from this time [s] the sensor repeats one sample ...
    stale_periods = 20              # ... for this many control periods
    seed = 0
    [[actuator_fault]]              # optional
    leg = 1                         # 1..6
    mode = "capped"                 # or "stuck": the leg gives value [N] whatever is commanded
    value = 2e4                     # [N]; stuck within +-limit, capped in [0, limit)
    start = 1.0                     # [s], default 0
    stop = 3.0                      # [s], default the end of the run
    [[disturbance]]
    start = 2.0
    stop = 2.01                     # or duration = 0.01 [s]: exactly one of them
    force = [5e4, 5e4, 5e4, 5e4, 5e4, 5e4]
    [[controller]]
    name = "TCAC"
    type = "tcac"                   # tcac | ac | tpd | pd | pid, or a plug-in: "package.module:NAME"
    LP1 = 5e4 ...
    feedforward = "none"            # or "reference": M(q_d) q_d'' + C(q_d, q_d') q_d' (tcac, ac, tpd, pd)

A scalar gain means that value times the identity, a list of 6 (or 3 for Gamma) a diagonal.
Types are strict: a number is a TOML number (an integer is fine for a float), never a string or a
boolean. Names (``name``, ``controller.name``) become file names and follow :mod:`stewart._internal.names`.

The package answers one question a module:

* :mod:`.files`: what each table of the file may hold (the pydantic models, docs/schemas.md);
* :mod:`.parts`: the frozen parts of a scenario (task, sensor, actuators, disturbances,
  integration, stops), each validated once when built;
* :mod:`.whole`: the :class:`Scenario` made of them, and the flat names the rest of the code reads;
* :mod:`.consistency`: the checks across parts, and against the platform and the run;
* :mod:`.controllers`: a controller as the scenario names it, and building it;
* :mod:`.loading`: from a file to a Scenario;
* :mod:`.values`: the bounds of its numbers and the checks of one value.
"""

from .consistency import check_engine, check_timing
from .controllers import ControllerSpec, build_controller
from .files import _Controller as _Controller  # (the schema docs read the file models)
from .files import _ScenarioFile as _ScenarioFile
from .loading import load_scenario, scenario_from_dict
from .parts import ActuatorFault, Actuators, Disturbance, Integration, Sensor, Stops, Task
from .values import MAX_SEED, MAX_STALE_PERIODS, MIN_ATOL, MIN_RTOL, ROW_BYTES, default_max_rows
from .values import physical_memory as _physical_memory  # noqa: F401 (the name the schema docs and tests import)
from .whole import FLAT_NAMES, Scenario

__all__ = [
    "Scenario",
    "Disturbance",
    "ActuatorFault",
    "ControllerSpec",
    "load_scenario",
    "scenario_from_dict",
    "build_controller",
    "check_engine",
    "ROW_BYTES",
    "default_max_rows",
    "MIN_RTOL",
    "MIN_ATOL",
    "MAX_SEED",
    "Task",
    "Sensor",
    "Actuators",
    "Integration",
    "Stops",
    "FLAT_NAMES",
    "check_timing",
    "MAX_STALE_PERIODS",
]
