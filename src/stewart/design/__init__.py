"""``stewart design``: a bounded controller's gains tuned by an Optuna study under the certified
envelope (docs/design.md).

* :mod:`.space`: the search space, log-uniform around the scenario's gains, per axis group;
* :mod:`.objective`: settling time and ITAE on the nominal plant and seeded payload draws, the
  certified force bound, and the constraint;
* :mod:`.storage`: the study's RDB storage (SQLite beside the output by default), resumable;
* :mod:`.study`: running trials in this process, in worker processes or on Dask;
* :mod:`.api`: :func:`design`, what the command does; :mod:`.output`: the files it writes.
"""

from .api import DesignOptions, DesignResult, design
from .objective import (
           Outcome,
           constraints,
           evaluate,
           payload_draws,
           plant_scenarios,
           tolerance,
)
from .space import SearchSpace, designed_gains, designed_spec, search_space

__all__ = [
           "DesignOptions",
           "DesignResult",
           "Outcome",
           "SearchSpace",
           "constraints",
           "design",
           "designed_gains",
           "designed_spec",
           "evaluate",
           "payload_draws",
           "plant_scenarios",
           "search_space",
           "tolerance",
]
