"""Analysis on top of the model and the controllers: plant summaries, run metrics, the a-priori
force bound (39), Theorem 1's conditions and the Lyapunov function (24)."""

from .._internal.lazy import lazy_names

#: Where each name lives; imported on first use, so that `stewart run` (which needs the metrics
#: only) does not load scipy.optimize and scipy.integrate for the bounds and the Lyapunov function.
_WHERE = {**dict.fromkeys(("ForceBound", "force_bound", "force_bound_along", "force_bound_over_box"), "bounds"),
          **dict.fromkeys(("lyapunov_24", "lyapunov_along_table", "lyapunov_lower_bound_positive",
                           "tanh_sig_integral_rows"), "lyapunov"),
          **dict.fromkeys(("maneuver_tolerance", "run_metrics", "settling_time"), "metrics"),
          **dict.fromkeys(("PlantSummary", "plant_summary"), "plant_facts"),
          **dict.fromkeys(("V_M", "chi", "chi_matrix", "default_region", "mass_bounds", "theorem1_conditions",
                           "xi_chi_estimate"), "theorem")}

__all__ = ["PlantSummary", "plant_summary", "run_metrics", "settling_time", "maneuver_tolerance", "ForceBound",
           "force_bound", "force_bound_along", "force_bound_over_box", "theorem1_conditions",
           "default_region", "mass_bounds", "chi", "chi_matrix", "xi_chi_estimate", "V_M",
           "lyapunov_24", "lyapunov_along_table", "lyapunov_lower_bound_positive", "tanh_sig_integral_rows"]


__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
