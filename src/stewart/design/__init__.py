"""``stewart design``: a bounded controller's gains tuned by an Optuna study under the certified
envelope of the continuous-time loop (23) (:class:`~stewart.certify.design_region.DesignRegion`), the
best trials then rechecked by :func:`~stewart.certify.envelope.certify_scenario`, whose verdict is
about the sampled-data loop the simulator runs (docs/design.md).

* :mod:`.space`: the search space, log-uniform around the scenario's gains, per axis group;
* :mod:`.objective`: settling time and ITAE on the nominal plant and seeded payload draws, the
  continuous-time envelope's certified force bound, and the constraint;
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
