"""`stewart reproduce`: every run of the paper's comparison, its figures, and a report with a
verdict on each claim (see :mod:`stewart.reproduce.verdicts` for the rules)."""

from __future__ import annotations

import json
from pathlib import Path

from ..io import atomic_output_dir
from .report import build_report
from .runs import SCENARIO_DIR, variants

__all__ = ["reproduce"]


def reproduce(out: Path, scenario_dir: Path = SCENARIO_DIR, engines: tuple[str, ...] = ("mujoco",),
              progress=None, theorem_samples: int = 1000) -> dict:
    """Run the plan, write CSVs, figures and the report into ``out`` (atomically). Returns the
    numbers of ``report.json``.

    Parameters
    ----------
    progress : callable, optional
        ``progress(description, advance)``, called as the work goes.
    """
    from ..simulation import simulate
    from ..io import write_table
    from .._jit.warmup import warm_in_parallel
    if progress:
        progress("compiling kernels (cached after the first run)", 0, None)
    warm_in_parallel()
    plan = variants(Path(scenario_dir), engines)
    total = sum(len(v.scenario.controllers) for v in plan) + 1
    if progress:
        progress(f"{total - 1} runs to do", 0, total)
    with atomic_output_dir(out) as tmp:
        for v in plan:
            folder = tmp / "runs" / v.key
            folder.mkdir(parents=True)
            status = {}
            for spec in v.scenario.controllers:
                res = simulate(v.scenario, spec.name)
                write_table(res.table, folder / f"{spec.name}.csv")
                status[spec.name] = {"status": res.status, "message": res.message, **res.meta}
                if progress:
                    progress(f"{v.key}: {spec.name} {res.status}", 1, total)
            (folder / "status.json").write_text(json.dumps(status, indent=2) + "\n")
        numbers = build_report(tmp, plan, theorem_samples=theorem_samples)
        if progress:
            progress("report written", 1, total)
    return numbers
