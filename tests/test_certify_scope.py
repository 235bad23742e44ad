"""No certificate claims more than it proves.

The certified envelope is proven for one loop: the continuous-time closed loop (23), an ideal
actuator, exact q and q', the analytic plant, from rest. A scenario whose loop differs (actuator
lag or rate limit, MuJoCo, a start in motion, ...) is refused by the first link, `assumptions`,
before any interval arithmetic; a certified verdict says that the sampled loop at the scenario's
control period is not certified. The same holds in `stewart check`, `stewart design` and the
workspace map. And `certify --box` refuses a bad box in one line, or answers honestly.

Every refusal here happens before a proof, so these tests are cheap; the few that run a proof are
marked slow.
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import CachedCliRunner
from rich.console import Console

import stewart as st
from stewart.certify.envelope import (
    CONTINUOUS_LOOP,
    SAMPLED_LINK,
    Envelope,
    Link,
    certify_scenario,
    covered_loop,
    scenario_assumptions,
)
from stewart.certify.region import legs_within_stroke
from stewart.certify.sampled import SampledLevel
from stewart.cli import app
from stewart.cli.certify import _print_envelopes

ROOT = Path(__file__).parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
PAPER = ROOT / "scenarios" / "paper.toml"
runner = CachedCliRunner()


@pytest.fixture(scope="module")
def scenario():
    return st.load_scenario(CERTIFIED)


def _one_error_line(res, *needles: str) -> str:
    """The CLI refused: exit 2, one ``error:`` line holding every needle, no traceback."""
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output
    for needle in needles:
        assert needle in lines[0], (needle, res.output)
    return lines[0]


# -- the assumptions link: a loop the chain does not cover is refused before any proof ---------------

UNCOVERED = [
    ({"actuator_bandwidth": 20.0}, "actuator.bandwidth"),
    ({"rate_limit": 1e5}, "actuator.rate_limit"),
    ({"engine": "mujoco"}, "plant.engine"),
    ({"qdot0": np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])}, "task.qdot0"),
]


@pytest.mark.parametrize("change, key", UNCOVERED, ids=[k for _, k in UNCOVERED])
def test_a_loop_the_chain_does_not_cover_fails_the_assumptions_link(scenario, change, key):
    # each of these loops left the certified tube in an independent sampled-data simulation
    env = certify_scenario(replace(scenario, **change), "TCAC")
    assert not env.certified and env.failed_link.name == "assumptions" and len(env.links) == 1
    assert key in env.verdict and "for every motion" not in env.verdict
    assert env.iterations == 0 and np.isnan(env.m_bar) and np.isnan(env.xi_chi)  # nothing computed, nothing proven
    assert env.to_dict()["covers"] is None


def test_the_end_stops_the_run_enforces_are_the_ones_the_legs_link_checks(scenario):
    """`[actuator] stroke` narrower than the platform's: the legs link must check the narrower one
    (the mathworks preset has no stroke of its own, so without it nothing was checked)."""
    assert scenario.plant.stroke is None
    L = st.leg_lengths(scenario.plant, scenario.qd)
    narrow = (float(L.min()) + 1e-3, float(L.max()) + 1.0)  # a leg at q_d is already past the lower end
    pb, broken = scenario_assumptions(replace(scenario, stroke_limits=narrow), "TCAC")
    assert pb.stroke == narrow and not broken
    box = (scenario.qd - 1e-4, scenario.qd + 1e-4)
    assert legs_within_stroke(pb.plant, *box) == (True, "the platform has no stroke limits")
    ok, text = legs_within_stroke(pb.plant, *box, stroke=pb.stroke)
    assert not ok and "not proven inside the stroke" in text


@pytest.mark.parametrize(
    "setting, key",
    [
        ("actuator.bandwidth=20", "actuator.bandwidth = 20 Hz"),
        ("actuator.rate_limit=1e5", "actuator.rate_limit = 100000 N/s"),
        ('plant.engine="mujoco"', "plant.engine = 'mujoco'"),
    ],
)
def test_certify_cli_refuses_an_uncovered_loop_with_the_reason(setting, key):
    res = runner.invoke(app, ["certify", str(CERTIFIED), "--controller", "TCAC", "--set", setting])
    assert res.exit_code == 3, res.output
    assert f"not certified: assumptions: {key}" in res.output and "for every motion" not in res.output
    assert "nothing proven" in res.output and "xi_chi <=" not in res.output and "m_bar <=" not in res.output


def test_certify_json_names_the_control_period_and_what_is_not_covered():
    res = runner.invoke(
        app,
        [
            "certify",
            str(CERTIFIED),
            "--controller",
            "AC",
            "--json",
            "--set",
            "task.control_period=0.01",
            "--set",
            "actuator.bandwidth=20",
        ],
    )
    assert res.exit_code == 3, res.output
    env = json.loads(res.output)["envelopes"][0]
    assert env["control_period"] == 0.01 and env["covers"] is None and not env["certified"]
    assert "T_c = 10 ms) is not certified" in env["not_covered"][0]
    assert "actuator.bandwidth" in env["not_covered"][1]
    assert env["m_bar"] is None and env["m_low"] is None and env["xi_chi"] is None  # not computed: null, not 0


# -- what a certified verdict says: the continuous-time loop, and the sampled loop not certified ------


def _envelope(
    certified: bool, xi_chi: float, m_bar: float = 1500.0, m_low: float = 900.0, control_period: float = 0.01
) -> Envelope:
    """An envelope as the chain returns it (the verdict and the printing read nothing else)."""
    link = Link("force under the limit", certified, -0.5 if certified else 0.5, "proven |tau_i| <= 2.5e5 N")
    force = type("Cert", (), {"upper": np.full(6, 2.5e5)})()
    qd = np.array([0.3, 0.2, 0.6, 0.2, 0.5, 1.0])
    return Envelope(
        "TPD",
        certified,
        (link,),
        (qd - 0.05, qd + 0.05),
        np.full(6, 0.04),
        np.full(6, 0.1),
        1.0,
        2.0,
        m_bar,
        m_low,
        xi_chi,
        force,
        5e5,
        qd,
        None,
        1,
        0.1,
        control_period,
    )


def test_a_certified_verdict_says_which_loop_is_proven_and_that_the_sampled_one_is_not():
    """A path without the sampled-data link (DesignRegion's chain) certifies the continuous-time loop only."""
    env = _envelope(True, float("nan"))
    text = env.verdict
    assert text.startswith("certified for the continuous-time closed loop (23)")
    assert "for every motion of that loop" in text and "for every motion from this initial state" not in text
    assert "the sampled loop the simulator runs (zero-order hold at T_c = 10 ms) is not certified" in text
    d = env.to_dict()
    assert d["covers"] == CONTINUOUS_LOOP and d["control_period"] == 0.01 and d["xi_chi"] is None


def test_a_sampled_data_verdict_names_its_period_its_interval_and_what_it_does_not_claim():
    level = SampledLevel(0.01, 8.0, 801, 1.0, 1e-4, np.zeros(3), np.zeros(3), ("-",) * 3, 0.0, 1.0, 1.5, 2.0)
    base = _envelope(True, float("nan"))
    env = replace(base, links=base.links + (Link(SAMPLED_LINK, True, -0.25, "V <= 1.5 J below 2 J"),),
                  sampled=level, duration=8.0, continuous_certified=True)
    text = env.verdict
    assert text.startswith("certified for the sampled-data loop at T_c = 10 ms over t in [0, 8] s: |tau_i| <= 250000 N")
    assert "nothing is claimed after t = 8 s" in text and "the exact ODE between samples" in text
    d = env.to_dict()
    assert d["covers"] == covered_loop(0.01, 8.0) and "zero-order hold" in d["covers"] and d["duration"] == 8.0
    assert d["sampled"]["holds"] is True and d["continuous_certified"] is True


def test_the_envelope_header_prints_a_constant_as_proven_only_when_it_was(scenario):
    con = Console(record=True, width=400)
    _print_envelopes(con, scenario, [_envelope(True, float("nan")), _envelope(False, float("inf"), np.inf, -np.inf)])
    text = con.export_text()
    assert "proven m_bar <= 1500, m_low >= 900, xi_chi not computed" in text  # eps = 0: none needed
    assert "m_bar, m_low not proven" in text and "xi_chi not proven finite" in text
    assert "xi_chi <= 0" not in text and "xi_chi <= nan" not in text and "m_bar <= inf" not in text
    assert "[m, rad]; limit" in text  # not swallowed as a style tag


# -- the same in check, design and the workspace map ------------------------------------------------


def test_check_says_what_theorem_1_covers_and_reads_the_initial_velocity(scenario, monkeypatch):
    from stewart.report import checks

    scope = checks.theorem1_scope(replace(scenario, actuator_bandwidth=20.0, qdot0=np.full(6, 0.01)))
    assert "continuous-time closed loop (23)" in scope["covers"] and scope["control_period"] == scenario.control_period
    assert scope["not_covered"][0].startswith("the sampled loop the simulator runs (zero-order hold at T_c = 0.5 ms)")
    assert any("actuator.bandwidth" in t for t in scope["not_covered"])
    assert not any("qdot0" in t for t in scope["not_covered"])  # Theorem 1's V_M(0) carries q'(0)

    seen = {}

    def stop(*args, **kwargs):  # the wiring only: the proof itself is tested in test_certify_theorem
        seen.update(kwargs)
        raise RuntimeError("stop here")

    monkeypatch.setattr(checks, "theorem1_certified", stop)
    with pytest.raises(RuntimeError, match="stop here"):
        checks.check_scenario(replace(scenario, qdot0=np.full(6, 0.01)), samples=10)
    np.testing.assert_array_equal(seen["qdot0"], np.full(6, 0.01))


def test_check_cli_prints_what_theorem_1_is_about(monkeypatch):
    from stewart.report import checks

    def scoped(sc, **kwargs):  # a report of the real layout without the proofs
        return {
            "scenario": sc.name,
            "force_limit": sc.force_limit,
            "controllers": {},
            "path": {
                "crosses_singularity": False,
                "crossings_s": [],
                "crossings_q": [],
                "worst_cond": 10.0,
                "worst_s": 0.0,
                "worst_q": sc.q0.tolist(),
            },
            "theorem1_scope": checks.theorem1_scope(sc),
            "advice": [],
        }

    monkeypatch.setattr(checks, "check_scenario", scoped)
    res = runner.invoke(app, ["check", str(CERTIFIED), "--json", "--set", "actuator.rate_limit=1e5"])
    assert res.exit_code == 0, res.output
    scope = json.loads(res.output)["theorem1_scope"]
    assert any("actuator.rate_limit" in t for t in scope["not_covered"])


def test_design_refuses_an_uncovered_loop_before_any_trial(tmp_path):
    before = sorted(os.listdir(tmp_path))
    res = runner.invoke(
        app,
        [
            "design",
            str(CERTIFIED),
            "--controller",
            "TCAC",
            "--out",
            str(tmp_path / "out"),
            "--trials",
            "1",
            "--no-progress",
            "--set",
            "actuator.bandwidth=20",
        ],
    )
    _one_error_line(res, "actuator.bandwidth", "ideal actuator")
    assert sorted(os.listdir(tmp_path)) == before  # no study database, no output folder


def test_workspace_map_refuses_a_scenario_of_another_platform(tmp_path):
    """The law computes J^-T with its own model: a map over liu-6-3's poses would bound another law."""
    res = runner.invoke(
        app,
        [
            "workspace",
            "liu-6-3",
            "--out",
            str(tmp_path / "w.png"),
            "--n",
            "5",
            "--cells",
            "1",
            "--scenario",
            str(CERTIFIED),
            "--controller",
            "TCAC",
        ],
    )
    _one_error_line(res, "--scenario", "mathworks")
    assert not (tmp_path / "w.png").exists()


# -- certify --box: a bad box is refused in one line; any other gets an honest certificate ----------

Q = "0.3,0.2,0.6,0.2,0.5,1.0"
BAD_BOXES = {
    "reversed": ("0.31,0.2,0.6,0.2,0.5,1.0", Q, "lower <= upper"),
    "nan": ("nan,0.2,0.6,0.2,0.5,1.0", Q, "--box LOWER"),
    "inf": (Q, "0.3,0.2,0.6,0.2,0.5,inf", "--box UPPER"),
    "overflowing": ("-1e999,0.2,0.6,0.2,0.5,1.0", Q, "--box LOWER"),
    "five numbers": ("0.3,0.2,0.6,0.2,0.5", Q, "6 finite numbers"),
    "seven numbers": (Q + ",1", Q, "6 finite numbers"),
    "non-numeric": ("a,b,c,d,e,f", Q, "--box LOWER"),
    "empty": ("", Q, "--box LOWER"),
    "hexadecimal": ("0x1p-2,0.2,0.6,0.2,0.5,1.0", Q, "--box LOWER"),
    "enormous": ("-1e300,-1e300,-1e300,-1e300,-1e300,-1e300", "1e300,1e300,1e300,1e300,1e300,1e300", "1e+12"),
    "wider than a double": ("-1.7e308,0.2,0.6,0.2,0.5,1.0", "1.7e308,0.2,0.6,0.2,0.5,1.0", "magnitude at most"),
    "just past the limit": ("0.3,0.2,0.6,0.2,0.5,-1.1e12", Q, "magnitude at most"),
}


@pytest.mark.parametrize("lower, upper, needle", BAD_BOXES.values(), ids=list(BAD_BOXES))
def test_a_bad_box_exits_2_in_one_line_naming_it(lower, upper, needle):
    res = runner.invoke(app, ["certify", str(PAPER), "--controller", "AC", "--box", lower, upper])
    _one_error_line(res, "--box", needle)


EXTREME_BOXES = {
    "zero width": (Q, Q, False),  # a pose: the float bound there, proven
    "sub-normal width": ("0,0.2,0.6,0.2,0.5,1.0", "5e-324,0.2,0.6,0.2,0.5,1.0", False),
    # gimbal lock at beta = pi/2: J is singular there, the bound unbounded (8 s)
    "gimbal lock": pytest.param(
        "0.29,0.19,0.59,1.5607963,0.49,0.99", "0.31,0.21,0.61,1.5807963,0.51,1.01", True, marks=pytest.mark.slow
    ),
}


@pytest.mark.parametrize("lower, upper, singular", EXTREME_BOXES.values(), ids=list(EXTREME_BOXES))
def test_an_extreme_box_gets_an_honest_certificate(lower, upper, singular):
    res = runner.invoke(app, ["certify", str(PAPER), "--controller", "AC", "--box", lower, upper, "--max-leaves", "64"])
    assert res.exit_code == 3, res.output  # paper's gains are above the limit either way
    assert "Traceback" not in res.output
    bound = next(ln for ln in res.output.splitlines() if ln.startswith("AC: |tau_i| <="))
    if singular:  # the bound is printed as unbounded, not left out
        assert "[inf, inf, inf, inf, inf, inf] N" in bound and "may hold a singular pose" in res.output
    else:
        assert "inf" not in bound and "gap 1.0000" in res.output


def test_a_box_certificate_as_json_is_strict_and_says_what_it_claims():
    res = runner.invoke(app, ["certify", str(PAPER), "--controller", "AC", "--box", Q, Q, "--json"])
    assert res.exit_code == 3, res.output  # paper's AC is above the limit at q_d
    doc = json.loads(res.output)  # strict JSON: no NaN or Infinity
    (c,) = doc["controllers"]
    assert "not a claim about the motion" in doc["claim"] and not c["certified"]
    # a zero-width box is one pose: the proven bound and the value found there agree to rounding
    np.testing.assert_allclose(c["upper"], c["found"], rtol=1e-12)
