"""The claims of the paper and the report's text about them: the verdict table, the metrics table,
the details behind each verdict, what else the runs show, and the errata."""

from __future__ import annotations

import json

import numpy as np

from .document import number_text, settle_text
from .evidence import ADAPTIVE_TYPES, PAPER_CONTROLLERS
from .runs import CERTIFIED
from .verdicts import NOT_APPLICABLE

__all__ = [
    "CLAIMS",
    "COLUMNS",
    "ERRATA",
    "details",
    "findings",
    "metrics_rows",
    "not_adaptive_note",
    "other_controllers_note",
    "verdict_rows",
]

#: The verdict columns: the paper's own numbers, the feasible counterpart, and gains designed under the
#: certified envelope (the last one absent when the scenario folder has no certified.toml).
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


def verdict_rows(evidence: dict) -> list[list[str]]:
    """The verdict table's rows: per claim, its text and each column's verdict with its reason (a
    column absent from ``evidence`` says so)."""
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


def metrics_rows(evidence: dict) -> list[list[str]]:
    """The metrics table's rows: one per run (calm and kicked) and controller of each column."""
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
                        *(settle_text(s[k]) for k in s),
                        number_text(r["itae_sum"]),
                        number_text(r["commanded_at_t0"], ".4g", " N"),
                        number_text(r["peak_commanded"], ".4g", " N"),
                        number_text(r["peak_applied"], ".4g", " N"),
                        number_text(r["time_at_limit"], ".3f", " s"),
                        number_text(r["final_error_max"]),
                        _phi_cell(r["final_phi_hat"]),
                    ]
                )
    return rows


def _phi_cell(phi) -> str:
    return ", ".join(f"{x:.1f}" for x in phi) if isinstance(phi, list) else f"{phi} (no estimates)"


def not_adaptive_note(ev: dict) -> str:
    """Fig. 4's caption note on the controllers without estimates ("" if every one has them)."""
    others = [k for k, t in ev["paper"]["other_controllers"].items() if t not in ADAPTIVE_TYPES]
    return f" {', '.join(others)}: {NOT_APPLICABLE} (no estimates)." if others else ""


def other_controllers_note(ev: dict) -> list[str]:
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


def _other_envelope_conditions(envelopes: dict) -> list[str]:
    """Theorem 1 as the other controllers' envelopes decide it: shown, not judged (C6 takes TCAC's
    gains, on every column)."""
    return [
        f"`{CERTIFIED}`, {name}'s envelope (shown, not judged), {cond['name'].split(':')[0]}: **{cond['status']}**."
        for name, e in envelopes.items()
        if name != "TCAC"
        for cond in (e.get("theorem1") or [])
    ]


def details(ev: dict, envelopes: dict | None = None) -> list[tuple]:
    """The rule and the numbers behind each verdict, per claim; for C6 how Theorem 1 was decided."""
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


def _round(x):
    """Floats to 4 significant digits, at any depth (a non-finite one as its text), for the details."""
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v) for v in x]
    if isinstance(x, float):
        return float(f"{x:.4g}") if np.isfinite(x) else str(x)
    return x


def findings(n: dict, pap: dict, lit: dict) -> list[tuple]:
    """What else the runs show: the long horizon, the estimates, how conservative (39) is and
    Condition 1 with Table 1's epsilon."""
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
