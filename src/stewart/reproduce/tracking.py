"""The tracking section of the reproduction: the MathWorks demo's motion, followed.

Two scenarios of the scenario folder, each optional (:data:`stewart.reproduce.runs.TRACKING`):

* `demo`: the demo's motion centred on home with a smooth start, under the force limit, for every
  controller of its file (the demo's PID, TCAC and AC, with and without the reference feedforward);
* `demo-literal`: the demo as its files define it: its platform at rest at home while its reference
  starts 1 m above, its PID, no force limit. The reference jumps away at t = 0, and the section says
  what that costs (the force at t = 0) and how the tracking is once it has died out.

Every number is computed from the run tables (as read back from the CSVs) and the scenarios: the
errors by :func:`stewart.analysis.run_metrics` over ``t >= transient`` (the scenario's
``[task] transient``), each axis in its own unit, m or rad.
"""

from __future__ import annotations

import numpy as np

from ..analysis import run_metrics, settling_time
from ..analysis.metrics import AXIS_UNITS
from ..platform.bodies import MAX_MAGNITUDE
from ..simulation import AXES, Scenario
from ..trajectory.demo import DEMO_HEIGHT
from . import figures as F
from .runs import TRACKING, Variant

__all__ = ["DEMO", "DEMO_LITERAL", "no_limit", "tracking_run", "kick", "feedforward_pairs", "tracking_numbers",
           "tracking_figure_jobs", "literal_sentences", "tracking_section"]

DEMO, DEMO_LITERAL = TRACKING


def no_limit(force_limit: float) -> bool:
    """True for the largest limit a scenario takes (1e12 N), which a file gives to mean none."""
    return force_limit >= MAX_MAGNITUDE
_UNITS = dict(zip(AXES, AXIS_UNITS))


def _columns(table, prefix: str, names) -> np.ndarray:
    return np.column_stack([np.asarray(table[f"{prefix}{n}"], dtype=float) for n in names])


def _nanmax(x: np.ndarray) -> float | None:
    """Largest finite value, None if there is none (a run that stopped on its first row)."""
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else None


def _worst(values: dict, axes) -> tuple[str, float | None]:
    """(axis, value) of the largest value among ``axes``; the value None if any is None."""
    if any(values[a] is None for a in axes):
        return axes[0], None
    a = max(axes, key=lambda k: values[k])
    return a, values[a]


def tracking_run(table, scenario: Scenario, status: str) -> dict:
    """The tracking numbers of one run.

    Returns
    -------
    dict
        ``status``; ``t_end`` [s]; ``transient`` [s] and ``window_start`` [s] (first sample of the
        window, None if empty); ``rms[axis]`` and ``max_abs[axis]`` after the transient [m or rad]
        with ``unit[axis]``; per unit group the worst axis's, ``rms_translation_m``,
        ``max_abs_translation_m``, ``rms_rotation_rad``, ``max_abs_rotation_rad``;
        ``peak_applied`` [N] (``|tau|``, after the clip), ``peak_applied_after_transient`` [N],
        ``peak_commanded`` and ``commanded_at_t0`` [N] (before the clip); ``force_limit`` [N];
        ``time_at_limit`` [s] (any leg).
    """
    m = run_metrics(table, scenario.force_limit, axis_tolerance=None, transient=scenario.transient)
    tr = m["tracking"]
    t = np.asarray(table["t"], dtype=float)
    tau = np.abs(_columns(table, "tau_", range(1, 7)))
    cmd = np.abs(_columns(table, "tau_cmd_", range(1, 7)))
    after = (t - t[0]) >= scenario.transient
    return {
        "status": status,
        "t_end": float(t[-1]),
        "transient": tr["transient"],
        "window_start": tr["window_start"],
        "rms": {a: tr["axes"][a]["rms"] for a in AXES},
        "max_abs": {a: tr["axes"][a]["max_abs"] for a in AXES},
        "unit": dict(_UNITS),
        **{k: tr[k] for k in ("rms_translation_m", "max_abs_translation_m", "rms_rotation_rad", "max_abs_rotation_rad")},
        "peak_applied": m["peak_abs_tau"]["overall"],
        "peak_applied_after_transient": _nanmax(tau[after]),
        "peak_commanded": _nanmax(cmd),
        "commanded_at_t0": _nanmax(cmd[0]),
        "force_limit": float(scenario.force_limit),
        "time_at_limit": m["time_at_limit"]["any"],
    }


def kick(table, compare_limit: float, transient: float) -> dict:
    """What a start off the reference costs: the error and the force at t = 0, and when the force
    falls below ``compare_limit`` [N] for good.

    Returns
    -------
    dict
        ``initial_error[axis]`` (e(0) = q(0) - q_d(0)) [m or rad]; ``initial_error_translation_m``
        and ``initial_error_rotation_rad`` (largest |e(0)| of each group) with their axes;
        ``qd0`` (q_d(0), if the table has it) [m, rad]; ``commanded_at_t0`` [N] and its ``leg``
        (1-6), ``applied_at_t0`` [N] (after the clip); ``compare_limit`` [N] and
        ``times_compare_limit`` (the ratio); ``below_compare_from`` [s] (from ``t[0]``; the first
        time after which max_i |tau_i| < compare_limit to the end, 0 if from the start, None if not
        by the end); ``overshoot``: on the translation axis of the
        largest |e(0)|, the largest error of the opposite sign [m], its time [s] and how often the
        error changes sign before ``transient`` [s] (None if it never changes sign).
    """
    t = np.asarray(table["t"], dtype=float)
    e0 = {a: float(table[f"e_{a}"][0]) for a in AXES}
    cmd0 = np.abs(_columns(table, "tau_cmd_", range(1, 7))[0])
    tau = np.abs(_columns(table, "tau_", range(1, 7)))
    # NaN (no force on a run's last row when it stopped) counts as not below the level
    top = np.where(np.all(np.isfinite(tau), axis=1), tau.max(axis=1, initial=0.0), np.inf)
    abs0 = {a: abs(v) for a, v in e0.items()}
    (ta, tv), (ra, rv) = _worst(abs0, AXES[:3]), _worst(abs0, AXES[3:])
    out = {"initial_error": e0, "initial_error_translation_m": tv, "initial_error_translation_axis": ta,
           "initial_error_rotation_rad": rv, "initial_error_rotation_axis": ra,
           "commanded_at_t0": float(cmd0.max()), "leg": int(np.argmax(cmd0)) + 1,
           "applied_at_t0": float(np.max(tau[0])),
           "compare_limit": float(compare_limit), "times_compare_limit": float(cmd0.max() / compare_limit),
           "below_compare_from": settling_time(t, top, float(compare_limit))}
    if all(f"qd_{a}" in table for a in AXES):
        out["qd0"] = [float(table[f"qd_{a}"][0]) for a in AXES]
    e = np.asarray(table[f"e_{ta}"], dtype=float)
    beyond = np.where(np.isfinite(e), -np.sign(e0[ta]) * e, -np.inf)  # > 0: past the reference
    k = int(np.argmax(beyond))
    early = np.sign(e[((t - t[0]) < transient) & np.isfinite(e)])
    early = early[early != 0]
    out["overshoot"] = {"axis": ta, "value": float(e[k]), "t": float(t[k] - t[0]), "transient": float(transient),
                        "sign_changes": int(np.count_nonzero(np.diff(early)))} if e0[ta] and beyond[k] > 0 else None
    return out


def feedforward_pairs(scenario: Scenario) -> list[tuple[str, str]]:
    """(without, with) the reference feedforward: controllers of the same type whose gains are the
    same but for ``feedforward`` (absent is "none"), in the scenario's order."""
    def gains(spec):
        return {k: v for k, v in spec.params.items() if k != "feedforward"}
    plain = [c for c in scenario.controllers if c.params.get("feedforward", "none") == "none"]
    pairs = []
    for ff in (c for c in scenario.controllers if c.params.get("feedforward") == "reference"):
        match = next((c for c in plain if c.type == ff.type and gains(c) == gains(ff)), None)
        if match is not None:
            pairs.append((match.name, ff.name))
    return pairs


def _scenario_numbers(v: Variant, tables: dict, statuses: dict) -> dict:
    sc = v.scenario
    return {"file": f"{v.key}.toml", "reference": sc.reference_description, "duration": sc.duration,
            "control_period": sc.control_period, "integrator": sc.integrator, "rtol": sc.rtol if sc.integrator == "dop853"
            else None, "force_limit": sc.force_limit, "transient": sc.transient, "q0": sc.q0.tolist(),
            "qd0": sc.qd.tolist(), "starts_on_reference": bool(np.array_equal(sc.q0, sc.qd)),
            "controllers": {c.name: c.type for c in sc.controllers},
            "options": {c.name: {k: c.params[k] for k in ("feedforward", "rate") if k in c.params} for c in sc.controllers},
            "feedforward_pairs": [list(p) for p in feedforward_pairs(sc)],
            "runs": {name: tracking_run(tables[v.key][name], sc, statuses[v.key][name]) for name in tables[v.key]}}


def _compare_of(plan: list[Variant], compare_limit: float) -> str:
    """Whose limit ``compare_limit`` is, as the text names it: `paper`'s, and `demo`'s if the same."""
    demo = {v.key: v.scenario for v in plan}.get(DEMO)
    return "`paper`" + (f" and `{DEMO}`" if demo is not None and demo.force_limit == compare_limit else "")


def tracking_numbers(plan: list[Variant], tables: dict, statuses: dict, compare_limit: float) -> dict:
    """The section's numbers, from the runs of the :data:`TRACKING` variants in ``plan``.

    ``compare_limit`` [N]: the limit the literal demo's force at t = 0 is compared with (the demo
    itself has none): the report passes `paper`'s.

    Returns
    -------
    dict
        ``present`` (False, with ``why``, if the plan has neither scenario); ``scenarios``: key ->
        :func:`_scenario_numbers` (file, reference, timing, controllers, ``runs``: controller ->
        :func:`tracking_run`); ``kick``: controller -> :func:`kick` of `demo-literal` (if present);
        ``compare``: ``limit`` [N] and ``of`` (whose limit it is, as the text names it);
        ``absent``: the scenario files the folder does not have.
    """
    found = {v.key: v for v in plan if v.key in TRACKING}
    absent = [f"{k}.toml" for k in TRACKING if k not in found]
    if not found:
        return {"present": False, "why": f"the scenario folder has no {' and no '.join(absent)}", "absent": absent}
    out = {"present": True, "absent": absent,
           "compare": {"limit": float(compare_limit), "of": _compare_of(plan, compare_limit)},
           "scenarios": {k: _scenario_numbers(v, tables, statuses) for k, v in found.items()}}
    if DEMO_LITERAL in found:
        transient = found[DEMO_LITERAL].scenario.transient
        out["kick"] = {name: kick(t, compare_limit, transient) for name, t in tables[DEMO_LITERAL].items()}
    return out


def tracking_figure_jobs(plan: list[Variant], tables: dict, fig_dir, compare_limit: float) -> dict:
    """The section's figures as jobs of the report's figure pool: ``key -> (function, *args)``;
    ``compare_limit`` [N] (`paper`'s) is drawn in the literal demo's force panel."""
    found = {v.key: v.scenario for v in plan if v.key in TRACKING}
    jobs = {}
    if DEMO in found:
        sc = found[DEMO]
        jobs["tracking_errors"] = (F.fig_tracking_errors, tables[DEMO], sc.transient, fig_dir / "fig_tracking_errors",
                                   f"`{DEMO}`: tracking errors (shaded: the {sc.transient:g} s transient)")
        jobs["tracking_forces"] = (F.fig_tracking_forces, tables[DEMO], sc.force_limit, fig_dir / "fig_tracking_forces",
                                   f"`{DEMO}`: leg forces against the {sc.force_limit:.0e} N limit (linear axis)")
    if DEMO_LITERAL in found:
        sc = found[DEMO_LITERAL]
        jobs["tracking_kick"] = (F.fig_kick, tables[DEMO_LITERAL], compare_limit,
                                 f"the limit of {_compare_of(plan, compare_limit)}", sc.transient,
                                 fig_dir / "fig_tracking_literal",
                                 f"`{DEMO_LITERAL}`: the jump at t = 0 and what follows"
                                 + (" (no force limit)" if no_limit(sc.force_limit) else ""))
    return jobs


# -- the report's blocks ---------------------------------------------------------------------------

def _vec(x) -> str:
    """A pose as ``[a, b, ...]`` with 6 significant digits, -0 shown as 0."""
    return "[" + ", ".join(f"{v + 0.0:.6g}" for v in x) + "]"


def _g(x, fmt: str = ".3g", unit: str = "") -> str:
    if x is None:
        return "none"
    return f"{x:{fmt}}{unit}"


def _status(r: dict) -> str:
    return r["status"] + ("" if r["status"] == "completed" else f" at {r['t_end']:.3f} s")


def _reference_text(ref: dict) -> str:
    if ref.get("type") == "demo":
        if ref.get("centred"):
            return f"the MathWorks demo's motion centred on home, with a {ref['ramp']:g} s smooth start"
        return (f"the MathWorks demo's motion as the demo defines it (its centre {DEMO_HEIGHT - ref['home_height']:g} m "
                "above home, no smooth start)")
    return f"reference {ref}"


def _controllers_text(s: dict) -> str:
    parts = []
    for name, kind in s["controllers"].items():
        opts = ", ".join(f"{k} = {v}" for k, v in s["options"][name].items())
        parts.append(f"{name} ({kind}{', ' + opts if opts else ''})")
    return ", ".join(parts)


def _limit_text(limit: float) -> str:
    return f"no force limit ({limit:.0e} N in the file)" if no_limit(limit) else f"the {limit:.0e} N limit"


def _intro(key: str, s: dict) -> str:
    integ = s["integrator"].upper() + (f" (rtol {s['rtol']:g})" if s["rtol"] is not None else "")
    start = ("it starts on the reference, q(0) = q_d(0)" if s["starts_on_reference"]
             else f"it starts at q(0) = {_vec(s['q0'])}, off the reference (q_d(0) = {_vec(s['qd0'])})")
    return (f"`{key}` ({s['file']}): {_reference_text(s['reference'])}; {start}; {s['duration']:g} s sampled at "
            f"{s['control_period'] * 1e3:g} ms, the plant integrated by {integ}; "
            f"{_limit_text(s['force_limit'])}. "
            f"Controllers: {_controllers_text(s)}.")


def _table_rows(n: dict) -> list[list[str]]:
    rows = []
    for key, s in n["scenarios"].items():
        for name, r in s["runs"].items():
            cells = [f"`{key}`", name, _status(r)]
            cells += [f"{_g(r['rms'][a])} / {_g(r['max_abs'][a])}" for a in AXES]
            cells += [_g(r["peak_applied"], ".4g"), _g(r["force_limit"], ".0e"), _g(r["peak_applied"] / r["force_limit"], ".3g"),
                      _g(r["time_at_limit"], ".3f")]
            rows.append(cells)
    return rows


TABLE_HEADER = ["run", "controller", "status", *(f"{a} [{u}] RMS / max" for a, u in _UNITS.items()),
                "peak abs(tau) [N]", "limit [N]", "peak / limit", "time at limit [s]"]


def _demo_findings(s: dict) -> list[str]:
    runs = s["runs"]
    items = []
    bad = {k: r for k, r in runs.items() if r["status"] != "completed"}
    items.append(f"Status: all {len(runs)} runs completed." if not bad else
                 "Status: " + ", ".join(f"{k} {_status(r)}" for k, r in bad.items()) + "; the others completed.")
    top = max(runs, key=lambda k: -1.0 if runs[k]["peak_applied"] is None or not np.isfinite(runs[k]["peak_applied"])
              else runs[k]["peak_applied"])
    r = runs[top]
    at_limit = [k for k, x in runs.items() if x["time_at_limit"] > 0]
    items.append(f"Forces: the largest peak |tau| is {_g(r['peak_applied'], '.4g')} N ({top}), "
                 f"{100 * r['peak_applied'] / r['force_limit']:.3g} % of the {r['force_limit']:.0e} N limit; "
                 + ("no run reached the limit." if not at_limit else
                    "at the limit: " + ", ".join(f"{k} for {runs[k]['time_at_limit']:.3f} s" for k in at_limit) + "."))
    for key, unit in (("rms_translation_m", "m"), ("rms_rotation_rad", "rad")):
        ok = {k: x[key] for k, x in runs.items() if x[key] is not None and np.isfinite(x[key])}
        if ok:
            best = min(ok, key=ok.get)
            order = ", ".join(f"{k} {_g(v)}" for k, v in sorted(ok.items(), key=lambda kv: kv[1]))
            group = "translation" if unit == "m" else "rotation"
            items.append(f"Worst-axis RMS error after t = {s['transient']:g} s, {group} [{unit}], lowest first: {order} "
                         f"(lowest: {best}).")
    for plain, ff in s["feedforward_pairs"]:
        a, b = runs[plain], runs[ff]
        items.append(f"Feedforward, {plain} to {ff}: worst-axis RMS {_g(a['rms_translation_m'])} to "
                     f"{_g(b['rms_translation_m'])} m and {_g(a['rms_rotation_rad'])} to {_g(b['rms_rotation_rad'])} rad; "
                     f"max |e| {_g(a['max_abs_translation_m'])} to {_g(b['max_abs_translation_m'])} m and "
                     f"{_g(a['max_abs_rotation_rad'])} to {_g(b['max_abs_rotation_rad'])} rad.")
    return items


def _initial_error_text(k: dict) -> str:
    parts = []
    for group, unit in (("translation", "m"), ("rotation", "rad")):
        v = k[f"initial_error_{group}_{unit}"]
        parts.append(f"{_g(v)} {unit}" + (f" ({k[f'initial_error_{group}_axis']})" if v else ""))
    return " and ".join(parts)


def literal_sentences(s: dict, kicks: dict, compare_of: str) -> list[str]:
    """Plain words on each run of `demo-literal`: status, the jump at t = 0, the tracking after it."""
    items = []
    for name, r in s["runs"].items():
        k = kicks[name]
        qd0 = f"q_d(0) = {_vec(k['qd0'])} [m, rad]" if "qd0" in k else "its reference starts elsewhere"
        below = k["below_compare_from"]
        when = ("from the start" if below == 0 else f"from t = {below:.3f} s on" if below is not None
                else "not even at the end of the run")
        applied = (f"clipped to {_g(k['applied_at_t0'], '.4g')} N" if k["applied_at_t0"] != k["commanded_at_t0"]
                   else "applied in full" + (" (this run has no limit)" if no_limit(r["force_limit"]) else ""))
        o = k["overshoot"]
        over = (f" It overshoots: e_{o['axis']} reaches {o['value']:+.3g} m at t = {o['t']:.3f} s, and changes sign "
                f"{o['sign_changes']} times before t = {o['transient']:g} s." if o is not None else "")
        items.append(
            f"{name}: **{_status(r)}**. The platform starts at rest at q(0) = {_vec(s['q0'])} while {qd0}: an "
            f"initial error of {_initial_error_text(k)}. At t = 0 it commands {_g(k['commanded_at_t0'], '.4g')} N on "
            f"leg {k['leg']}, {k['times_compare_limit']:.3g} times the {k['compare_limit']:.0e} N limit of "
            f"{compare_of}, {applied}. The largest leg force stays below {k['compare_limit']:.0e} N {when}.{over}")
        items.append(
            f"{name} after the {s['transient']:g} s transient: worst-axis RMS error {_g(r['rms_translation_m'])} m and "
            f"{_g(r['rms_rotation_rad'])} rad, max |e| {_g(r['max_abs_translation_m'])} m and "
            f"{_g(r['max_abs_rotation_rad'])} rad; the largest leg force after it is "
            f"{_g(r['peak_applied_after_transient'], '.4g')} N.")
    return items


def tracking_section(n: dict, figures: dict) -> list[tuple]:
    """The report's blocks of the section, from :func:`tracking_numbers` and the figures' files."""
    head = [("h2", "Tracking: the MathWorks demo's motion")]
    if not n["present"]:
        return head + [("p", f"Absent: {n['why']}. Put a demo.toml (the demo's motion, `[task.reference] type = "
                             "\"demo\"`) and a demo-literal.toml beside paper.toml to get it.")]
    sc = n["scenarios"]
    intro = ("Not a claim of the paper: the same kind of controllers following a moving reference instead of "
             "regulating to a pose. Errors e = q - q_d(t) per axis, each in its own unit (m for X, Y, Z; rad for beta, "
             "gamma, delta), RMS (time average) and max |e| over t >= the scenario's transient. Forces are the applied "
             "ones (after the clip).")
    b = head + [("p", intro), ("ul", [_intro(k, s) for k, s in sc.items()])]
    if n["absent"]:
        b.append(("p", f"Not in the scenario folder: {', '.join(n['absent'])} (that part of the section is left out)."))
    b.append(("table", TABLE_HEADER, _table_rows(n)))
    if DEMO in sc:
        b += [("h3", f"`{DEMO}`"), ("ul", _demo_findings(sc[DEMO]))]
        b.append(("img", figures["tracking_errors"][0],
                  f"`{DEMO}`: the six errors (translation in m above, rotation in rad below) and each group's largest "
                  f"|e| on a log scale; shaded: the {sc[DEMO]['transient']:g} s transient, which the numbers leave out. "
                  "AC solid, TCAC dashed, their feedforward variants dash-dotted in the same colour, the "
                  "others dotted."))
        b.append(("img", figures["tracking_forces"][0],
                  f"`{DEMO}`: the applied leg forces, linear axes: each leg on its own scale, and the largest "
                  f"|tau_i| of each controller against the {sc[DEMO]['force_limit']:.0e} N limit (black line)."))
    if DEMO_LITERAL in sc:
        b += [("h3", f"`{DEMO_LITERAL}`: the demo as its files define it"),
              ("ul", literal_sentences(sc[DEMO_LITERAL], n["kick"], n["compare"]["of"])),
              ("img", figures["tracking_kick"][0],
               f"`{DEMO_LITERAL}`: the largest |e| of each unit group and the largest leg force, log scales; the black "
               f"line is the limit of {n['compare']['of']}, for comparison"
               + (" (this run has none)." if no_limit(sc[DEMO_LITERAL]["force_limit"]) else "."))]
    return b
