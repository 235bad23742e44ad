"""`stewart reproduce`: every run of the paper's comparison, its figures, and a report with a
verdict on each claim (see :mod:`stewart.reproduce.verdicts` for the rules)."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

from ..io import atomic_output_dir
from .report import build_report
from .runs import SCENARIO_DIR, variants

__all__ = ["reproduce"]


def _one_run(variant, name: str, folder: Path) -> dict:
    from ..io import write_table
    from ..simulation import simulate
    res = simulate(variant.scenario, name)
    write_table(res.table, folder / f"{name}.csv")
    return {"status": res.status, "message": res.message, **res.meta}


def _run_all(by_key: dict, jobs: list, tmp: Path):
    """Yield (variant key, controller, status entry) as runs finish, on every core. The workers are
    forked after the warm-up, so they start with the kernels already compiled in memory.

    The workers die with this process, even by SIGKILL. If this generator is closed before the
    last run (an interrupt, SIGTERM, an error: close it with ``contextlib.closing``), the pool is
    stopped at once, running jobs included, so that no worker is left writing into ``tmp`` while
    it is removed.
    """
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from .._proc import init_worker, signals_deferred, terminate_pool
    workers = min(os.cpu_count() or 1, len(jobs))
    if workers < 2 or "fork" not in multiprocessing.get_all_start_methods():
        for key, name in jobs:
            yield key, name, _one_run(by_key[key], name, tmp / "runs" / key)
        return
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"), initializer=init_worker,
                               initargs=(os.getpid(),))
    try:
        with signals_deferred():  # the first submit forks every worker: no signal may be lost in there
            futures = {pool.submit(_one_run, by_key[key], name, tmp / "runs" / key): (key, name) for key, name in jobs}
        for f in as_completed(futures):
            key, name = futures[f]
            yield key, name, f.result()
    except BaseException:  # KeyboardInterrupt, Terminated, GeneratorExit, a failed run
        terminate_pool(pool)
        raise
    pool.shutdown()


def reproduce(out: Path, scenario_dir: Path = SCENARIO_DIR, engines: tuple[str, ...] = ("mujoco",),
              progress=None, theorem_samples: int = 1000, force: bool = False) -> dict:
    """Run the plan, write CSVs, figures and the report into ``out`` (atomically). Returns the
    numbers of ``report.json``.

    Parameters
    ----------
    progress : callable, optional
        ``progress(description, advance)``, called as the work goes.
    force : bool
        Let ``out`` replace a non-empty folder that is not a stewart output (see
        :func:`stewart.io.check_output_target`; a folder holding the scenario files never is).
    """
    from .._jit.warmup import warm_in_parallel
    plan = variants(Path(scenario_dir), engines)  # bad scenario files fail here, before any compiling
    if progress:
        progress("compiling kernels (cached after the first run)", 0, None)
    warm_in_parallel()
    jobs = [(v.key, spec.name) for v in plan for spec in v.scenario.controllers]
    total = len(jobs) + 1
    if progress:
        progress(f"{total - 1} runs to do", 0, total)
    inputs = [Path(scenario_dir) / f"{name}.toml" for name in ("paper", "paper-literal")]
    with atomic_output_dir(out, force, inputs, kind="reproduce") as tmp:
        by_key = {v.key: v for v in plan}
        for v in plan:
            (tmp / "runs" / v.key).mkdir(parents=True)
        status: dict[str, dict] = {v.key: {} for v in plan}
        # closing(): an exception raised here, between two results, stops the pool before the
        # temporary folder is removed.
        with contextlib.closing(_run_all(by_key, jobs, tmp)) as finished:
            for key, name, entry in finished:
                status[key][name] = entry
                if progress:
                    progress(f"{key}: {name} {entry['status']}", 1, total)
        for v in plan:  # controllers in the scenario's order, whatever order the runs finished in
            ordered = {spec.name: status[v.key][spec.name] for spec in v.scenario.controllers}
            (tmp / "runs" / v.key / "status.json").write_text(json.dumps(ordered, indent=2) + "\n", encoding="utf-8")
        numbers = build_report(tmp, plan, theorem_samples=theorem_samples)
        if progress:
            progress("report written", 1, total)
    return numbers
