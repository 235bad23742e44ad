"""Verdicts on the paper's claims, each a pure function of measured numbers with a stated rule.

Every verdict is "holds", "fails" or "undecided"; ``rule`` says how the numbers decide it
and ``numbers`` are the measurements it used. The report prints all three, so a reader can
re-derive each verdict, and the tests flip each one by changing the numbers.
"""

from __future__ import annotations

import math

from ..analysis.theorem import SATISFIED, UNDECIDED, VIOLATED
from ..certify.envelope import SAMPLED_LINK

__all__ = [
    "HOLDS",
    "FAILS",
    "UNDECIDED",
    "NOT_APPLICABLE",
    "verdict_c1",
    "verdict_c2",
    "verdict_c3",
    "verdict_c4",
    "verdict_c5",
    "verdict_c5_certified",
    "loop_certificates",
    "failing_link",
    "verdict_c6",
]

HOLDS, FAILS = "holds", "fails"
#: What the report says of a number that a controller type does not have (the estimates of a
#: non-adaptive controller, the bound (39) outside the bounded family).
NOT_APPLICABLE = "not applicable"


def _t(x) -> float:
    """A settling time, with 'never settled' (None or NaN) as +inf."""
    return math.inf if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def _v(verdict, rule, numbers, why):
    return {"verdict": verdict, "rule": rule, "numbers": numbers, "why": why}


def verdict_c1(settle_tcac: dict, settle_ac: dict, completed: bool) -> dict:
    """C1, TCAC converges faster than AC.

    ``settle_*`` map a tolerance label ("0.01", ...) to the overall settling time [s] (None if the
    run never settles to it). Rule: with both runs completed, holds if TCAC settles no later than
    AC at every tolerance and strictly earlier at one at least; fails if AC settles strictly
    earlier at any tolerance; undecided if the runs did not complete, or neither settles.
    """
    rule = (
        "both runs complete; TCAC's overall settling time <= AC's at every tolerance and < at one "
        "at least -> holds; AC strictly earlier at any tolerance -> fails"
    )
    nums = {"TCAC": settle_tcac, "AC": settle_ac}
    if not completed:
        return _v(UNDECIDED, rule, nums, "a run did not complete, so neither converged")
    pairs = [(k, _t(settle_tcac[k]), _t(settle_ac[k])) for k in settle_tcac]
    if all(math.isinf(a) and math.isinf(b) for _, a, b in pairs):
        return _v(UNDECIDED, rule, nums, "neither controller settled to any tolerance")
    if any(b < a for _, a, b in pairs):
        worse = [k for k, a, b in pairs if b < a]
        return _v(FAILS, rule, nums, f"AC settles first to {', '.join(worse)}")
    if any(a < b for _, a, b in pairs):
        return _v(HOLDS, rule, nums, "TCAC settles first, or alone, to every tolerance it differs on")
    return _v(UNDECIDED, rule, nums, "identical settling times")


def verdict_c2(peak_cmd: dict, limit: float) -> dict:
    """C2, both controllers stay within the limit without being clipped.

    ``peak_cmd`` maps a controller to the peak |tau| it *commanded* (before the clip) [N]. The
    paper's claim is that the control law itself never asks for more than the limit; a clipped
    force is the model's actuator saturating. Rule: holds if every peak <= limit; fails otherwise.
    """
    rule = "every controller's peak commanded |tau| (before the clip) <= the limit"
    over = {k: v for k, v in peak_cmd.items() if not v <= limit}
    nums = {"peak_commanded": peak_cmd, "limit": limit}
    if over:
        return _v(FAILS, rule, nums, "commanded above the limit: " + ", ".join(f"{k} {v:.3g} N" for k, v in over.items()))
    return _v(HOLDS, rule, nums, "no controller asked for more than the limit")


def verdict_c3(phi_min_seen: dict, phi_max_seen: dict, phi_min, phi_max) -> dict:
    """C3, the estimates stay bounded. Rule: holds if every phi_hat sample of every run lies in
    [phi_min, phi_max] (the projection (21) guarantees it); fails otherwise."""
    rule = "every phi_hat sample within [phi_min, phi_max]"
    nums = {"min_seen": phi_min_seen, "max_seen": phi_max_seen, "phi_min": list(phi_min), "phi_max": list(phi_max)}
    bad = [
        k
        for k in phi_min_seen
        if any(lo < b for lo, b in zip(phi_min_seen[k], phi_min)) or any(hi > b for hi, b in zip(phi_max_seen[k], phi_max))
    ]
    if bad:
        return _v(FAILS, rule, nums, f"outside the bounds in {', '.join(bad)}")
    return _v(HOLDS, rule, nums, "the projection keeps every estimate inside its bounds")


def verdict_c4(peak_dev: dict, recovery: dict, completed: bool) -> dict:
    """C4, TCAC is more robust to the impulse.

    ``peak_dev`` maps a controller to the largest deviation of max|e| from the undisturbed run
    after the impulse starts; ``recovery`` to the time after the impulse ends until max|e| is back
    below 1e-3 for good (None if never). Rule: holds if TCAC is no worse on both and better on one;
    fails if TCAC is worse on both; undecided if mixed or a run did not complete.
    """
    rule = (
        "after the impulse: TCAC's peak deviation and recovery time to 1e-3 both <= AC's, one < -> holds; "
        "both > -> fails; mixed -> undecided"
    )
    nums = {"peak_deviation": peak_dev, "recovery_time_1e-3": recovery}
    if not completed:
        return _v(UNDECIDED, rule, nums, "a run did not complete")
    dev = (peak_dev["TCAC"], peak_dev["AC"])
    rec = (_t(recovery["TCAC"]), _t(recovery["AC"]))
    if dev[0] <= dev[1] and rec[0] <= rec[1] and (dev[0] < dev[1] or rec[0] < rec[1]):
        return _v(HOLDS, rule, nums, "TCAC deviates less and/or recovers sooner, and is worse on neither")
    if dev[0] > dev[1] and rec[0] > rec[1]:
        return _v(FAILS, rule, nums, "TCAC deviates more and recovers later")
    return _v(UNDECIDED, rule, nums, "mixed: better on one measure, worse on the other")


def verdict_c5(bound_min_margin: float, bound_at_q0: float, peak_measured: float, limit: float) -> dict:
    """C5, the force bound can be computed a priori by (39) and keeps the forces within the limit.

    ``bound_min_margin``: the smallest ratio bound(39)/|tau_cmd| over every row of the runs (>= 1
    means the bound was never beaten). Rule: holds if (39) is never below the commanded force AND
    the a-priori bound at q0 is within the limit (it certifies the limit before running); fails if
    the bound is ever beaten, or if it does not certify the limit. The ratio bound/peak says how
    conservative it is.
    """
    rule = "(39) >= |tau| at every row, and (39) at q0 <= the limit (certifies it a priori)"
    nums = {
        "min_ratio_bound_over_force": bound_min_margin,
        "bound39_at_q0": bound_at_q0,
        "peak_measured": peak_measured,
        "limit": limit,
        "conservatism": bound_at_q0 / peak_measured if peak_measured > 0 else math.inf,
    }
    if bound_min_margin < 1.0:
        return _v(FAILS, rule, nums, "the measured force exceeded the bound (39)")
    if bound_at_q0 > limit:
        return _v(
            FAILS, rule, nums, f"(39) is a valid bound but at q0 it is {bound_at_q0:.3g} N > limit: it does not certify the limit"
        )
    return _v(HOLDS, rule, nums, "(39) is valid and certifies the limit")


def loop_certificates(envelope: dict) -> tuple[bool, bool]:
    """Which loops an envelope (``Envelope.to_dict()`` of :func:`stewart.certify.envelope.certify_scenario`)
    is proven for.

    Returns
    -------
    (sampled, continuous) : (bool, bool)
        ``sampled``: certified for the sampled-data loop the simulator runs (the chain's sampled-data
        link was evaluated and every link holds); ``continuous``: every link but the sampled-data one
        holds, so the continuous-time loop (23) alone is certified. An envelope that does not say
        (no ``sampled`` or ``continuous_certified`` entry) is not counted as proven for that loop.
    """
    sampled = bool(envelope["certified"]) and envelope.get("sampled") is not None
    return sampled, bool(envelope.get("continuous_certified", False))


def failing_link(envelope: dict) -> str:
    """``name: text`` of the envelope's first link that does not hold (its verdict if it lists no links)."""
    link = next((lk for lk in envelope.get("links") or () if not lk["holds"]), None)
    if link is None:
        return str(envelope["verdict"]).removeprefix("not certified: ")
    return f"{link['name']}: {link['text']}"


def _why_not_sampled(envelope: dict) -> str:
    """Why the loop the runs use is not certified, in a few words with the numbers: the sampled-data
    link's proven level against the tube's, or the first failing link in full."""
    s = envelope.get("sampled")
    link = next((lk for lk in envelope.get("links") or () if not lk["holds"]), None)
    if s is not None and not s["holds"] and link is not None and link["name"] == SAMPLED_LINK:
        return (f"{link['name']} fails: V proven <= {s['level']:.4g} J against the tube's level {s['candidate']:.4g} J "
                f"({s['periods']} periods of {s['period'] * 1e3:g} ms)")
    return f"fails at {failing_link(envelope)}"


def verdict_c5_certified(envelopes: dict, checks: dict, limit: float) -> dict:
    """C5 judged on the certificate instead of (39): the certified envelope of each controller
    (:func:`stewart.certify.envelope.certify_scenario`) against every run it covers.

    Parameters
    ----------
    envelopes : dict
        controller -> ``Envelope.to_dict()`` (``certified``, ``continuous_certified``, ``sampled``,
        ``verdict``, ``force_bound`` [N], ``radius`` (6,) [m, rad], ``links``).
    checks : dict
        run label -> ``controller``, ``status``, ``peak_commanded`` [N] (max over legs and time of
        the force before the clip) and ``max_abs_error`` (6,) [m, rad] (max over time, per axis).
    limit : float
        The actuator limit [N].

    Rule: C5 asks for a bound proven before running for the loop that runs, the sampled-data loop
    (zero-order hold at the control period, over [0, duration]). Holds if every controller's
    envelope is certified for that loop (:func:`loop_certificates`) and no run goes outside it: peak
    commanded <= the certified bound and max |e_i| <= the certified radius on every axis. Fails if an
    envelope is not certified for that loop (its failing link is named, with its numbers), or if a
    run goes outside its certificate (named, with its numbers). Undecided if a run did not complete
    and none went outside. Where only the continuous-time loop (23) is certified, the runs are
    checked against that envelope too (by simulation: it is not the loop they run) and the reason
    says how they compare.
    """
    rule = (
        "each controller's envelope certified for the loop the runs use, the sampled-data loop (zero-order hold "
        "at the control period, over [0, duration]: a proven |tau_i| bound under the limit and a proven tube), and "
        "every run it covers (calm and impulse, analytic and MuJoCo plants) commands at most the certified bound and "
        "keeps max |e_i| <= the certified radius on every axis -> holds; an envelope not certified for that loop, or "
        "a run outside its certificate -> fails (the continuous-time loop (23)'s envelope, where it alone is "
        "proven, is checked against the same runs by simulation and reported beside)"
    )
    proven = {k: loop_certificates(e) for k, e in envelopes.items()}
    env_nums = {
        k: {"certified": proven[k][0], "continuous_certified": proven[k][1], "force_bound": e["force_bound"],
            "radius": e["radius"], "failing_link": None if proven[k][0] else failing_link(e)}
        for k, e in envelopes.items()
    }
    run_nums, outside, unfinished = {}, [], []
    for label, c in checks.items():
        e = envelopes[c["controller"]]
        entry = {"status": c["status"], "peak_commanded": c["peak_commanded"], "max_abs_error": c["max_abs_error"]}
        if any(proven[c["controller"]]):  # a bound and a radius to compare with, for one loop or the other
            bound, radius = e["force_bound"], e["radius"]
            entry["force_over_bound"] = c["peak_commanded"] / bound
            entry["error_over_radius"] = max(x / r for x, r in zip(c["max_abs_error"], radius))
            # NaN (a run that blew up) compares False: it counts as outside, as it should
            entry["inside"] = bool(c["peak_commanded"] <= bound and all(x <= r for x, r in zip(c["max_abs_error"], radius)))
            if not entry["inside"]:
                outside.append(
                    f"{label} (commanded {c['peak_commanded']:.4g} N against {bound:.4g} N, max |e_i| "
                    f"{entry['error_over_radius']:.3g} of the radius)"
                )
            elif c["status"] != "completed":
                unfinished.append(f"{label} ({c['status']})")
        run_nums[label] = entry
    nums = {"envelopes": env_nums, "runs": run_nums, "limit": limit}
    compared = [r for r in run_nums.values() if "inside" in r]
    worst = (f"at most {max(r['force_over_bound'] for r in compared):.0%} of the force bound and "
             f"{max(r['error_over_radius'] for r in compared):.0%} of the radius") if compared else ""
    not_sampled = [k for k, (s, _) in proven.items() if not s]
    if not_sampled:
        why = "not certified for the sampled-data loop the runs use: " + "; ".join(
            f"{k}: {_why_not_sampled(envelopes[k])}" for k in not_sampled)
        continuous = [k for k in not_sampled if proven[k][1]]
        if continuous:
            why += f". The continuous-time loop (23) alone is certified for {' and '.join(continuous)}"
            if outside:
                why += "; a run left that envelope: " + "; ".join(outside)
            elif unfinished:
                why += "; the runs stayed inside that envelope so far, but a run did not complete: " + ", ".join(unfinished)
            else:
                why += ("; every run stayed inside the envelope it has (sampled data against the continuous-time "
                        f"certificate: a check by simulation, not a proof: {worst})")
        return _v(FAILS, rule, nums, why)
    if outside:
        return _v(FAILS, rule, nums, "a run left its certificate: " + "; ".join(outside))
    if unfinished:
        return _v(UNDECIDED, rule, nums, "inside so far, but a run did not complete: " + ", ".join(unfinished))
    return _v(
        HOLDS,
        rule,
        nums,
        "every envelope certified for the sampled-data loop the runs use; every run stayed inside (the analytic "
        f"runs are that loop, its ODE integrated by RK4 substeps; MuJoCo is another plant, a check by simulation: {worst})",
    )


def verdict_c6(conditions: list[dict]) -> dict:
    """C6, Theorem 1's conditions hold for the gains used. Rule: holds if all three are satisfied;
    fails if any is violated; undecided otherwise. The conditions come decided rigorously
    (:func:`stewart.certify.conditions.theorem1_certified`): 'satisfied' proven with the rigorous
    constants, 'violated' shown by a sampled witness."""
    rule = (
        "Conditions 1-3 all satisfied (proven with the rigorous m_bar, m_low and xi_chi) -> holds; any violated "
        "(by a sampled witness, or by the gains alone) -> fails"
    )
    nums = {c["name"].split(":")[0]: {"status": c["status"], "lhs": c["lhs"], "rhs": c["rhs"]} for c in conditions}
    status = [c["status"] for c in conditions]
    if VIOLATED in status:
        return _v(FAILS, rule, nums, "violated: " + ", ".join(k for k, v in nums.items() if v["status"] == VIOLATED))
    if all(s == SATISFIED for s in status):
        return _v(HOLDS, rule, nums, "all three satisfied")
    return _v(UNDECIDED, rule, nums, "a condition is neither proven nor violated by a witness")
