"""Build the reproduction report from the run folders: figures, report.json, report.md, report.html.

Everything is read back from ``DIR/runs/<variant>/<controller>.csv`` and ``status.json``; no
number in the report is typed in. This module gathers the numbers and draws the figures; the text
of each part lives beside its numbers: :mod:`~stewart.reproduce.claims` (verdicts, metrics,
details, findings), :mod:`~stewart.reproduce.certified`, :mod:`~stewart.reproduce.sensitivity`,
:mod:`~stewart.reproduce.comparisons` (long horizon, faults, MuJoCo),
:mod:`~stewart.reproduce.workspace_section` and :mod:`~stewart.reproduce.tracking`.
"""

from __future__ import annotations

import gc
import json
import os
from pathlib import Path

from .. import __version__
from ..io import write_summary
from ..kinematics import scan_path
from ..simulation import Scenario
from . import certified as Cert
from . import comparisons as K
from . import figures as F
from . import sensitivity as S
from . import tightness as TG
from . import tracking as T
from . import workspace_section as W
from .animation import DEMO_CONTROLLERS, animation_block
from .claims import (
    CLAIMS,
    COLUMNS,
    ERRATA,
    details,
    findings,
    metrics_rows,
    not_adaptive_note,
    other_controllers_note,
    verdict_rows,
)
from .document import to_html, to_markdown
from .evidence import ADAPTIVE_TYPES, PAPER_CONTROLLERS, TOLERANCES, controller_types, run_numbers, scenario_evidence
from .runs import CERTIFIED, TRACKING, Variant, read_csv_table

__all__ = ["build_report", "load_runs", "CLAIMS", "ERRATA", "COLUMNS"]



def load_runs(out: Path, plan: list[Variant]) -> tuple[dict, dict]:
    """Tables and statuses of every run, read back from the files in ``out/runs``."""
    tables, statuses = {}, {}
    for v in plan:
        folder = out / "runs" / v.key
        st = json.loads((folder / "status.json").read_text(encoding="utf-8"))
        statuses[v.key] = {k: x["status"] for k, x in st.items()}
        tables[v.key] = {k: read_csv_table(folder / f"{k}.csv") for k in st}
    return tables, statuses



def build_report(
    out: Path,
    plan: list[Variant],
    theorem_samples: int = 2000,
    sensitivity: S.Grid | None = S.DEFAULT_GRID,
    workers: int | None = None,
    tightness_runs: int = 0,
) -> dict:
    """Compute the evidence, draw the figures, write report.json / .md / .html into ``out``.

    ``sensitivity``: the gain grid whose runs are in ``out/runs/sensitivity``
    (:mod:`stewart.reproduce.sensitivity`); None: the report has no sensitivity section.
    ``workers``: processes drawing the figures (default: one per core; 1 draws them here).
    ``tightness_runs``: the draws of the Monte Carlo whose results are in ``out/tightness``
    (:mod:`stewart.reproduce.tightness`); 0: none was run."""
    tables, statuses = load_runs(out, plan)
    by_key = {v.key: v for v in plan}
    fig_dir = out
    sc: Scenario = by_key["paper"].scenario
    spec = sc.controller("TCAC").params
    d = by_key["paper-impulse"].scenario.disturbances[0]
    lit = by_key["paper-literal"].scenario
    scan = scan_path(lit.model, lit.q0, lit.qd)
    lit_cross = (lit.q0 + scan.crossings[0] * (lit.qd - lit.q0)).tolist() if scan.crossings else None
    types = controller_types(sc)
    adaptive = tuple(k for k, t in types.items() if t in ADAPTIVE_TYPES)
    jobs = {
        "fig2": (
            F.fig_errors,
            tables["paper"],
            fig_dir / "fig2_errors",
            "Fig. 2 analogue: tracking errors, `paper`, no disturbance (AC solid, TCAC dashed)",
        ),
        "fig3": (
            F.fig_forces,
            tables["paper"],
            sc.force_limit,
            fig_dir / "fig3_forces",
            "Fig. 3 analogue: leg forces, `paper`, no disturbance",
        ),
        "fig4": (
            F.fig_estimates,
            {k: t for k, t in tables["paper"].items() if k in adaptive},
            spec["phi_min"],
            spec["phi_max"],
            sc.plant.phi,
            fig_dir / "fig4_estimates",
            "Fig. 4 analogue: gravity-parameter estimates, `paper`",
        ),
        "fig5": (
            F.fig_errors,
            tables["paper-impulse"],
            fig_dir / "fig5_errors_impulse",
            f"Fig. 5 analogue: tracking errors with the {d.force[0]:.0e} N impulse at {d.start:g} s",
            d.start,
        ),
        "fig6": (
            F.fig_forces,
            tables["paper-impulse"],
            sc.force_limit,
            fig_dir / "fig6_forces_impulse",
            "Fig. 6 analogue: leg forces with the impulse",
        ),
        "literal": (
            F.fig_literal,
            tables["paper-literal"],
            statuses["paper-literal"],
            lit_cross[5] if lit_cross else None,
            fig_dir / "fig_literal",
            "`paper-literal` (Table 1 gains, the paper's q(0)): what happens",
        ),
        "literal_forces": (
            F.fig_forces,
            tables["paper-literal"],
            sc.force_limit,
            fig_dir / "fig_literal_forces",
            "`paper-literal`: leg forces (clipped at the limit)",
        ),
        "long": (
            F.fig_long,
            tables["paper-long"],
            sc.plant.phi,
            fig_dir / "fig_long",
            f"`paper` over {tables['paper-long']['TCAC']['t'][-1]:g} s",
            adaptive,
        ),
    }
    jobs.update(T.tracking_figure_jobs(plan, tables, fig_dir, sc.force_limit))
    slices = W.workspace_slices()
    jobs["workspace"] = (
        W.fig_workspace,
        slices,
        fig_dir / "fig_workspace",
        f"mathworks workspace, stroke {W.STROKE[0]:g}-{W.STROKE[1]:g} m",
    )
    # The figures draw in worker processes while this one computes the evidence.
    with _FigurePool(jobs, workers) as figures:
        sens = None
        if sensitivity is not None:  # first: its figure then draws while the rest is computed
            sens = S.sensitivity_numbers(out / "runs", sc, sensitivity)
            figures.submit(
                "sensitivity",
                (
                    F.fig_sensitivity,
                    sens,
                    fig_dir / "fig_sensitivity",
                    f"C1 on `{sc.name}` across the gain grid (no disturbance, {sc.duration:g} s)",
                ),
            )
        evidence = {}
        for base in ("paper-literal", "paper"):
            calm, kicked = by_key[base], by_key[f"{base}-impulse"]
            d = kicked.scenario.disturbances[0]
            evidence[base] = scenario_evidence(
                calm.scenario,
                (d.start, d.stop),
                tables[base],
                tables[f"{base}-impulse"],
                statuses[base],
                statuses[f"{base}-impulse"],
                theorem_samples,
            )
        certified = Cert.certified_numbers(plan, out / Cert.FOLDER)
        if certified["present"]:
            evidence[CERTIFIED] = Cert.certified_evidence(by_key, tables, statuses, certified["envelopes"], theorem_samples)
        long = {k: K.long_horizon_numbers(t, sc, k in adaptive) for k, t in tables["paper-long"].items()}
        engines = {v.key: v for v in plan if v.scenario.engine != "analytic" and v.key not in TRACKING}
        faults = {
            v.key: {k: run_numbers(t, sc.force_limit, statuses[v.key][k], k in adaptive) for k, t in tables[v.key].items()}
            for v in plan
            if v.key.startswith("fault-")
        }
        # each against the same variant on the analytic plant ("paper-mujoco" against "paper")
        plant_cmp = {
            key: K.plant_comparison(tables[key.removesuffix(f"-{v.scenario.engine}")], tables[key]) for key, v in engines.items()
        }
        tracking = T.tracking_numbers(plan, tables, statuses, sc.force_limit)
        figs = figures.result()

    numbers = {
        "version": __version__,
        "evidence": evidence,
        "long_horizon": long,
        "plant_comparison": plant_cmp,
        "faults": faults,
        "fault_titles": {v.key: v.title for v in plan if v.key.startswith("fault-")},
        "statuses": statuses,
        "figures": figs,
        "claims": CLAIMS,
        CERTIFIED: certified,
        "tracking": tracking,
        "workspace": W.workspace_numbers(slices),
        "tightness": TG.tightness_numbers(out, tightness_runs),
    }
    if sens is not None:
        numbers["sensitivity"] = sens
    write_summary(numbers, out / "report.json")
    # report.html only (report.md points to it): the fragment is 5 MB of HTML, none of it numbers
    animations = [("3-D animation of `paper`", animation_block(tables["paper"], statuses["paper"], sc))]
    demo = next((v for v in plan if v.key == "demo"), None)
    if demo is not None and "demo" in tables:
        animations.append(
            (
                "3-D animation of `demo`",
                animation_block(
                    tables["demo"], statuses["demo"], demo.scenario, DEMO_CONTROLLERS, "demo-animation", include_plotlyjs=False
                ),
            )
        )
    blocks = _blocks(numbers, plan, sc, animations)
    (out / "report.md").write_text(to_markdown(blocks), encoding="utf-8")
    (out / "report.html").write_text(to_html(blocks, fig_dir, "stewart: reproduction of the TCAC paper"), encoding="utf-8")
    return numbers


def _draw(job):
    return job[0](*job[1:])


#: The process the figure pool was started from: its forked workers freeze their inherited objects.
_PARENT = os.getpid()
_frozen = False


def _draw_in_worker(job):
    """:func:`_draw` in a forked pool worker, whose first call moves every object it inherited (matplotlib,
    the run tables) to the collector's permanent generation: none of it becomes garbage while the worker
    draws, and each collection then scans only the figures' own objects (about 2 s of CPU over a report's
    figures). Not in the command's own process, whose later garbage the freeze would keep."""
    global _frozen
    if not _frozen and os.getpid() != _PARENT:
        gc.freeze()
        _frozen = True
    return _draw(job)


class _FigurePool:
    """Draw the figures on every core (matplotlib is single-threaded; drawing dominates the report),
    in the executor's pool (forked: the workers start with matplotlib imported, and die with the
    command)."""

    def __init__(self, jobs: dict, workers: int | None = None):
        self.jobs = jobs
        self.workers = workers

    def __enter__(self):
        import os

        from .._internal.executor import ProcessPool

        workers = min(len(self.jobs), self.workers or os.cpu_count() or 1)
        self.pool = ProcessPool(workers, start="fork").__enter__() if workers >= 2 else None
        self.futures = {k: self.pool.submit(_draw_in_worker, j) for k, j in self.jobs.items()} if self.pool else {}
        return self

    def submit(self, key: str, job: tuple) -> None:
        """One more figure, for numbers known only after the pool started."""
        self.jobs = {**self.jobs, key: job}
        if self.pool is not None:
            self.futures[key] = self.pool.submit(_draw_in_worker, job)

    def result(self) -> dict:
        if self.pool is None:
            return {k: _draw(j) for k, j in self.jobs.items()}
        return {k: f.result() for k, f in self.futures.items()}

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.__exit__(*exc)


def _blocks(n: dict, plan: list[Variant], sc: Scenario, animations=()) -> list[tuple]:
    """The report's blocks; ``animations``: (heading, ``("html", ...)`` block) of the runs' 3-D
    animations, drawn after the figures."""
    ev = n["evidence"]
    lit, pap = ev["paper-literal"], ev["paper"]
    p = sc.plant
    b: list[tuple] = [
        ("h1", "Reproduction: terminal converging adaptive control with bounded inputs"),
        (
            "p",
            "Zhao, Spurgeon, Liang, Li and Zhu: TCAC against AC on the MathWorks Stewart platform. "
            f"Every number below comes from the runs in `runs/` (stewart {n['version']}); `report.json` has them all.",
        ),
    ]
    b += [
        ("h2", "Verdicts"),
        (
            "p",
            "Each claim is judged on the paper's own numbers (`paper-literal`), on the feasible counterpart "
            f"(`paper`) and on gains designed under the certified envelope (`{CERTIFIED}`; the next section says "
            "for which loop each is proven). The rule "
            "behind each verdict is stated under Details.",
        ),
        ("table", ["claim", *COLUMNS], verdict_rows(ev)),
    ]
    b += Cert.certified_section(n)
    b += [
        ("h2", "Setup"),
        (
            "ul",
            [
                f"Plant: the `mathworks` preset, the MathWorks SimMechanics demo's numbers: platform {p.top.mass:g} kg, "
                f"legs {p.lower_leg.mass:g} kg + {p.upper_leg.mass:g} kg, home height {p.home_height:g} m, limit "
                f"{sc.force_limit:.0e} N. "
                "The task-space model is exact except for the legs' spin about their own axis (a relative inertia change below "
                "2.2e-6 within +-0.3 m / +-0.3 rad of home; docs/model.md).",
                "`paper-literal`: Section 4 and Table 1 exactly. Its straight path from q(0) to q_d "
                + (
                    f"crosses det J = 0 at s = {lit['path']['crossings_s'][0]:.3f} "
                    f"(delta = {lit['path']['crossing_q'][5]:.2f} rad)"
                    if lit["path"]["crosses_singularity"]
                    else "has no singular crossing"
                )
                + ", and the Table 1 gains command "
                + " and ".join(f"{lit['runs'][k]['commanded_at_t0']:.3g} N ({k})" for k in PAPER_CONTROLLERS)
                + f" at t = 0 against the {sc.force_limit:.0e} N limit.",
                "`paper`: the same plant, q_d, bounds, alpha, Gamma and epsilon, with the twist error mirrored "
                "(q(0) delta = 0 instead of 2, the same |dq| per axis) so that the path stays clear of the singularity "
                f"(worst cond_2(J) on it {pap['path']['worst_cond']:.3g}), and gains that respect the limit "
                "(TCAC LP1 = LP2 = 5e4, LD = 1e5, KD = 0.2; AC LP = 1e5, LD = 1e5, KD = 0.2).",
                *other_controllers_note(ev),
                f"Simulation: sampled data at {sc.control_period * 1e3:g} ms, zero-order hold, clip to the limit, then the "
                "disturbance (a 10 ms, 5e4 N impulse on every leg), RK4 inside each period. Durations: `paper-literal` "
                f"{plan[0].scenario.duration:g} s, "
                f"`paper` {sc.duration:g} s, long horizon {n['long_horizon']['TCAC']['t_end']:g} s.",
            ],
        ),
    ]
    b += [
        ("h2", "Metrics"),
        (
            "p",
            "Settling time: the first time after which max_j |e_j| stays below the tolerance to the end of the run. ITAE summed "
            "over the six axes. Peak commanded: before the clip; applied: after it.",
        ),
        (
            "table",
            [
                "run",
                "controller",
                "status",
                *(f"settle {t:g}" for t in TOLERANCES),
                "ITAE",
                "commanded at t = 0",
                "peak commanded",
                "peak applied",
                "time at limit",
                "final max abs(e)",
                "final phi_hat [kg]",
            ],
            metrics_rows(ev),
        ),
    ]
    b += [("h2", "Figures")]
    captions = {
        "fig2": "Fig. 2 analogue: tracking errors on `paper` without the disturbance; the two log panels "
        "(max |e| in m over X, Y, Z and in rad over beta, gamma, delta) show the terminal phase.",
        "fig3": f"Fig. 3 analogue: leg forces on `paper` on a linear axis with the {sc.force_limit:.0e} N limit (black); "
        f"an inset shows the forces in detail when they stay below {F.INSET_BELOW:.0%} of it.",
        "fig4": f"Fig. 4 analogue: estimates with their bounds (dotted) and the true masses {p.phi.tolist()} (black)."
        + not_adaptive_note(ev),
        "fig5": "Fig. 5 analogue: tracking errors with the impulse (dash-dotted line).",
        "fig6": "Fig. 6 analogue: leg forces with the impulse (linear axis, the limit in black).",
        "literal": "`paper-literal`: the twist angle against the straight path's singular crossing, cond_F(J), and max |e| in m "
        "and in rad; dotted lines mark where a run stopped, labelled with its status.",
        "literal_forces": "`paper-literal`: the forces, pinned at the limit by the clip.",
        "long": "`paper` over the long horizon: where the terminal error (max |e| in m and in rad) and the estimates go.",
    }
    for key, cap in captions.items():
        b.append(("img", n["figures"][key][0], cap))
    for heading, block in animations:
        b += [("h3", heading), block]
    b += details(ev, n[CERTIFIED].get("envelopes"))
    if "sensitivity" in n:
        b += S.sensitivity_section(n["sensitivity"], n["figures"]["sensitivity"][0])
    b += K.fault_section(n, ev)
    b += K.plant_section(n)
    b += W.workspace_section(n["workspace"], n["figures"]["workspace"][0])
    b += T.tracking_section(n["tracking"], n["figures"])
    b += TG.tightness_section(n["tightness"])
    b += findings(n, pap, lit)
    b += [("h2", "Errata of the paper (implemented corrected)"), ("ul", [f"{i + 1}. {e}" for i, e in enumerate(ERRATA)])]
    return b
