"""`stewart reproduce`: every run of the paper's comparison, its figures, and a report with a
verdict on each claim (see :mod:`stewart.reproduce.verdicts` for the rules)."""

from __future__ import annotations

from pathlib import Path

from ..errors import ValidationError
from ..io import atomic_output_dir
from . import certified as C
from . import tightness as TG
from .pool import RunJob, run_jobs
from .report import build_report
from .runs import CERTIFIED, SCENARIO_DIR, read_provenance, reproduction_inputs, tightness_scenarios, variants
from .sensitivity import DEFAULT_GRID, Grid, grid_jobs, grid_points

__all__ = ["reproduce"]


def reproduce(out: Path, scenario_dir: Path = SCENARIO_DIR, engines: tuple[str, ...] = ("mujoco",),
              progress=None, theorem_samples: int = 1000, force: bool = False,
              sensitivity: Grid | None = DEFAULT_GRID, certify_budget: C.CertifyBudget = C.DEFAULT_BUDGET,
              workers: int | None = None, tightness_runs: int = 0) -> dict:
    """Run the plan, write CSVs, figures and the report into ``out`` (atomically). Returns the
    numbers of ``report.json``.

    Parameters
    ----------
    progress : callable, optional
        ``progress(description, advance)``, called as the work goes.
    force : bool
        Let ``out`` replace a non-empty folder that is not a stewart output (see
        :func:`stewart.io.check_output_target`; a folder holding the scenario files never is).
    sensitivity : Grid or None
        The gain grid on which C1 is judged again (:mod:`stewart.reproduce.sensitivity`); None:
        no sensitivity runs and no such section.
    certify_budget : CertifyBudget
        The proof budget of the `certified` column's certificates
        (:mod:`stewart.reproduce.certified`); by default that of ``stewart certify``.
    workers : int, optional
        Worker processes for the runs and certificates (default: every core; 1: in this process).
    tightness_runs : int
        Seeded draws per controller of the tightness section's Monte Carlo (:mod:`stewart.reproduce.tightness`),
        each run on the analytic plant and on MuJoCo; 0 (the default): not run, and the section says how to run it.
    """
    from ..campaign.tightness import MAX_RUNS
    from ..simulation.warmup import warm_in_parallel
    if isinstance(tightness_runs, bool) or not isinstance(tightness_runs, int) or not 0 <= tightness_runs <= MAX_RUNS:
        raise ValidationError("tightness_runs", tightness_runs, f"an integer in [0, {MAX_RUNS}] (0: no Monte Carlo)")
    plan = variants(Path(scenario_dir), engines)  # bad scenario files fail here, before any compiling
    provenance = read_provenance(Path(scenario_dir))  # and a broken design record, too
    measured = tightness_scenarios(Path(scenario_dir)) if tightness_runs else {}
    by_key = {v.key: v for v in plan}
    jobs = [RunJob(v.key, v.scenario, spec.name) for v in plan for spec in v.scenario.controllers]
    certificates = C.certificate_jobs(plan, certify_budget)
    # The grid's runs are short: run_jobs queues them after the longer runs of the variants (it
    # queues the longest first), so they keep both cores busy to the end. Its gains are checked
    # here, before any compiling, too.
    if sensitivity is not None:
        jobs += grid_jobs(grid_points(by_key["paper"].scenario, sensitivity))
    if progress:
        progress("compiling kernels (cached after the first run)", 0, None)
    warm_in_parallel()
    total = len(jobs) + len(certificates) + TG.steps(measured) + 1
    if progress:
        progress(f"{total - 1} runs to do", 0, total)
    inputs = reproduction_inputs(scenario_dir)
    with atomic_output_dir(out, force, inputs, kind="reproduce") as tmp:
        def done(job, entry: dict) -> None:
            if progress:
                where = job.folder if isinstance(job, RunJob) else f"{CERTIFIED} certificate"
                progress(f"{where}: {job.controller} {entry['status']}", 1, total)
        run_jobs(jobs, tmp / "runs", done, certificates, tmp / C.FOLDER, workers=workers)
        if certificates:
            C.write_about(tmp / C.FOLDER, certify_budget, provenance)
        TG.run_tightness(measured, tmp, tightness_runs, certify_budget, workers, progress)
        numbers = build_report(tmp, plan, theorem_samples=theorem_samples, sensitivity=sensitivity, workers=workers,
                               tightness_runs=tightness_runs)
        if progress:
            progress("report written", 1, total)
    return numbers
