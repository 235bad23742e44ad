"""What `stewart check` reports before anything is simulated: the path's singularities, the
a-priori force bounds against the limit, and Theorem 1's conditions, for each controller.

Theorem 1 is decided rigorously (:func:`stewart.certify.conditions.theorem1_certified`): "satisfied"
only when proven with the rigorous constants, "violated" only with a witness, "undecided"
otherwise. The theorem is about the continuous-time closed loop (23); the report's ``theorem1_scope``
says so, names the sampled loop at the scenario's control period as not covered, and lists each way
the scenario's loop is not the theorem's (:func:`stewart.certify.envelope.loop_assumptions`).
For each failing bound or violated condition, :mod:`stewart.analysis.advice` says which
gain to change and to what (each suggestion re-checked before it is given)."""

from __future__ import annotations

import json

import numpy as np

from ..analysis import default_region, force_bound, force_bound_along, force_bound_over_box
from ..analysis.advice import advise_controller
from ..certify.conditions import theorem1_certified
from ..certify.envelope import loop_assumptions, sampled_loop_note
from ..control import lookup
from ..errors import ValidationError
from ..kinematics import scan_path
from ..simulation import Scenario, build_controller

__all__ = ["check_scenario", "failed_checks", "report_json", "singular_pose_in_box", "theorem1_scope"]


#: Leaf budgets of the proven m_bar, m_low and xi_chi (about 30 ms a leaf, spent only on a
#: condition the sampled witness has not already violated).
MASS_LEAVES, CHI_LEAVES = 60, 60
#: Samples of the sampled xi_chi (each costs an eigen-decomposition of S(q) and dM/dq).
CHI_SAMPLES = 400


def check_scenario(sc: Scenario, samples: int = 2000, seed: int = 0, mass_leaves: int = MASS_LEAVES,
                   chi_leaves: int = CHI_LEAVES, chi_samples: int = CHI_SAMPLES) -> dict:
    """Pre-flight checks of a scenario.

    Parameters
    ----------
    sc : Scenario
    samples, seed : int
        Sample count of the sampled m_bar and box bounds, and the seed of every sample.
    mass_leaves, chi_leaves : int
        Leaf budgets of the proven m_bar, m_low and xi_chi (only their tightness depends on them).
    chi_samples : int
        Samples of the sampled xi_chi.

    Returns
    -------
    dict
        ``path``: the straight-line scan from q0 to q_d (worst cond_2(J), where, crossings);
        ``controllers``: for each bounded-family controller, the bounds at q0, along the path and
        over the region box, whether they exceed the limit, and Theorem 1's three conditions
        decided rigorously (the layout of ``theorem1_conditions``, proven and sampled numbers
        side by side);
        ``theorem1_scope``: ``covers`` (the loop Theorem 1 is about), ``not_covered`` (the sampled
        loop at the control period, then each way this scenario's loop differs, one sentence each);
        ``advice``: a list, for each controller's failing bound (at q0 or along the path) and violated
        condition, of suggested gain changes (:meth:`stewart.analysis.advice.Advice.as_dict`: the
        controller, the item fixed, the gain, its current and suggested value, the exact boundary
        value, the scenario keys to change and a one-line text); empty when nothing fails.
    """
    sc.require_set_point("stewart check")
    if isinstance(chi_samples, bool) or not isinstance(chi_samples, (int, np.integer)) or chi_samples < 1:
        raise ValidationError("chi_samples", chi_samples, "an integer >= 1", "check_scenario")
    scan = scan_path(sc.model, sc.q0, sc.qd)
    out = {
        "scenario": sc.name,
        "force_limit": sc.force_limit,
        "path": {
            "crosses_singularity": scan.crosses_singularity,
            "crossings_s": list(scan.crossings),
            "crossings_q": [(sc.q0 + s * (sc.qd - sc.q0)).tolist() for s in scan.crossings],
            "worst_cond": scan.worst_cond,
            "worst_s": scan.worst_s,
            "worst_q": scan.worst_q.tolist(),
        },
        "controllers": {},
        "theorem1_scope": theorem1_scope(sc),
        "advice": [],
    }
    lower, upper = default_region(sc.q0, sc.qd)
    # the box the sampled bounds search: a singular pose in it makes them unbounded, whatever the samples say
    out["region"] = {"lower": lower.tolist(), "upper": upper.tolist(),
                     "singular_q": singular_pose_in_box(sc.model, lower, upper, samples, seed)}
    path_q = sc.q0 + np.linspace(0, 1, 201)[:, None] * (sc.qd - sc.q0)
    mass_cache: dict = {}  # the proven m_bar, m_low depend on the region, not on the gains: once per scenario
    for spec in sc.controllers:
        ctrl = build_controller(spec)
        entry = {"type": spec.type}
        if lookup(spec.type).bounded:  # the bound (39) exists for the family (17)
            g = ctrl.bound_gains(sc.model)  # the terminal PD's gravity term is the model's G, not phi_max
            at_q0 = force_bound(sc.model, sc.q0, g)
            along = force_bound_along(sc.model, path_q, g)
            box = force_bound_over_box(sc.model, 0.5 * (lower + upper), 0.5 * (upper - lower), g,
                                       samples=samples, seed=seed)
            entry["bounds"] = {
                "at_q0_bound39": float(at_q0.bound39),
                "at_q0_rowwise_max": float(np.max(at_q0.rowwise)),
                "path_bound39_max": float(np.max(along.bound39)),
                "path_rowwise_max": float(np.max(along.rowwise)),
                "box": box,
            }
            entry["bounds"]["exceeds_limit"] = {
                k: bool(v > sc.force_limit) for k, v in entry["bounds"].items() if isinstance(v, float)
            }
            # the force the law commands at t = 0 (q' = 0, phi_hat = phi0): a fact, not a bound
            ctrl.reset(sc.model, sc.q0, sc.qd, sc.control_period)
            tau0 = ctrl.step(0.0, sc.q0, np.zeros(6))
            entry["tau_at_t0_max"] = float(np.max(np.abs(tau0)))
            if ctrl.adaptive:
                entry["theorem1"] = theorem1_certified(sc.model, g, sc.q0, sc.qd, qdot0=sc.qdot0, phi_true=sc.plant.phi,
                                                       samples=samples, chi_samples=chi_samples, seed=seed,
                                                       mass_leaves=mass_leaves,
                                                       chi_leaves=chi_leaves, mass_cache=mass_cache)
            advice = advise_controller(sc.model, spec.name, spec.type, g, sc.q0, path_q, sc.force_limit,
                                       entry["bounds"], entry.get("theorem1"))
            out["advice"] += [a.as_dict() for a in advice]
        out["controllers"][spec.name] = entry
    return out


def theorem1_scope(sc: Scenario) -> dict:
    """What a "satisfied" of Theorem 1 is about for ``sc``: the loop it covers, and what it does not cover.

    The theorem is read with q'(0) = ``sc.qdot0`` (its V_M(0) carries the initial velocity), so a
    start in motion is covered; every other difference from the certified envelope's loop
    (:data:`stewart.certify.envelope.COVERED_LOOP`) is listed, as is the sampled loop itself.
    """
    uncovered = [u.reason for u in loop_assumptions(sc) if u.field != "task.qdot0"]
    return {"covers": "the continuous-time closed loop (23) with exact q and q', an ideal actuator and the analytic "
                      "plant, from q0 and q'(0) = task.qdot0",
            "control_period": sc.control_period,
            "not_covered": [sampled_loop_note(sc.control_period), *uncovered]}


def singular_pose_in_box(platform, lower, upper, samples: int = 2000, seed: int = 0) -> list[float] | None:
    """A pose of the box ``[lower, upper]`` where det J = 0, if the seeded samples show one.

    The box is convex: when det J takes both signs at two of its samples (its 64 corners plus
    ``samples`` seeded uniform draws), it vanishes on the segment between them, which lies in the
    box; that segment is bisected (60 halvings) to locate the pose. No sign change: None (the box
    may still touch the singular locus without crossing it, or between samples).

    Returns
    -------
    list of 6 floats [m, rad], or None
    """
    from .. import fast
    from ..analysis.bounds import box_corners
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    rng = np.random.default_rng(seed)
    Q = np.vstack([box_corners(lower, upper), rng.uniform(lower, upper, (int(samples), 6))])
    det = np.linalg.det(np.asarray(fast.jacobian(platform, Q)))
    pos, neg = np.flatnonzero(det > 0), np.flatnonzero(det < 0)
    if det.size and np.any(det == 0):
        return Q[int(np.flatnonzero(det == 0)[0])].tolist()
    if not (pos.size and neg.size):
        return None
    a, b = Q[pos[0]], Q[neg[np.argmin(np.linalg.norm(Q[neg] - Q[pos[0]], axis=1))]]  # det(a) > 0 > det(b)
    for _ in range(60):
        mid = 0.5 * (a + b)
        d = np.linalg.det(np.asarray(fast.jacobian(platform, mid[None]))[0])
        if d == 0:
            return mid.tolist()
        a, b = (mid, b) if d > 0 else (a, mid)
    return (0.5 * (a + b)).tolist()


def failed_checks(report: dict) -> list[str]:
    """What fails in a :func:`check_scenario` report, one short line each (empty: nothing fails).

    A failure is: the straight path crossing a singularity; a controller's commanded force at
    t = 0, or its bound (39) or row-wise bound at q0 or along the path, above the limit; a
    Theorem 1 condition "violated" (shown by a witness). The sampled box maxima (lower estimates)
    and "undecided" conditions are reported by ``check`` but do not fail it.
    """
    failed = []
    if report["path"]["crosses_singularity"]:
        failed.append("the path q0 -> q_d crosses a singularity")
    limit = report["force_limit"]
    for name, c in report["controllers"].items():
        if c.get("tau_at_t0_max", 0.0) > limit:
            failed.append(f"{name}: commanded force at t = 0 above the limit")
        for key, above in c.get("bounds", {}).get("exceeds_limit", {}).items():
            if above:
                failed.append(f"{name}: {key} above the limit")
        failed += [f"{name}: Theorem 1 {cond['name']} violated" for cond in c.get("theorem1", [])
                   if cond["status"] == "violated"]
    return failed


def report_json(report: dict) -> str:
    """``check_scenario``'s report as strict JSON text: a number that is not finite (a bound at a
    singular pose) becomes ``null``, arrays become lists."""
    from ..io.output import json_ready
    return json.dumps(json_ready(report), indent=2, allow_nan=False)
