"""`stewart check`'s advice (stewart.analysis.advice): every advised change, written into a copy of
the scenario, makes its item pass when the check is run again; the closed forms agree with a
bisection on the gain; a passing scenario gets no advice; what cannot be reached is said so."""

from __future__ import annotations

import copy
import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from conftest import CachedCliRunner

from stewart.analysis.advice import (
    BOUND_ITEMS,
    BOUND_MARGIN,
    CONDITION_MARGIN,
    bound_advice,
    condition1_advice,
    condition2_advice,
    condition3_advice,
    fmt,
)
from stewart.analysis.bounds import force_bound, force_bound_along
from stewart.analysis.theorem import V_M
from stewart.cli import app
from stewart.errors import ValidationError
from stewart.report.checks import check_scenario, report_json
from stewart.simulation import build_controller, load_scenario

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"
#: Small sample counts and leaf budgets: the advice and its re-check use the same ones, so the
#: sampled constants (seeded) are the same on both sides.
FAST = {"samples": 100, "chi_samples": 50, "mass_leaves": 4, "chi_leaves": 1}


def paper_data() -> dict:
    return tomllib.loads(PAPER.read_text())


def scenario_with(tmp_path: Path, controller: str, changes: dict, name: str = "edited") -> Path:
    """A copy of paper.toml holding only ``controller``, with ``changes`` written into its table."""
    data = copy.deepcopy(paper_data())
    data["controller"] = [c for c in data["controller"] if c["name"] == controller]
    data["controller"][0].update(changes)
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def item_passes(report: dict, controller: str, fixes: str) -> bool:
    """The check item is now inside its limit: a bound within the force limit; a condition no longer
    violated, with its sampled side passing by the sampled verdict's margin (Condition 2: satisfied)."""
    c = report["controllers"][controller]
    if fixes in BOUND_ITEMS:
        return (not c["bounds"]["exceeds_limit"][fixes]) and c["bounds"][fixes] <= report["force_limit"]
    k = int(fixes[-1]) - 1
    cond = c["theorem1"][k]
    if cond["status"] == "violated":
        return False
    n = cond["numbers"]
    if k == 0:
        return n["lhs_sampled"] * (1 + CONDITION_MARGIN) <= cond["rhs"]
    if k == 1:
        return cond["status"] == "satisfied"
    return n["lhs_sampled"] >= (1 + CONDITION_MARGIN) * n["rhs_sampled"]


def _equal(a, b) -> bool:
    """Bit-for-bit equality of results made of dicts, tuples, lists, arrays and numbers."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return isinstance(b, (tuple, list)) and len(a) == len(b) and all(map(_equal, a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def _shared(real, key_of):
    """``real`` computed once per ``key_of(*args)`` and handed back after that; the first reuse is
    compared with a fresh evaluation, so the sharing is checked rather than assumed."""
    memo: dict = {}
    reused: list = []

    def once(*args, **kwargs):
        key = key_of(*args, **kwargs)
        if key not in memo:
            memo[key] = real(*args, **kwargs)
        elif not reused:
            assert _equal(real(*args, **kwargs), memo[key]), real.__name__
            reused.append(key)
        return memo[key]
    return once


def _bytes(*arrays) -> tuple:
    return tuple(np.asarray(x, dtype=float).tobytes() for x in arrays)


@pytest.fixture(scope="module")
def shared_sampled_constants():
    """What the check samples and scans computed once per input for the whole module, the rest of
    the check left as it is: the re-checks of the advised changes ask for the same inputs again.

    The path scan from q0 to q_d and the sampled m_bar, m_low over the region read no gain at all;
    S(q) of (29)-(30) (``chi_matrix``) reads only KP1, and the box bounds (39) only LP1, LP2, LD and
    phi_max; every estimate is seeded. So each re-check scans and samples M as the first check did,
    a change that leaves KP1 alone has the first check's xi_chi, and a change of epsilon, KP1 or KD
    has its box bounds (recomputing these took most of each re-check's time).
    """
    import stewart.analysis.theorem as theorem
    import stewart.report.checks as checks
    from stewart import fast

    def model(platform) -> bytes:
        return fast.packed(platform).tobytes()

    def scan_key(platform, q0, qd):
        return (model(platform), *_bytes(q0, qd))

    def mass_key(platform, lower, upper, samples=2000, seed=0):
        return (model(platform), *_bytes(lower, upper), samples, seed)

    def xi_key(platform, gains, qd, lower, upper, samples=400, seed=0):
        return (model(platform), gains.KP1.tobytes(), *_bytes(qd, lower, upper), samples, seed)

    def box_key(platform, center, half_widths, gains, samples=2000, seed=0):
        return (model(platform), *_bytes(gains.LP1, gains.LP2, gains.LD, gains.phi_max, center, half_widths),
                samples, seed)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(checks, "scan_path", _shared(checks.scan_path, scan_key))
        mp.setattr(theorem, "mass_bounds", _shared(theorem.mass_bounds, mass_key))
        mp.setattr(theorem, "xi_chi_estimate", _shared(theorem.xi_chi_estimate, xi_key))
        mp.setattr(checks, "force_bound_over_box", _shared(checks.force_bound_over_box, box_key))
        yield


@pytest.fixture(scope="module")
def paper_report(shared_sampled_constants) -> dict:
    return check_scenario(load_scenario(PAPER), **FAST)


def advice_of(report, controller, fixes, gain):
    found = [a for a in report["advice"] if (a["controller"], a["fixes"], a["gain"]) == (controller, fixes, gain)]
    assert len(found) == 1, (controller, fixes, gain)
    return found[0]


def apply_and_recheck(tmp_path, report, entry) -> dict:
    assert entry["reachable"] and entry["changes"]
    assert not item_passes(report, entry["controller"], entry["fixes"])  # it failed before the change
    path = scenario_with(tmp_path, entry["controller"], entry["changes"], name=f"{entry['fixes']}-{len(entry['gain'])}")
    return check_scenario(load_scenario(path), **FAST)


# --- the advice works: written into the scenario, the item passes ------------------------------

@pytest.mark.slow
def test_every_reachable_advice_on_paper_makes_its_item_pass(tmp_path, paper_report):
    """Each distinct advised change (27) is written into a copy of the scenario and checked again:
    about a second each (the L-BFGS-B refinements of the box bounds and xi_chi, each shared between
    the changes that leave its inputs alone), which keeps this slow."""
    reachable = [a for a in paper_report["advice"] if a["reachable"]]
    assert {a["controller"] for a in reachable} == {"TCAC", "AC"}
    assert {a["fixes"] for a in reachable} == set(BOUND_ITEMS) | {"condition1", "condition2", "condition3"}
    # the same change advised for two items (q0 and the path share their worst pose here) is checked once
    groups: dict = {}
    for entry in reachable:
        groups.setdefault((entry["controller"], json.dumps(entry["changes"], sort_keys=True)), []).append(entry)
    assert len(groups) < len(reachable)
    for entries in groups.values():
        after = apply_and_recheck(tmp_path, paper_report, entries[0])
        for entry in entries:
            assert item_passes(after, entry["controller"], entry["fixes"]), entry["text"]
            assert not [a for a in after["advice"] if a["fixes"] == entry["fixes"]]  # nothing left to advise on it


def test_paper_advice_covers_each_failing_item_and_reads_as_one_line(paper_report):
    for name, c in paper_report["controllers"].items():
        failing = {k for k, v in c["bounds"]["exceeds_limit"].items() if v and k in BOUND_ITEMS}
        failing |= {f"condition{i + 1}" for i, cond in enumerate(c["theorem1"]) if cond["status"] == "violated"}
        advised = {a["fixes"] for a in paper_report["advice"] if a["controller"] == name}
        assert failing and advised == failing
    for a in paper_report["advice"]:
        assert "\n" not in a["text"] and a["text"]
        if a["reachable"]:
            assert a["suggested"] is not None and a["exact"] is not None and a["changes"]
    json.dumps(paper_report["advice"], allow_nan=False)  # JSON as it stands
    ld = advice_of(paper_report, "TCAC", "at_q0_rowwise_max", "LD")
    assert ld["current"] == 1e5 and ld["suggested"] == ld["changes"]["LD"] < ld["exact"]
    assert ld["text"].startswith(f"lower LD from 1e5 to {fmt(ld['suggested'])} N to bring the row-wise bound at q0")
    # the AC names its gains LP and KP: the advice uses the scenario's keys
    assert {a["gain"] for a in paper_report["advice"] if a["controller"] == "AC"} >= {"LP", "KP", "LP, LD"}


# --- closed forms against an independent bisection ---------------------------------------------


def bisect(f, lo, hi, iters=200):
    """The root of a monotone f on [lo, hi] (f(lo), f(hi) of opposite signs), by plain bisection."""
    flo = f(lo)
    assert flo * f(hi) < 0
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (flo > 0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.fixture(scope="module")
def paper_tcac():
    sc = load_scenario(PAPER)
    ctrl = build_controller(next(s for s in sc.controllers if s.name == "TCAC"))
    return sc, ctrl.bound_gains(sc.model)


@pytest.mark.slow
def test_bound_closed_forms_equal_a_bisection_on_the_gain(paper_tcac):
    sc, g = paper_tcac
    target = (1 - BOUND_MARGIN) * sc.force_limit
    path = sc.q0 + np.linspace(0, 1, 201)[:, None] * (sc.qd - sc.q0)

    row_q0 = {a.gain: a for a in bound_advice(sc.model, sc.q0, g, sc.force_limit, "at_q0_rowwise_max")}
    ld = bisect(lambda v: force_bound(sc.model, sc.q0, replace(g, LD=np.full(6, v))).rowwise.max() - target,
                1e-9, float(g.LD[0]))
    assert math.isclose(row_q0["LD"].exact, ld, rel_tol=1e-9)

    b39 = {a.gain: a for a in bound_advice(sc.model, sc.q0, g, sc.force_limit, "at_q0_bound39")}
    s = bisect(lambda s: force_bound(sc.model, sc.q0, replace(g, LP1=g.LP1 * s, LP2=g.LP2 * s,
                                                              LD=g.LD * s)).bound39 - target, 1e-12, 1.0)
    assert math.isclose(b39["LP1, LP2, LD"].exact, s, rel_tol=1e-9)

    row_path = {a.gain: a for a in bound_advice(sc.model, path, g, sc.force_limit, "path_rowwise_max")}
    s = bisect(lambda s: force_bound_along(sc.model, path, replace(g, LP1=g.LP1 * s, LP2=g.LP2 * s,
                                                                   LD=g.LD * s)).rowwise.max() - target, 1e-12, 1.0)
    assert math.isclose(row_path["LP1, LP2, LD"].exact, s, rel_tol=1e-9)


def test_a_vector_gain_is_advised_as_one_value_on_every_axis(paper_tcac):
    sc, g = paper_tcac
    g = replace(g, LD=np.array([1e5, 9e4, 8e4, 1e5, 7e4, 1e5]))
    target = (1 - BOUND_MARGIN) * sc.force_limit
    a = {a.gain: a for a in bound_advice(sc.model, sc.q0, g, sc.force_limit, "at_q0_rowwise_max")}
    assert a["LD"].current == g.LD.tolist()
    ld = bisect(lambda v: force_bound(sc.model, sc.q0, replace(g, LD=np.full(6, v))).rowwise.max() - target,
                1e-9, 1e5)
    assert math.isclose(a["LD"].exact, ld, rel_tol=1e-9)
    scaled = a["LP1, LP2, LD"].changes["LD"]
    assert isinstance(scaled, list) and len(scaled) == 6  # a scale keeps the vector's shape
    new = replace(g, **{k: np.asarray(v, dtype=float) * np.ones(6) for k, v in a["LP1, LP2, LD"].changes.items()})
    assert force_bound(sc.model, sc.q0, new).rowwise.max() <= sc.force_limit


def condition3_independent(gains, n, eps):
    """Condition 3's lhs - (1 + margin) rhs at epsilon, written out from Theorem 1 (not via advice)."""
    g = replace(gains, epsilon=eps)
    lhs = g.LD.min() * g.KD.min() / (2 * eps * n["xi_chi"])
    vm0 = V_M(g, n["m_bar"], n["mu_M"], n["dq0"], n["qdot0"], n["phi_tilde0"])
    return lhs - (1 + CONDITION_MARGIN) * (1 + math.sqrt(vm0 / (2 * n["m_bar"]))) ** 2


@pytest.mark.slow
def test_condition_closed_forms_and_root_find_equal_a_bisection(paper_tcac, paper_report):
    _, g = paper_tcac
    c1, _, c3 = paper_report["controllers"]["TCAC"]["theorem1"]
    k = 1 + CONDITION_MARGIN
    a1 = {a.gain: a for a in condition1_advice(g, c1["numbers"])}
    p1 = g.LP1.min() / g.KP1.max()
    eps1 = bisect(lambda e: k * c1["numbers"]["m_bar"] * e**2 - p1, 1e-9, g.epsilon)
    assert math.isclose(a1["epsilon"].exact, eps1, rel_tol=1e-9)
    a2 = {a.gain: a for a in condition2_advice(g)}
    assert math.isclose(a2["LD"].exact, bisect(lambda v: g.epsilon - p1 / v, 1e-9, float(g.LD[0])), rel_tol=1e-9)

    # q'(0) = 0 (the check's case): V_M(0) does not depend on epsilon, and the root has a closed form
    n = c3["numbers"]
    a3 = {a.gain: a for a in condition3_advice(g, n)}
    vm0 = V_M(g, n["m_bar"], n["mu_M"], n["dq0"], n["qdot0"], n["phi_tilde0"])
    rhs = (1 + math.sqrt(vm0 / (2 * n["m_bar"]))) ** 2
    assert math.isclose(a3["epsilon"].exact, g.LD.min() * g.KD.min() / (2 * n["xi_chi"] * k * rhs), rel_tol=1e-9)
    assert math.isclose(a3["KD"].exact, bisect(lambda v: condition3_independent(replace(g, KD=np.full(6, v)), n,
                                                                                g.epsilon), 1e-3, 1e6), rel_tol=1e-9)
    # q'(0) != 0: V_M(0) grows with epsilon, the root find against a bisection of the written-out condition
    moving = {**n, "qdot0": [0.3, -0.2, 0.1, 0.2, -0.1, 0.4]}
    a3m = {a.gain: a for a in condition3_advice(g, moving)}
    eps3 = bisect(lambda e: condition3_independent(g, moving, e), 1e-9, g.epsilon)
    assert math.isclose(a3m["epsilon"].exact, eps3, rel_tol=1e-9)
    assert a3m["epsilon"].exact < a3["epsilon"].exact  # the q'(0) terms of V_M(0) ask for a smaller epsilon
    assert condition3_independent(g, moving, a3m["epsilon"].suggested) >= 0


# --- nothing to advise, or nothing that can work ------------------------------------------------


@pytest.mark.slow
def test_a_passing_scenario_gets_no_advice(tmp_path):
    # the L gains scaled under the limit, epsilon small enough for Conditions 1-3
    path = scenario_with(tmp_path, "TCAC", {"LP1": 3.9e3, "LP2": 3.9e3, "LD": 7.8e3, "epsilon": 1e-3})
    rep = check_scenario(load_scenario(path), **FAST)
    c = rep["controllers"]["TCAC"]
    assert not any(v for k, v in c["bounds"]["exceeds_limit"].items() if k in BOUND_ITEMS)
    assert [cond["status"] for cond in c["theorem1"]].count("violated") == 0
    assert rep["advice"] == []


def test_what_no_single_gain_can_reach_is_said_so(paper_tcac, paper_report):
    sc, g = paper_tcac
    target = (1 - BOUND_MARGIN) * sc.force_limit
    tiny = 1e-9  # LP1 and LD must stay positive: "0" is approached from above
    for gain in ("LP1", "LP2", "LD"):
        a = advice_of(paper_report, "TCAC", "at_q0_bound39", gain)
        assert not a["reachable"] and a["suggested"] is None and a["changes"] == {}
        assert a["text"].startswith(f"{gain} alone cannot bring (39) at q0 to ")
        assert force_bound(sc.model, sc.q0, replace(g, **{gain: np.full(6, tiny)})).bound39 > target  # the claim


def test_a_gravity_term_above_the_limit_leaves_no_gain_and_no_scale(paper_tcac):
    sc, g = paper_tcac
    limit = 4.0e5  # below the (39) gravity term ||J^-T|| ||Y|| ||phi_max|| = 4.16e5 N at q0
    entries = bound_advice(sc.model, sc.q0, g, limit, "at_q0_bound39", "TCAC", "tcac")
    assert [a.gain for a in entries] == ["LP1", "LP2", "LD", "LP1, LP2, LD"]
    assert all(not a.reachable and not a.changes for a in entries)
    assert "gravity term |J^-T| |Y| phi_max alone is 4.16e5 N" in entries[-1].text
    no_L = replace(g, LP1=np.full(6, 1e-9), LP2=np.zeros(6), LD=np.full(6, 1e-9))
    assert force_bound(sc.model, sc.q0, no_L).bound39 > (1 - BOUND_MARGIN) * limit  # the claim


def test_terminal_pd_gets_bound_advice_with_its_own_keys(tmp_path):
    data = paper_data()
    data["controller"] = [{"name": "TPD", "type": "tpd", "LP1": 5e4, "LP2": 5e4, "LD": 1e5, "alpha": 0.6}]
    path = tmp_path / "tpd.toml"
    path.write_text(tomli_w.dumps(data))
    rep = check_scenario(load_scenario(path), **FAST)
    assert rep["advice"] and {a["fixes"] for a in rep["advice"]} <= set(BOUND_ITEMS)
    entry = next(a for a in rep["advice"] if a["reachable"] and a["fixes"] == "at_q0_rowwise_max" and a["gain"] == "LD")
    data["controller"][0].update(entry["changes"])
    path.write_text(tomli_w.dumps(data))
    after = check_scenario(load_scenario(path), **FAST)
    assert item_passes(after, "TPD", "at_q0_rowwise_max")


def test_report_json_is_strict_json_with_null_for_what_is_not_finite():
    text = report_json({"bound": math.inf, "q": np.array([1.0, np.nan]), "n": np.int64(3), "ok": np.bool_(True)})
    assert json.loads(text) == {"bound": None, "q": [1.0, None], "n": 3, "ok": True}


def test_check_scenario_refuses_a_bad_chi_sample_count():
    with pytest.raises(ValidationError, match="chi_samples"):
        check_scenario(load_scenario(PAPER), chi_samples=0)


# --- the command line -----------------------------------------------------------------------------


@pytest.mark.slow
def test_cli_prints_an_advice_block_and_json_with_the_advice_list(tmp_path):
    path = scenario_with(tmp_path, "TCAC", {})
    runner = CachedCliRunner()
    text = runner.invoke(app, ["check", str(path), "--samples", "100"])
    assert text.exit_code == 0, text.output
    block = text.output.split("  advice (one change at a time", 1)
    assert len(block) == 2 and "lower LD from 1e5 to" in block[1] and "lower epsilon from 500 to" in block[1]
    res = runner.invoke(app, ["check", str(path), "--samples", "100", "--json"])
    assert res.exit_code == 0, res.output
    rep = json.loads(res.output)
    assert rep["advice"] and all(a["controller"] == "TCAC" for a in rep["advice"])
    assert {a["fixes"] for a in rep["advice"]} >= {"at_q0_bound39", "condition1", "condition2", "condition3"}
