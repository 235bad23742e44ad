"""The report's third column, `certified`: gains designed under the certified envelope, judged by
the same rules, with C5 and C6 taken from the certificate.

The scenario is ``<scenario dir>/certified.toml`` (:func:`stewart.reproduce.runs.certified_variants`).
For TCAC and AC, :func:`stewart.certify.envelope.certify_scenario` runs in the run pool beside the
simulations (:class:`CertifyJob`) and writes ``certificates/<controller>.json`` (the envelope's
``to_dict()`` without its wall-clock seconds, so the same inputs give the same bytes);
``certificates/about.json`` records the proof budget and the provenance of the gains. The report
reads everything back from there.

Each envelope carries two verdicts (:func:`stewart.reproduce.verdicts.loop_certificates`): one for
the loop the runs use, the sampled-data loop (the law read every control period, its command held
by a zero-order hold, over [0, duration]), and one for the continuous-time closed loop (23) alone
(the law applied at every instant), which the chain proves first. The section shows both, with the
failing link and its numbers where one fails, and every run against the envelope's force bound and
radius where either loop has one.

C5 on this column asks what the paper's C5 asks of (39), of the certificate instead: that it is
proven before running for the loop that runs and keeps the forces within the limit, and that no run,
calm or kicked, on the analytic plant or on MuJoCo, leaves it (commanded force above the certified
bound, or an error outside the certified radius). A certificate of the continuous-time loop alone
does not meet it: the runs are checked against it by simulation, which is not a proof.
"""

from __future__ import annotations

import inspect
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ..simulation import AXES, Scenario
from . import verdicts as V
from .document import number_text
from .evidence import PAPER_CONTROLLERS, scenario_evidence, without_wall_clock
from .runs import CERTIFIED, DESIGN_FILE, Variant
from .verdicts import NOT_APPLICABLE

__all__ = ["DEFAULT_BUDGET", "FOLDER", "CertifyBudget", "CertifyJob", "certificate_jobs", "certified_evidence",
           "certified_numbers", "certified_section", "maneuver", "read_certificates", "run_checks",
           "write_about"]

#: Where the certificates go, in the output folder.
FOLDER = "certificates"
_ABOUT = "about.json"


@dataclass(frozen=True)
class CertifyBudget:
    """The proof budget of each certificate; None: :func:`~stewart.certify.envelope.certify_scenario`'s
    own default (see its docstring for what each one bounds)."""

    max_iterations: int | None = None
    rel_gap: float | None = None
    max_leaves: int | None = None
    mass_leaves: int | None = None
    xi_leaves: int | None = None

    def kwargs(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if v is not None}

    def describe(self) -> dict:
        """Every budget as used, defaults filled in (for the report)."""
        from ..certify.envelope import certify_scenario
        defaults = {k: p.default for k, p in inspect.signature(certify_scenario).parameters.items()
                    if k in self.__dict__}
        return {**defaults, **self.kwargs()}


#: ``stewart certify``'s own budget: the report's certificates are the ones it prints.
DEFAULT_BUDGET = CertifyBudget()


@dataclass(frozen=True, eq=False)
class CertifyJob:
    """The certified envelope of ``controller`` on ``scenario`` (with its disturbance: the certificate
    covers the kicked motion, and so the calm one), as a job of :func:`stewart.reproduce.pool.run_jobs`."""

    scenario: Scenario
    controller: str
    budget: CertifyBudget = DEFAULT_BUDGET

    def execute(self, directory: Path) -> dict:
        """Certify and write ``directory/<controller>.json``; the status entry."""
        from ..certify.envelope import certify_scenario
        from ..io import write_summary
        env = certify_scenario(self.scenario, self.controller, theorem=True, **self.budget.kwargs())
        write_summary(without_wall_clock(env.to_dict()), directory / f"{self.controller}.json")
        return {"status": "certified" if env.certified else "not certified", "message": env.verdict}


def certificate_jobs(plan: list[Variant], budget: CertifyBudget = DEFAULT_BUDGET) -> list[CertifyJob]:
    """One certificate per compared controller of `certified` ([] if the plan has no such column)."""
    kicked = {v.key: v for v in plan}.get(f"{CERTIFIED}-impulse")
    return [] if kicked is None else [CertifyJob(kicked.scenario, name, budget) for name in PAPER_CONTROLLERS]


def write_about(directory: Path, budget: CertifyBudget, provenance: dict | None) -> None:
    """``certificates/about.json``: the budget the proofs had and how the gains were found."""
    from ..io import write_summary
    write_summary({"scenario_file": f"{CERTIFIED}.toml", "budget": budget.describe(), "provenance": provenance,
                   "provenance_file": DESIGN_FILE if provenance is not None else None}, directory / _ABOUT)


def read_certificates(directory: Path) -> tuple[dict, dict]:
    """The envelope dicts by controller (those present) and ``about.json`` ({} if absent)."""
    envelopes = {}
    for name in PAPER_CONTROLLERS:
        path = directory / f"{name}.json"
        if path.is_file():
            envelopes[name] = json.loads(path.read_text(encoding="utf-8"))
    about = directory / _ABOUT
    return envelopes, (json.loads(about.read_text(encoding="utf-8")) if about.is_file() else {})


def maneuver(certified: Scenario, paper: Scenario) -> dict:
    """How `certified`'s maneuver q(0) - q_d compares with `paper`'s.

    Returns
    -------
    dict
        ``fraction``: s minimising |dq_certified - s dq_paper| (least squares); ``collinear``: the
        residual is at rounding level (so q(0) = q_d + s (q_paper(0) - q_d) on the same line when
        the two q_d agree); ``same_qd``; ``ratio_range``: the smallest and largest per-axis
        |dq_certified| / |dq_paper| (axes where `paper` moves); ``max_abs`` of each [m, rad].
    """
    dc = np.asarray(certified.q0, float) - np.asarray(certified.qd, float)
    dp = np.asarray(paper.q0, float) - np.asarray(paper.qd, float)
    s = float(dc @ dp / (dp @ dp)) if np.any(dp) else float("nan")
    resid = float(np.linalg.norm(dc - s * dp)) if np.isfinite(s) else float("inf")
    moved = np.abs(dp) > 0
    ratios = np.abs(dc[moved]) / np.abs(dp[moved])
    return {"fraction": s, "collinear": bool(resid <= 1e-9 * max(float(np.linalg.norm(dc)), 1e-300)),
            "same_qd": bool(np.array_equal(certified.qd, paper.qd)),
            "ratio_range": [float(ratios.min()), float(ratios.max())] if ratios.size else None,
            "max_abs": {"certified": float(np.abs(dc).max()), "paper": float(np.abs(dp).max())}}


def run_checks(tables: dict, statuses: dict, keys: list[str]) -> dict:
    """Per run and controller: the peak commanded |tau_i| and max_t |e_i| per axis, as the
    certificate is checked against them.

    Parameters
    ----------
    tables, statuses : dict
        variant key -> controller -> table (read back from its CSV) / status.
    keys : list of str
        The variants of the column.
    """
    out = {}
    for key in keys:
        for name in PAPER_CONTROLLERS:
            t = tables[key][name]
            cmd = np.abs(np.column_stack([t[f"tau_cmd_{i}"] for i in range(1, 7)]))
            err = np.abs(np.column_stack([t[f"e_{a}"] for a in AXES]))
            out[f"{key}/{name}"] = {"variant": key, "controller": name, "status": statuses[key][name],
                                    "peak_commanded": float(np.nanmax(cmd)),
                                    "max_abs_error": np.nanmax(err, axis=0).tolist(),
                                    "finite": bool(np.all(np.isfinite(cmd)) and np.all(np.isfinite(err)))}
    return out


def certified_evidence(by_key: dict, tables: dict, statuses: dict, envelopes: dict,
                       theorem_samples: int = 2000) -> dict:
    """The numbers and six verdicts of the column.

    C1-C4 as on `paper` (analytic plant, calm and kicked). C5 by
    :func:`~stewart.reproduce.verdicts.verdict_c5_certified` on every run of the column. C6 on
    TCAC's envelope's Theorem 1 (decided over the certified region R) when the envelope has it,
    else over the default region as on the other columns.
    """
    calm, kicked = by_key[CERTIFIED], by_key[f"{CERTIFIED}-impulse"]
    d = kicked.scenario.disturbances[0]
    env_theorem = envelopes.get("TCAC", {}).get("theorem1")
    ev = scenario_evidence(calm.scenario, (d.start, d.stop), tables[CERTIFIED], tables[f"{CERTIFIED}-impulse"],
                           statuses[CERTIFIED], statuses[f"{CERTIFIED}-impulse"], theorem_samples,
                           theorem1=env_theorem)
    keys = [k for k in by_key if k == CERTIFIED or k.startswith(f"{CERTIFIED}-")]
    checks = run_checks(tables, statuses, keys)
    ev["certificate_checks"] = checks
    ev["theorem1_region"] = ("the certified region R of TCAC's envelope" if env_theorem is not None
                             else "the default region (TCAC's envelope has no Theorem 1)")
    ev["verdicts"]["C5"] = V.verdict_c5_certified(envelopes, checks, calm.scenario.force_limit)
    return ev


def certified_numbers(plan: list[Variant], directory: Path) -> dict:
    """report.json's ``certified`` entry: present or not, and if present the scenario file, the
    maneuver against `paper`'s, the force budget, the provenance of the gains, the proof budget
    and the envelope of each controller."""
    by_key = {v.key: v for v in plan}
    if CERTIFIED not in by_key:
        return {"present": False,
                "why": f"the scenario folder has no {CERTIFIED}.toml: no certified gains to judge, so the column is absent"}
    envelopes, about = read_certificates(directory)
    sc = by_key[CERTIFIED].scenario
    missing = [k for k in PAPER_CONTROLLERS if k not in envelopes]
    if missing:
        raise ValidationError("certificates", sorted(envelopes), f"a certificate of each of {', '.join(PAPER_CONTROLLERS)} "
                              f"in {FOLDER}/ (written by `stewart reproduce`)", str(directory))
    column = {k: v for k, v in by_key.items() if k == CERTIFIED or k.startswith(f"{CERTIFIED}-")}
    return {"present": True, "scenario_file": about.get("scenario_file", f"{CERTIFIED}.toml"),
            "variants": {k: v.title for k, v in column.items()},
            "engines": sorted({v.scenario.engine for v in column.values()}), "control_period": sc.control_period,
            "duration": sc.duration,
            "maneuver": maneuver(sc, by_key["paper"].scenario), "force_budget": sc.force_limit,
            "provenance": about.get("provenance"), "provenance_file": about.get("provenance_file"),
            "budget": about.get("budget"), "envelopes": envelopes}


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


def _loop_items(name: str, e: dict, period_ms: str, duration: str) -> list[str]:
    """The two verdicts of ``name``'s envelope: the loop the runs use, then the continuous-time loop (23)."""
    sampled, continuous = V.loop_certificates(e)
    r = ", ".join(f"{x:.6g}" for x in e["radius"]) if continuous or sampled else ""
    runs = f"{name}, the loop the runs use (sampled data: zero-order hold at {period_ms} ms, t in [0, {duration}] s)"
    if sampled:
        first = (f"{runs}: **certified**: |tau_i| <= {e['force_bound']:.6g} N < limit {e['force_limit']:.6g} N and "
                 f"|q_i(t) - q_d,i| <= r_i, r = [{r}] [m, rad], for t in [0, {duration}] s")
    else:
        first = f"{runs}: **not certified**, failing link: {V.failing_link(e)}"
        period = e.get("largest_period")
        if period is not None and continuous:
            first += (f". The largest control period for which this tube's chain closes over [0, {duration}] s: "
                      f"{period:.3g} s (with the tube's proven constants)")
    cont = f"{name}, the continuous-time closed loop (23) alone (the law applied at every instant: not the loop the runs use)"
    if continuous:
        second = (f"{cont}: certified: |tau_i| <= {e['force_bound']:.6g} N < limit {e['force_limit']:.6g} N and "
                  f"|q_i(t) - q_d,i| <= r_i, r = [{r}] [m, rad], for every t >= 0")
    else:
        second = f"{cont}: not certified either, at the same link"
    return [first, second]


def certified_section(n: dict) -> list[tuple]:
    """What the `certified` column is, and each certificate, for the loop the runs use and for the
    continuous-time loop (23), against the runs."""
    cert = n[CERTIFIED]
    head = [("h2", f"The `{CERTIFIED}` column: designed gains and what is proven of them")]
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
    period_ms = f"{cert['control_period'] * 1e3:g}"
    duration = f"{cert['duration']:g}" if cert.get("duration") is not None else "duration"
    intro = (
        f"This column comes from `{cert['scenario_file']}` in the scenario folder. {_maneuver_sentence(cert['maneuver'])} "
        f"Both TCAC and AC face the same force budget, the actuator limit of {cert['force_budget']:.6g} N per leg, "
        f"and each is judged against it by `stewart.certify` (certify_scenario; proof budget {budget}). {origin} "
        "Each certificate gets two verdicts. The first is for the loop the runs use: the sampled-data loop, the law "
        f"read every {period_ms} ms from exact q and q' and its command held by a zero-order hold, over "
        f"t in [0, {duration}] s, the impulse included. The second is for the continuous-time closed loop (23) "
        "alone (the law applied at every instant), which the chain proves first and which is not the loop the runs "
        "use. The runs, on the analytic plant"
        + (f" and on the {' and '.join(_ENGINE_NAMES.get(e, e) for e in others)} one" if others else "")
        + f", without and with the impulse ({sc_runs}), are compared with the envelope's force bound and radius "
        "where either loop has one: a check by simulation, not a proof. "
        "C1-C4 use the same rules as the other columns; C5 uses the certificate of the loop the runs use in place "
        "of (39) and C6 takes Theorem 1's conditions over the certified region."
    )
    items = []
    for name, e in cert["envelopes"].items():
        items += _loop_items(name, e, period_ms, duration)
    rows = []
    for label, c in ev["certificate_checks"].items():
        e = cert["envelopes"][c["controller"]]
        sampled, continuous = V.loop_certificates(e)
        inside = None
        if sampled or continuous:
            ratios = [x / r for x, r in zip(c["max_abs_error"], e["radius"])]
            # NaN (a run that blew up) compares False: outside
            inside = bool(c["peak_commanded"] <= e["force_bound"] and all(q <= 1 for q in ratios))
        if sampled:
            loop_run = "certified: inside" if inside else "certified: **outside: the run left its certificate**"
        else:
            loop_run = "not certified (no bound)"
        if continuous:
            cells = [
                number_text(e["force_bound"], ".6g", " N"),
                f"{c['peak_commanded'] / e['force_bound']:.3g}",
                number_text(max(e["radius"]), ".4g"),
                f"{max(ratios):.3g} ({AXES[int(np.argmax(ratios))]})",
                "yes" if inside else "**no: the run left it**",
            ]
        else:
            cells = ["none (not certified)", NOT_APPLICABLE, NOT_APPLICABLE, NOT_APPLICABLE, NOT_APPLICABLE]
        rows.append(
            [
                f"`{c['variant']}`",
                c["controller"],
                c["status"],
                number_text(c["peak_commanded"], ".4g", " N"),
                number_text(max(c["max_abs_error"]), ".3g"),
                loop_run,
                *cells,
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
                "max abs(e_i)",
                "loop the runs use (sampled data)",
                "continuous-time (23) force bound",
                "peak / bound",
                "continuous-time (23) radius (largest)",
                "max_t abs(e_i) / r_i (worst axis)",
                "inside the continuous-time envelope (simulation)",
            ],
            rows,
        ),
        ("p", f"C5 on `{CERTIFIED}`: **{v5['verdict']}**: {v5['why']}."),
    ]
