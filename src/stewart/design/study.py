"""Running a design study: Optuna's ``study.optimize`` in this process, in worker processes, or on a
Dask cluster, all on one shared RDB storage.

* ``workers = 1``: in this process (a serial run is reproducible: the sampler is seeded, the
  payload draws are fixed, the simulation is deterministic);
* ``workers = W > 1``: W spawned processes (:class:`stewart._internal.executor.ProcessPool`), each running
  ``study.optimize`` on the storage (Optuna's threads would share one GIL). Each dies with this
  process; a chunk whose worker died is run again, and a chunk that kills its worker every time
  ends the run with an error;
* a Dask client (``--scheduler local:N``, ``tcp://HOST:PORT`` or ``tls://HOST:PORT``,
  :func:`stewart._internal.executor.dask_client`): one optimise chunk per Dask worker thread. The workers
  must reach the storage (for SQLite: the same file system).

The study wants ``total`` COMPLETE trials. A chunk runs its share of what is missing when the run
starts, and every worker also stops once the study holds ``total`` (Optuna's
``MaxTrialsCallback``): a rerun resumes, and trials of a killed run (left RUNNING, later marked
failed by the heartbeat) do not count. Worker ``w``'s sampler seed is drawn from
``SeedSequence(seed, spawn_key=(done, w))``, ``done`` the trials complete at the start.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._internal.executor import ProcessPool, raise_if_died
from ..simulation import Scenario
from .objective import TOL_FRACTION, constraints, evaluate, plant_scenarios, tolerance
from .space import search_space
from .storage import complete_count, open_storage, open_study, quiet_optuna
from .tracking import ERROR_PENALTY, evaluate_tracking, reference_scale, tracking_tolerance

__all__ = [
    "N_STARTUP",
    "DesignJob",
    "build_region",
    "optimize_chunk",
    "run_study",
    "sampler_seed",
    "shares",
]

#: Random trials before TPE starts modelling (per study).
N_STARTUP = 10
#: Name of the trial constraint (Optuna >= 5): the envelope's violation, <= 0 iff the continuous-time loop
#: (23) is certified (DesignRegion).
CONSTRAINT_KEY = "envelope_violation"


@dataclass(frozen=True, eq=False)
class DesignJob:
    """Everything a worker needs to run trials of one study (picklable).

    Attributes
    ----------
    scenario : Scenario
    controller : str
    storage : str
        The RDB URL.
    study_name : str
    total : int
        COMPLETE trials the study should hold.
    draws : ndarray, shape (K, 3) [kg]
        Payload masses of the K drawn plants.
    span : float
        Factor of the search space (:func:`stewart.design.space.search_space`).
    box : (lower, upper) of ndarray, shape (6,), or None
        The region R the envelope's constants are proven over [m, rad]; None: DesignRegion's default.
    transient : float [s]
        Along a reference: the errors are measured over ``t >= transient`` (:mod:`.tracking`).
    objective : str
        Along a reference: ``"rms"`` or ``"max"`` (:data:`.tracking.TRACKING_OBJECTIVES`).
    """

    scenario: Scenario
    controller: str
    storage: str
    study_name: str
    total: int
    draws: np.ndarray
    span: float
    box: tuple | None = None
    transient: float = 0.0
    objective: str = "rms"


def build_region(scenario: Scenario, controller: str, box: tuple | None = None):
    """The gain-independent part of the continuous-time loop's certified envelope over ``box`` (built once
    per process)."""
    from ..certify.design_region import DesignRegion
    lower, upper = (None, None) if box is None else box
    return DesignRegion.build(scenario, controller, lower, upper)


_REGIONS: dict = {}


def _region(job: DesignJob):
    key = (job.storage, job.study_name)
    if key not in _REGIONS:
        _REGIONS[key] = build_region(job.scenario, job.controller, job.box)
    return _REGIONS[key]


class _Objective:
    """Optuna's objective: suggest, measure, record the envelope's numbers as user attributes.

    Along a reference (``job.scenario.tracking``) the measure is :func:`.tracking.evaluate_tracking`: the
    per-axis errors after the transient, the peak commanded force, the tracking certificate as constraint."""

    def __init__(self, job: DesignJob, region):
        self.space = search_space(job.scenario, job.controller, job.span)
        self.spec = job.scenario.controller(job.controller)
        self.scenarios = plant_scenarios(job.scenario, job.draws)
        self.job = job
        if job.scenario.tracking:
            self.tol = tracking_tolerance(job.scenario)
            # a run that ends early scores ERROR_PENALTY times the error of a platform left at q0 (at least
            # that of the tolerance's own scale, for an axis the path does not move)
            self.penalty = ERROR_PENALTY * np.maximum(reference_scale(job.scenario), self.tol / TOL_FRACTION)
        else:
            self.tol = tolerance(job.scenario)  # per axis [m, m, m, rad, rad, rad], as the study records it
        self.region = region
        self.set_constraint = set_constraint_supported()

    def __call__(self, trial):
        values = self.space.suggest(trial)
        if self.job.scenario.tracking:
            out = evaluate_tracking(self.scenarios, self.spec, self.space, values, self.tol, self.job.transient,
                                    self.penalty, self.job.objective)
            result = out.values(self.job.objective)
        else:
            out = evaluate(self.scenarios, self.spec, self.space, values, self.region, axis_tolerance=self.tol)
            result = out.values
        for key, value in out.attrs().items():
            trial.set_user_attr(key, value)
        if self.set_constraint:
            trial.set_constraint(CONSTRAINT_KEY, out.violation)
        return result


def set_constraint_supported() -> bool:
    """Optuna >= 5 takes constraints from ``Trial.set_constraint`` (and deprecates ``constraints_func``)."""
    import optuna
    return hasattr(optuna.trial.Trial, "set_constraint")


def make_sampler(seed: int):
    """TPE, multivariate, with the certificate's violation as the constraint: through
    ``constraints_func`` (:func:`.objective.constraints`) on Optuna 4, through the trial's
    ``set_constraint`` on Optuna >= 5."""
    import optuna
    quiet_optuna()
    extra = {} if set_constraint_supported() else {"constraints_func": constraints}
    return optuna.samplers.TPESampler(seed=int(seed), n_startup_trials=N_STARTUP, multivariate=True, **extra)


def optimize_chunk(job: DesignJob, n_trials: int, seed: int, callback: Callable | None = None, region=None) -> int:
    """Run up to ``n_trials`` trials of the study (stopping early once it holds ``job.total``).

    Returns
    -------
    int
        The study's COMPLETE trials afterwards.
    """
    import optuna
    quiet_optuna()
    storage = open_storage(job.storage, recheck=False)  # the leading process checked and made it
    study = open_study(storage, job.study_name, make_sampler(seed))
    objective = _Objective(job, region if region is not None or job.scenario.tracking else _region(job))
    callbacks = [optuna.study.MaxTrialsCallback(job.total, states=(optuna.trial.TrialState.COMPLETE,))]
    if callback is not None:
        callbacks.append(lambda st, tr: callback(complete_count(st)))
    if complete_count(study) < job.total:
        study.optimize(objective, n_trials=n_trials, callbacks=callbacks, gc_after_trial=False)
    return complete_count(study)


def sampler_seed(seed: int, done: int, worker: int) -> int:
    """Worker ``worker``'s sampler seed, for a run that starts with ``done`` complete trials."""
    return int(np.random.SeedSequence(seed, spawn_key=(done, worker)).generate_state(1)[0])


def shares(remaining: int, workers: int) -> list[int]:
    """``remaining`` trials split over ``workers`` (none empty)."""
    n = max(1, min(workers, remaining))
    return [remaining // n + (i < remaining % n) for i in range(n)]


def run_study(job: DesignJob, done: int, workers: int, seed: int, client=None,
              progress: Callable[[int], None] | None = None, region=None) -> int:
    """Run the trials missing from the study (``done`` complete at the start); return the count after.

    Parameters
    ----------
    job : DesignJob
    done : int
        COMPLETE trials when the run starts.
    workers : int
        Processes (ignored with ``client``).
    seed : int
        The run's seed (:func:`sampler_seed`).
    client : distributed.Client, optional
        Run on this Dask cluster instead.
    progress : callable, optional
        Called with the COMPLETE count as it grows.
    region : optional
        A region already built in this process (serial runs).
    """
    remaining = job.total - done
    if remaining <= 0:
        return done
    # the gain-free proofs are made once, here, and shipped to every worker (pickled): seconds of
    # ball arithmetic per worker saved, and no two workers proving the same region at once
    # (along a reference each trial proves its own certificate: there is no gain-free part)
    region = region if region is not None or job.scenario.tracking else _region(job)
    if client is not None:
        n = max(1, sum(client.nthreads().values()))
        parts = shares(remaining, n)
        futures = [client.submit(optimize_chunk, job, k, sampler_seed(seed, done, w), None, region, pure=False)
                   for w, k in enumerate(parts)]
        return _wait(futures, lambda: all(f.done() for f in futures), lambda: [f.result() for f in futures],
                     job, progress)
    if workers <= 1:
        return optimize_chunk(job, remaining, sampler_seed(seed, done, 0), callback=progress, region=region)
    return _run_pool(job, done, workers, seed, progress, region)


def _run_pool(job: DesignJob, done: int, workers: int, seed: int, progress, region) -> int:
    parts = shares(job.total - done, workers)
    chunks = [(job, k, sampler_seed(seed, done, w), None, region) for w, k in enumerate(parts)]
    study = open_study(open_storage(job.storage, recheck=False), job.study_name) if progress is not None else None

    def report() -> None:
        if study is not None:
            progress(complete_count(study))

    counts = []
    # a chunk that raises re-raises here at once, and leaving the pool by it stops the other chunks
    with ProcessPool(len(parts)) as pool:
        for w, count in pool.run(optimize_chunk, chunks, tick=report):
            counts.append(raise_if_died(count, f"design chunk {w} of study {job.study_name!r}"))
    report()
    return max(counts)


def _wait(futures, all_done, results, job: DesignJob, progress) -> int:
    """Wait for the chunks, reporting the storage's count meanwhile; raise a chunk's error."""
    study = open_study(open_storage(job.storage, recheck=False), job.study_name) if progress is not None else None
    while not all_done():
        if any(f.done() and f.exception() is not None for f in futures):
            break  # a chunk failed: raise its error now, not after the others finish
        if study is not None:
            progress(complete_count(study))
        time.sleep(0.5)
    counts = results()
    if study is not None:
        progress(complete_count(study))
    return max(counts)
