"""A payload range (``[plant] m_top_range``): bad values, what a run simulates, and what the certificate covers.

The range is the top's true mass anywhere in ``[low, high]``; a run simulates the plant's own ``m_top`` (the
range must hold it), and the certificate checks Assumption 3 at both ends (phi is affine in the mass, the
projection box convex) and proves M's bounds over the range (M is affine in the mass: its extreme eigenvalues
are concave and convex in it). Independent truths: ``numpy.linalg.eigvalsh`` of the model's M at seeded poses
and masses of the range. Bad values exit 2 with one ``error:`` line naming the key and write nothing (the
hardening suite's check on cases of ``tests/malformed.py``). About 3 s of CPU, the whole chain (slow) apart.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import test_input_hardening as hardening
import tomli_w
from malformed import SCENARIO, TEXT, Case

from stewart import simulate
from stewart.certify.envelope import _proven_mass, certify_scenario, scenario_assumptions
from stewart.dynamics import mass_matrix
from stewart.errors import ValidationError
from stewart.simulation import load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
#: The certified scenario's plant has m_top = 1216.9 kg and AC's projection bounds [1000, 1300] kg on it.
INSIDE, ABOVE, BELOW = (1100.0, 1300.0), (1100.0, 1350.0), (950.0, 1250.0)


@pytest.fixture(scope="module")
def certified():
    return load_scenario(CERTIFIED)


# -- bad values: exit 2, one line naming the key, nothing written --------------------------------------

#: Per family, each value tried and what the one line must say beyond the key (what was found or what is
#: needed): the key is known, so no line may be the unknown-key refusal.
BAD = {
    "wrong type": [
        ("heavy", "valid list"),
        (1200.0, "valid list"),
        ([1100.0], "at least 2 items"),
        ([1100.0, 1200.0, 1300.0], "at most 2 items"),
        ([True, 1300.0], "valid number"),
        (["1100", "1300"], "valid number"),
        ({"low": 1.0}, "valid list"),
    ],
    "negative": [
        ([-1.0, 1300.0], "found low = -1 kg"),
        ([0.0, 1300.0], "found low = 0 kg"),
        ([-1300.0, -1100.0], "found low = -1300 kg"),
    ],
    "low above high": [
        ([1300.0, 1100.0], "found low = 1300 kg above high = 1100 kg"),
        ([1216.91, 1216.9], "above high = 1216.9 kg"),
    ],
    "not finite": [
        ([float("nan"), 1300.0], "finite number"),
        ([1100.0, float("nan")], "finite number"),
        ([1100.0, float("inf")], "finite number"),
        ([-float("inf"), 1300.0], "finite number"),
    ],
    "out of range": [
        ([1100.0, 1e13], "found high = 1e+13 kg"),
        ([1300.0, 1400.0], "holds the simulated plant's m_top = 1216.9 kg"),
        ([1000.0, 1100.0], "holds the simulated plant's m_top = 1216.9 kg"),
    ],
}
CASES = [(family, value, words) for family, cases in BAD.items() for value, words in cases]


@pytest.mark.parametrize("family,value,words", CASES, ids=[f"{f}-{i}" for i, (f, _, _) in enumerate(CASES)])
def test_bad_ranges_exit_2_in_one_line_and_write_nothing(family, value, words, tmp_path):
    data = copy.deepcopy(SCENARIO)
    data["plant"]["m_top_range"] = value
    case = Case(family, (("bad.toml", TEXT, tomli_w.dumps(data)),), ("plant.m_top_range", words))
    hardening._check("scenario", case, tmp_path)


def test_a_range_that_misses_the_plant_says_which_mass_it_must_hold(certified):
    with pytest.raises(ValidationError) as err:
        replace(certified, m_top_range=(1300.0, 1400.0))
    assert err.value.field == "plant.m_top_range" and "m_top = 1216.9 kg" in str(err.value)
    ranged = replace(certified, m_top_range=INSIDE)
    heavier = replace(certified.plant, top=replace(certified.plant.top, mass=1400.0))
    with pytest.raises(ValidationError, match="plant.m_top_range"):
        replace(ranged, plant=heavier)  # a later change of the plant is checked against the range too


def test_a_file_gives_the_range_and_a_run_simulates_the_plants_own_mass(certified):
    data = copy.deepcopy(SCENARIO)
    data["plant"]["m_top_range"] = [1100, 1300]  # integers are masses too
    sc = scenario_from_dict(data)
    assert sc.m_top_range == (1100.0, 1300.0)
    short = replace(certified, duration=0.02, disturbances=())
    one, two = simulate(short, "AC"), simulate(replace(short, m_top_range=INSIDE), "AC")
    assert one.q.tobytes() == two.q.tobytes() and one.tau_cmd.tobytes() == two.tau_cmd.tobytes()


# -- the certificate ------------------------------------------------------------------------------------


@pytest.mark.parametrize("payload,end", [(ABOVE, 1350.0), (BELOW, 950.0)])
def test_a_range_whose_end_leaves_the_projection_bounds_is_refused(certified, payload, end):
    assert scenario_assumptions(certified, "AC")[1] == []  # the plant's own mass is inside
    _, broken = scenario_assumptions(replace(certified, m_top_range=payload), "AC")
    assert len(broken) == 1 and f"at m_top = {end:g} kg" in broken[0] and "Assumption 3" in broken[0], broken
    env = certify_scenario(replace(certified, m_top_range=payload), "AC", theorem=False)
    assert env.failed_link.name == "assumptions" and f"at m_top = {end:g} kg" in env.verdict


def test_the_chain_starts_from_the_worst_end(certified):
    pb, broken = scenario_assumptions(replace(certified, m_top_range=INSIDE), "AC")
    assert broken == [] and pb.m_top_range == INSIDE
    assert pb.plant.top.mass == INSIDE[0]  # the lightest: M^-1 (the disturbance's speed) is largest there
    for m in INSIDE:  # each term of V(0) is a square of a component of phi~(0): the larger end's is kept
        tilde = np.where(pb.gains.Gamma > 0, pb.gains.phi0 - certified.plant.with_masses(m_top=m).phi, 0.0)
        assert np.all(np.abs(pb.phi_tilde0) >= np.abs(tilde))


def test_the_tracking_chain_takes_a_range_inside_the_projection_bounds(certified):
    # the tracking chain proves its constants at both ends of the range (tests/test_certify_tracking.py)
    _, broken = scenario_assumptions(replace(certified, m_top_range=INSIDE), "AC", tracking=True)
    assert broken == [], broken


@pytest.mark.slow
def test_the_mass_constants_hold_for_every_payload_of_the_range(certified):
    region = (certified.qd - 0.03, certified.qd + 0.03)
    proven = _proven_mass(certified.plant, region, 8, INSIDE)
    nominal = _proven_mass(certified.plant, region, 8)
    rng = np.random.default_rng(0)
    low, high = np.inf, -np.inf
    for k in range(400):
        q = rng.uniform(*region)
        m = INSIDE[k % 2] if k % 4 < 2 else rng.uniform(*INSIDE)  # the ends and the inside of the range
        eig = np.linalg.eigvalsh(mass_matrix(certified.plant.with_masses(m_top=m), q))
        low, high = min(low, eig[0]), max(high, eig[-1])
    assert 0 < proven.m_low <= low and high <= proven.m_bar
    # the heavier payload raises lambda_max beyond the plant's own: the range is what makes the bound hold
    assert proven.m_bar > nominal.m_bar and high > nominal.m_bar
