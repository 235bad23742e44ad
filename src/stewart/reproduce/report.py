"""Build the reproduction report from the run folders: figures, report.json, report.md, report.html.

Everything is read back from ``DIR/runs/<variant>/<controller>.csv`` and ``status.json``; no
number in the report is typed in.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..io import write_summary
from ..kinematics import scan_path
from ..simulation import AXES, Scenario
from . import certified as Cert
from . import figures as F
from . import sensitivity as S
from . import tracking as T
from . import workspace as W
from .animation import DEMO_CONTROLLERS, animation_block
from .document import to_html, to_markdown
from .evidence import ADAPTIVE_TYPES, PAPER_CONTROLLERS, TOLERANCES, controller_types, run_numbers, scenario_evidence
from .runs import CERTIFIED, TRACKING, Variant, read_csv_table
from .verdicts import NOT_APPLICABLE

__all__ = ["build_report", "load_runs", "CLAIMS", "ERRATA", "COLUMNS"]

#: The verdict columns: the paper's own numbers, the feasible counterpart, and certified gains
#: (the last one absent when the scenario folder has no certified.toml).
COLUMNS = ("paper-literal", "paper", CERTIFIED)

CLAIMS = {
    "C1": "TCAC converges faster than AC",
    "C2": "both controllers stay within the 5e5 N limit",
    "C3": "the parameter estimates stay bounded",
    "C4": "TCAC is more robust to the impulse",
    "C5": "the force bound can be computed a priori by (39) and keeps the forces within the limit",
    "C6": "Theorem 1's conditions hold for the gains used",
}

ERRATA = [
    "(2), (17): with the appendix's J = dL/dq the dynamics are M q'' + C q' + G = J^T tau and the control is tau = J^-T [...]; "
    "the paper writes J and J^-1.",
    "(A9): sin(beta) sin(gamma) sin(delta + pi/3) should read sin(beta) cos(gamma) sin(delta + pi/3), as in (A12) and (A15).",
    "Property 1: the lower bound of M must be > 0.",
    "(39): L_PD is L_D.",
    "Section 4 lost the underlines of the lower bounds: phi_min = [1000, 62, 31], phi_max = [1300, 108, 72]; they contain the "
    "true masses only if phi_2 is the lower-leg mass (92.11) and phi_3 the upper-leg mass (51.81).",
    "(21): i runs over the r = 3 parameters, not 1..6.",
    "(20) uses Tanh(dq) where the proof needs Tanh(KP1 dq); equal when KP1 = I.",
    "Section 4's X, Y, Z are displacements from home; as absolute heights they would put the platform below the legs' reach.",
    "(A19), found here: the last term -dL_i/dY_T2 (a/sqrt 3) sin(beta) sin(delta) needs a plus sign (T2 enters (A10)-(A12) with "
    "a minus); tests/test_kinematics.py shows the printed form is wrong wherever beta sin(delta) != 0.",
]


def load_runs(out: Path, plan: list[Variant]) -> tuple[dict, dict]:
    """Tables and statuses of every run, read back from the files in ``out/runs``."""
    tables, statuses = {}, {}
    for v in plan:
        folder = out / "runs" / v.key
        st = json.loads((folder / "status.json").read_text(encoding="utf-8"))
        statuses[v.key] = {k: x["status"] for k, x in st.items()}
        tables[v.key] = {k: read_csv_table(folder / f"{k}.csv") for k in st}
    return tables, statuses


def _f(x, fmt=".3g", unit=""):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "never" if x is None else "inf"
    return f"{x:{fmt}}{unit}"


def _settle(x):
    return "never" if x is None else f"{x:.3f} s"


def build_report(
    out: Path,
    plan: list[Variant],
    theorem_samples: int = 2000,
    sensitivity: S.Grid | None = S.DEFAULT_GRID,
    workers: int | None = None,
) -> dict:
    """Compute the evidence, draw the figures, write report.json / .md / .html into ``out``.

    ``sensitivity``: the gain grid whose runs are in ``out/runs/sensitivity``
    (:mod:`stewart.reproduce.sensitivity`); None: the report has no sensitivity section.
    ``workers``: processes drawing the figures (default: one per core; 1 draws them here)."""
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
        long = {k: _long_numbers(t, sc, k in adaptive) for k, t in tables["paper-long"].items()}
        engines = {v.key: v for v in plan if v.scenario.engine != "analytic" and v.key not in TRACKING}
        faults = {
            v.key: {k: run_numbers(t, sc.force_limit, statuses[v.key][k], k in adaptive) for k, t in tables[v.key].items()}
            for v in plan
            if v.key.startswith("fault-")
        }
        # each against the same variant on the analytic plant ("paper-mujoco" against "paper")
        plant_cmp = {
            key: _plant_comparison(tables[key.removesuffix(f"-{v.scenario.engine}")], tables[key]) for key, v in engines.items()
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


class _FigurePool:
    """Draw the figures on every core (matplotlib is single-threaded; drawing dominates the report),
    in the executor's pool (forked: the workers start with matplotlib imported, and die with the
    command)."""

    def __init__(self, jobs: dict, workers: int | None = None):
        self.jobs = jobs
        self.workers = workers

    def __enter__(self):
        import os

        from ..executor import ProcessPool

        workers = min(len(self.jobs), self.workers or os.cpu_count() or 1)
        self.pool = ProcessPool(workers, start="fork").__enter__() if workers >= 2 else None
        self.futures = {k: self.pool.submit(_draw, j) for k, j in self.jobs.items()} if self.pool else {}
        return self

    def submit(self, key: str, job: tuple) -> None:
        """One more figure, for numbers known only after the pool started."""
        self.jobs = {**self.jobs, key: job}
        if self.pool is not None:
            self.futures[key] = self.pool.submit(_draw, job)

    def result(self) -> dict:
        if self.pool is None:
            return {k: _draw(j) for k, j in self.jobs.items()}
        return {k: f.result() for k, f in self.futures.items()}

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.__exit__(*exc)


def _long_numbers(table, sc: Scenario, adaptive: bool = True) -> dict:
    e = np.max(np.abs(np.column_stack([table[f"e_{a}"] for a in AXES])), axis=1)
    t = table["t"]
    last = t >= t[-1] - 1.0
    k4 = int(np.argmin(np.abs(t - 4.0)))
    errors = {
        "t_end": float(t[-1]),
        "final_error_max": float(e[-1]),
        "error_at_4s": float(e[k4]),
        "last_second_error_min": float(e[last].min()),
        "last_second_error_max": float(e[last].max()),
    }
    if not adaptive:  # no estimates to follow
        return {
            **errors,
            **{k: NOT_APPLICABLE for k in ("bound_touches_second_half", "final_phi_hat", "last_second_phi_range")},
            "phi_true": sc.plant.phi.tolist(),
        }
    phi = np.column_stack([table[f"phi_hat_{k}"] for k in range(1, 4)])
    spec = sc.controller("TCAC").params
    half = t >= t[-1] / 2
    at_bound = np.isclose(phi[half], spec["phi_min"], rtol=0, atol=1e-9) | np.isclose(
        phi[half], spec["phi_max"], rtol=0, atol=1e-9
    )
    touches = int(np.sum(np.diff(at_bound.astype(int), axis=0) == 1))
    return {
        **errors,
        "bound_touches_second_half": touches,
        "final_phi_hat": phi[-1].tolist(),
        "last_second_phi_range": (phi[last].max(0) - phi[last].min(0)).tolist(),
        "phi_true": sc.plant.phi.tolist(),
    }


def _plant_comparison(ref: dict, other: dict) -> dict:
    """How far an other plant's error histories are from the analytic plant's, per controller."""
    out = {}
    for k in ref:
        if k not in other:
            continue
        n = min(len(ref[k]["t"]), len(other[k]["t"]))
        ea = np.column_stack([ref[k][f"e_{a}"][:n] for a in AXES])
        eb = np.column_stack([other[k][f"e_{a}"][:n] for a in AXES])
        e0 = np.abs(ea[0]).max()
        diff = np.abs(ea - eb).max(axis=1)
        t = ref[k]["t"][:n]
        upto1 = t <= 1.0 + 1e-12
        out[k] = {
            "max_diff_over_initial_up_to_1s": float(diff[upto1].max() / e0),
            "max_diff_over_initial": float(diff.max() / e0),
            "final_diff": float(diff[-1]),
        }
    return out


def _verdict_rows(evidence: dict) -> list[list[str]]:
    rows = []
    for c, text in CLAIMS.items():
        cells = [f"**{c}** {text}"]
        for base in COLUMNS:
            if base not in evidence:
                cells.append(f"**absent**: no {base}.toml in the scenario folder")
                continue
            v = evidence[base]["verdicts"][c]
            cells.append(f"**{v['verdict']}**: {v['why']}")
        rows.append(cells)
    return rows


def _metrics_rows(evidence: dict) -> list[list[str]]:
    rows = []
    for base in (b for b in COLUMNS if b in evidence):
        for label, runs in ((base, evidence[base]["runs"]), (f"{base} + impulse", evidence[base]["runs_impulse"])):
            for name, r in runs.items():
                s = r["settling"]
                rows.append(
                    [
                        label,
                        name,
                        r["status"] + ("" if r["status"] == "completed" else f" at {r['t_end']:.3f} s"),
                        *(_settle(s[k]) for k in s),
                        _f(r["itae_sum"]),
                        _f(r["commanded_at_t0"], ".4g", " N"),
                        _f(r["peak_commanded"], ".4g", " N"),
                        _f(r["peak_applied"], ".4g", " N"),
                        _f(r["time_at_limit"], ".3f", " s"),
                        _f(r["final_error_max"]),
                        _phi_cell(r["final_phi_hat"]),
                    ]
                )
    return rows


def _phi_cell(phi) -> str:
    return ", ".join(f"{x:.1f}" for x in phi) if isinstance(phi, list) else f"{phi} (no estimates)"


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
            f"(`paper`) and on gains that the certified envelope covers (`{CERTIFIED}`, next section). The rule "
            "behind each verdict is stated under Details.",
        ),
        ("table", ["claim", *COLUMNS], _verdict_rows(ev)),
    ]
    b += _certified_section(n)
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
                *_other_controllers_note(ev),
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
            _metrics_rows(ev),
        ),
    ]
    b += [("h2", "Figures")]
    captions = {
        "fig2": "Fig. 2 analogue: tracking errors on `paper` without the disturbance; the two log panels "
        "(max |e| in m over X, Y, Z and in rad over beta, gamma, delta) show the terminal phase.",
        "fig3": f"Fig. 3 analogue: leg forces on `paper` on a linear axis with the {sc.force_limit:.0e} N limit (black); "
        f"an inset shows the forces in detail when they stay below {F.INSET_BELOW:.0%} of it.",
        "fig4": f"Fig. 4 analogue: estimates with their bounds (dotted) and the true masses {p.phi.tolist()} (black)."
        + _not_adaptive_note(ev),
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
    b += _details(ev, n[CERTIFIED].get("envelopes"))
    if "sensitivity" in n:
        b += _sensitivity_section(n["sensitivity"], n["figures"]["sensitivity"][0])
    b += _fault_section(n, ev)
    b += _plant_section(n)
    b += W.workspace_section(n["workspace"], n["figures"]["workspace"][0])
    b += T.tracking_section(n["tracking"], n["figures"])
    b += _findings(n, pap, lit)
    b += [("h2", "Errata of the paper (implemented corrected)"), ("ul", [f"{i + 1}. {e}" for i, e in enumerate(ERRATA)])]
    return b


def _sensitivity_section(sens: dict, figure: str) -> list[tuple]:
    """C1 over the gain grid: what the grid is, the counts, the figure and one row per point."""
    ax = sens["axes"]
    lp = "; ".join(
        f"{name}'s {', '.join(f'{k} = {_gain(v)}' for k, v in gains.items())}" for name, gains in sens["scaled_gains"].items()
    )
    own = sens["own_point"]
    rows = [
        [
            _f(r["lp_scale"], "g"),
            _f(r["Gamma"], "g"),
            _f(r["epsilon"], "g"),
            f"**{r['verdict']}**" + (" (the scenario's own gains)" if r["own"] else ""),
            *(f"{_settle(r['settling']['TCAC'][k])} / {_settle(r['settling']['AC'][k])}" for k in sens["tolerances"]),
            r["why"]
            if all(s == "completed" for s in r["status"].values())
            else r["why"] + ": " + ", ".join(f"{k} {s}" for k, s in r["status"].items()),
        ]
        for r in sens["points"]
    ]
    by_scale = "; ".join(
        f"LP scale {s:g}: "
        + ", ".join(f"{sum(r['verdict'] == v and r['lp_scale'] == s for r in sens['points'])} {v}" for v in S.VERDICTS)
        for s in ax["lp_scale"]
    )
    return [
        ("h2", "Sensitivity of C1 to the gains"),
        (
            "p",
            f"C1 judged again, by the same rule, on `paper` without the disturbance ({_f(sens['duration'], 'g')} s, "
            f"analytic plant) over a grid of {sens['total']} gain points: Gamma in "
            f"{{{', '.join(f'{x:g}' for x in ax['Gamma'])}}} "
            f"and epsilon in {{{', '.join(f'{x:g}' for x in ax['epsilon'])}}}, set in both TCAC and AC, and an LP scale in "
            f"{{{', '.join(f'{x:g}' for x in ax['lp_scale'])}}} multiplying {lp}. Every other gain is the scenario's own. "
            + (
                "The scenario's own gains are outlined in black."
                if own
                else "The scenario's own gains are not a point of this grid."
            ),
        ),
        ("p", f"{S.summary_sentence(sens)} By LP scale: {by_scale}."),
        (
            "img",
            figure,
            (
                "C1 over the gain grid, one panel per LP scale: each cell is coloured by the verdict and shows "
                "TCAC's and AC's overall settling times at each tolerance (never: not settled by the end)."
            ),
        ),
        ("table", ["LP scale", "Gamma", "epsilon", "C1", *(f"settle {k} TCAC / AC" for k in sens["tolerances"]), "why"], rows),
    ]


def _gain(v) -> str:
    return ", ".join(f"{x:g}" for x in v) if isinstance(v, list) else f"{v:g}"


def _not_adaptive_note(ev: dict) -> str:
    others = [k for k, t in ev["paper"]["other_controllers"].items() if t not in ADAPTIVE_TYPES]
    return f" {', '.join(others)}: {NOT_APPLICABLE} (no estimates)." if others else ""


def _other_controllers_note(ev: dict) -> list[str]:
    """One setup item on the controllers of the scenario files besides TCAC and AC, if any."""
    others = {**ev["paper-literal"]["other_controllers"], **ev["paper"]["other_controllers"]}
    if not others:
        return []
    named = ", ".join(f"{k} ({t})" for k, t in others.items())
    return [
        f"Other controllers in the scenario files: {named}. They are run on every variant and appear in the metrics "
        f"and in the error and force figures. The claims, and so the verdicts, are about {' and '.join(PAPER_CONTROLLERS)} "
        "only. Estimates (Fig. 4, C3) apply only to the adaptive types (tcac, ac), and the bound (39) (C5) only to "
        f"the bounded family (tcac, ac, tpd). For the others these are marked {NOT_APPLICABLE}."
    ]


def _fault_section(n: dict, ev: dict) -> list[tuple]:
    """How TCAC and AC cope with sensor and actuator faults (`paper`, no impulse)."""
    rows = []
    clean = ev["paper"]["runs"]
    for name, r in clean.items():
        rows.append(
            [
                "none",
                name,
                r["status"],
                _settle(r["settling"]["0.001"]),
                _f(r["final_error_max"]),
                _f(r["peak_applied"], ".4g", " N"),
                _f(r["time_at_limit"], ".3f", " s"),
            ]
        )
    for key, runs in n["faults"].items():
        for name, r in runs.items():
            rows.append(
                [
                    n["fault_titles"][key].removeprefix("paper with "),
                    name,
                    r["status"] + ("" if r["status"] == "completed" else f" at {r['t_end']:.3f} s"),
                    _settle(r["settling"]["0.001"]),
                    _f(r["final_error_max"]),
                    _f(r["peak_applied"], ".4g", " N"),
                    _f(r["time_at_limit"], ".3f", " s"),
                ]
            )
    better = []
    for key, runs in n["faults"].items():
        if {"TCAC", "AC"} <= set(runs):
            t_, a_ = runs["TCAC"]["final_error_max"], runs["AC"]["final_error_max"]
            better.append(
                f"{n['fault_titles'][key].removeprefix('paper with ')}: final max |e| TCAC {t_:.2g}, AC {a_:.2g} "
                f"({'TCAC' if t_ < a_ else 'AC'} lower)"
            )
    return [
        ("h2", "Faults: how TCAC and AC cope"),
        (
            "p",
            "`paper` without the impulse, one fault at a time (scenario keys `[sensor]` and `[[actuator_fault]]`). "
            "The error is the true one, whatever the sensor reports; applied forces never exceed the limit or the cap.",
        ),
        ("table", ["fault", "controller", "status", "settle 0.001", "final max abs(e)", "peak applied", "time at limit"], rows),
        ("ul", better),
    ]


def _plant_section(n: dict) -> list[tuple]:
    if not n["plant_comparison"]:
        return []
    items = []
    for key, cmp_ in n["plant_comparison"].items():
        for k, v in cmp_.items():
            items.append(
                f"`{key}`, {k}: the error histories differ by at most {v['max_diff_over_initial_up_to_1s']:.2g} "
                f"of the initial error up to 1 s ({v['max_diff_over_initial']:.2g} over the whole run) and by "
                f"{v['final_diff']:.2g} at the end."
            )
    return [
        ("h2", "The same controllers on an independent multibody plant (MuJoCo)"),
        (
            "p",
            "The controllers are designed on the analytic model and run on a closed-chain MuJoCo model generated from "
            "the same platform: legs on universal joints and slides, top joints as connect constraints (docs/mujoco.md).",
        ),
        ("ul", items),
    ]


def _other_envelope_conditions(envelopes: dict) -> list[str]:
    """Theorem 1 as the other controllers' envelopes decide it: shown, not judged (C6 takes TCAC's
    gains, on every column)."""
    return [
        f"`{CERTIFIED}`, {name}'s envelope (shown, not judged), {cond['name'].split(':')[0]}: **{cond['status']}**."
        for name, e in envelopes.items()
        if name != "TCAC"
        for cond in (e.get("theorem1") or [])
    ]


def _details(ev: dict, envelopes: dict | None = None) -> list[tuple]:
    out = [("h2", "Details: the rule and the numbers behind each verdict")]
    bases = [b for b in COLUMNS if b in ev]
    for c, text in CLAIMS.items():
        out.append(("h3", f"{c}: {text}"))
        out.append(("p", f"Rule: {ev['paper']['verdicts'][c]['rule']}."))
        if CERTIFIED in ev and ev[CERTIFIED]["verdicts"][c]["rule"] != ev["paper"]["verdicts"][c]["rule"]:
            out.append(("p", f"Rule on `{CERTIFIED}`: {ev[CERTIFIED]['verdicts'][c]['rule']}."))
        items = []
        for base in bases:
            v = ev[base]["verdicts"][c]
            items.append(f"`{base}`: **{v['verdict']}**. Numbers: `{json.dumps(_round(v['numbers']))}`")
        out.append(("ul", items))
        if c == "C6":
            out.append(
                (
                    "p",
                    "How Theorem 1 was decided: 'satisfied' only when a condition is proven with the rigorous "
                    "constants (m_bar, m_low and xi_chi bounded by branch and bound in ball arithmetic over the "
                    "region, stewart.certify), 'violated' only when it fails already with a sampled witness (a "
                    "value at a pose of the region, which every valid constant is at least), 'undecided' "
                    "otherwise."
                    + (
                        f" On `{CERTIFIED}` the conditions are decided over {ev[CERTIFIED]['theorem1_region']}."
                        if CERTIFIED in ev
                        else ""
                    ),
                )
            )
            out.append(
                (
                    "ul",
                    [
                        f"`{base}`, {cond['name'].split(':')[0]}: **{cond['status']}**. {cond['how']}"
                        for base in bases
                        for cond in ev[base]["theorem1"]
                    ]
                    + _other_envelope_conditions(envelopes or {}),
                )
            )
    return out


#: How the report names an engine.
_ENGINE_NAMES = {"mujoco": "MuJoCo"}


def _quoted(entry: dict) -> str:
    """``key = value, ...``; a command in backticks, so that it reads as one."""
    return ", ".join(
        f"{k} = " + (f"`{v}`" if k == "command" else v if isinstance(v, str) else json.dumps(v)) for k, v in entry.items()
    )


def _provenance(prov: dict) -> str:
    """The design record's quoted keys (:func:`stewart.reproduce.runs.read_provenance`) as text."""
    parts = [_quoted({k: v for k, v in prov.items() if k != "controllers"})]
    parts += [_quoted(e) for e in prov.get("controllers", [])]
    parts = [p for p in parts if p]
    return "; ".join(parts) if parts else "none of the keys quoted here (controller, trials, seed, study, command)"


def _percent(x: float) -> str:
    return f"{100 * x:.3g} %"


def _maneuver_sentence(m: dict) -> str:
    """What `certified`'s maneuver is, relative to `paper`'s (:func:`stewart.reproduce.certified.maneuver`)."""
    size = f"largest |q_i(0) - q_d,i| {m['max_abs']['certified']:.3g} against `paper`'s {m['max_abs']['paper']:.3g} [m, rad]"
    target = "toward the same q_d" if m["same_qd"] else "toward its own q_d (not `paper`'s)"
    if m["collinear"]:
        return (
            f"Its maneuver is {_percent(m['fraction'])} of `paper`'s, {target}: q(0) - q_d = {m['fraction']:.4g} "
            f"(q_paper(0) - q_d) ({size})."
        )
    lo, hi = m["ratio_range"] or (float("nan"), float("nan"))
    return (
        f"Its maneuver, {target}, is not along `paper`'s: per axis it is {_percent(lo)} to {_percent(hi)} of "
        f"`paper`'s, {_percent(m['fraction'])} by least squares ({size})."
    )


def _certified_section(n: dict) -> list[tuple]:
    """What the `certified` column is, and each certificate against the runs it covers."""
    cert = n[CERTIFIED]
    head = [("h2", f"The `{CERTIFIED}` column: gains under a certificate")]
    if not cert["present"]:
        return head + [
            (
                "p",
                f"Absent: {cert['why']}. Put a {CERTIFIED}.toml (for example one written by "
                "`stewart design`) beside paper.toml to get it.",
            )
        ]
    ev = n["evidence"][CERTIFIED]
    prov = cert["provenance"]
    if prov is not None:
        origin = f"The gains come from `stewart design`, as {cert['provenance_file']} beside it records: {_provenance(prov)}."
    else:
        origin = f"No {CERTIFIED}.design.json lies beside it: the gains are hand-set."
    others = [e for e in cert["engines"] if e != "analytic"]
    sc_runs = ", ".join(f"`{k}`" for k in cert["variants"])
    budget = ", ".join(f"{k} = {v}" for k, v in (cert["budget"] or {}).items())
    intro = (
        f"This column comes from `{cert['scenario_file']}` in the scenario folder. {_maneuver_sentence(cert['maneuver'])} "
        f"Both TCAC and AC face the same force budget, the actuator limit of {cert['force_budget']:.6g} N per leg, "
        f"and each is certified against it by `stewart.certify` (certify_scenario; proof budget {budget}). {origin} "
        "The certificate covers the continuous-time closed loop (the law applied at every instant, q and q' exact, "
        f"the impulse included); the sampled loop the runs use (a {cert['control_period'] * 1e3:g} ms zero-order "
        "hold) is not certified, and the runs check the certificate on it by simulation only, on the analytic plant"
        + (f" and on the {' and '.join(_ENGINE_NAMES.get(e, e) for e in others)} one" if others else "")
        + f", without and with the impulse: {sc_runs}. "
        "C1-C4 use the same rules as the other columns; C5 uses the certificate in place of (39) and C6 "
        "takes Theorem 1's conditions over the certified region."
    )
    items = []
    for name, e in cert["envelopes"].items():
        items.append(
            f"{name}: **{e['verdict']}**"
            if e["certified"]
            else f"{name}: **not certified**, failing link: {e['verdict'].removeprefix('not certified: ')}"
        )
    rows = []
    for label, c in ev["certificate_checks"].items():
        e = cert["envelopes"][c["controller"]]
        if e["certified"]:
            ratios = [x / r for x, r in zip(c["max_abs_error"], e["radius"])]
            inside = c["peak_commanded"] <= e["force_bound"] and all(q <= 1 for q in ratios)
            cells = [
                _f(e["force_bound"], ".6g", " N"),
                f"{c['peak_commanded'] / e['force_bound']:.3g}",
                _f(max(e["radius"]), ".4g"),
                f"{max(ratios):.3g} ({AXES[int(np.argmax(ratios))]})",
                "yes" if inside else "**no: it left the certificate**",
            ]
        else:
            cells = ["none (not certified)", NOT_APPLICABLE, NOT_APPLICABLE, NOT_APPLICABLE, NOT_APPLICABLE]
        rows.append(
            [
                f"`{c['variant']}`",
                c["controller"],
                c["status"],
                _f(c["peak_commanded"], ".4g", " N"),
                cells[0],
                cells[1],
                _f(max(c["max_abs_error"]), ".3g"),
                *cells[2:],
            ]
        )
    v5 = ev["verdicts"]["C5"]
    return head + [
        ("p", intro),
        ("ul", items),
        (
            "table",
            [
                "run",
                "controller",
                "status",
                "peak commanded",
                "certified bound",
                "peak / bound",
                "max abs(e_i)",
                "certified radius (largest)",
                "max_t abs(e_i) / r_i (worst axis)",
                "inside",
            ],
            rows,
        ),
        ("p", f"C5 on `{CERTIFIED}`: **{v5['verdict']}**: {v5['why']}."),
    ]


def _round(x):
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v) for v in x]
    if isinstance(x, float):
        return float(f"{x:.4g}") if np.isfinite(x) else str(x)
    return x


def _findings(n: dict, pap: dict, lit: dict) -> list[tuple]:
    lh = n["long_horizon"]
    items = []
    t_, a_ = lh["TCAC"], lh["AC"]
    items.append(
        f"Long horizon ({t_['t_end']:g} s): TCAC's max |e| is {t_['error_at_4s']:.2g} at 4 s and {t_['final_error_max']:.2g} "
        f"at the end; in the last second it stays between {t_['last_second_error_min']:.2g} and "
        f"{t_['last_second_error_max']:.2g}. AC's stays between {a_['last_second_error_min']:.2g} and "
        f"{a_['last_second_error_max']:.2g} in the last second."
    )
    for name, r in (("TCAC", t_), ("AC", a_)):
        off = [abs(x - y) / y for x, y in zip(r["final_phi_hat"], r["phi_true"])]
        items.append(
            f"{name}'s estimates end at {[round(x, 1) for x in r['final_phi_hat']]} kg against the true "
            f"{r['phi_true']} (largest relative gap {max(off):.0%}); in the last second they still move by up to "
            f"{max(r['last_second_phi_range']):.3g} kg, and touch a bound {r['bound_touches_second_half']} times in the "
            "second half of the run."
        )
    if max(a_["last_second_phi_range"]) > 10 * max(max(t_["last_second_phi_range"]), 1e-12):
        items.append(
            "Adaptation speed against the fractional term: with the same Gamma and epsilon, AC's estimates keep sweeping "
            "while its error stays at the level above, a sustained oscillation. TCAC's fractional term makes the error, "
            "and with it the drive Tanh(KP1 dq) of the adaptive law (20), small early, so its estimates slow down "
            "long before they reach the true masses: both then approach their limits only slowly."
        )
    b = pap["bounds"]["TCAC"]
    items.append(
        f"(39) is valid but conservative: on `paper` it gives {b['bound39_at_q0']:.3g} N at q(0) against a measured "
        f"peak of {b['peak_commanded']:.3g} N ({b['bound39_at_q0'] / b['peak_commanded']:.0f}x), so it does not certify "
        "the 5e5 N limit for gains that in fact never come near it."
    )
    th = {c["name"].split(":")[0]: c for c in lit["theorem1"]}
    c1 = th["Condition 1"]
    if c1["status"] == "violated":  # a witness: the sampled m_bar already breaks it
        items.append(
            f"With Table 1's epsilon = 500, Condition 1 needs m_bar eps^2 <= {c1['rhs']:.3g}, but already the "
            f"m_bar met at a pose of the region gives {c1['lhs']:.3g}: (24) is not even positive definite on "
            "this plant."
        )
    else:
        items.append(f"With Table 1's epsilon = 500, Condition 1 is {c1['status']}: {c1['how']}")
    return [("h2", "What else the runs show"), ("ul", items)]
