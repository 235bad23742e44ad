"""Uniform sensor noise (``[sensor] noise_distribution``): the draws, the runs, bad values, and what the
certificate makes of each distribution.

Uniform noise of amplitude a is uniform on [-a, a] in every sample, seeded; the default stays Gaussian with
the same bytes as before. Bad values exit 2 with one ``error:`` line naming the key and write nothing (the
hardening suite's check, ``test_input_hardening._check``, on cases of ``tests/malformed.py``). The
certificate refuses Gaussian noise at its assumptions link (it has no bound) and no longer lists uniform
noise among the loop's differences; a bias, stale samples and leg sensing stay refused. About 2 s of CPU.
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
from scipy import stats

from stewart import simulate
from stewart.certify.envelope import certify_scenario, loop_assumptions
from stewart.errors import ValidationError
from stewart.report.checks import theorem1_scope
from stewart.simulation import load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
AMPLITUDES = (np.array([1e-3, 2e-3, 3e-3, 1e-3, 1e-3, 5e-4]), np.full(6, 1e-2))
ROWS = 4000


@pytest.fixture(scope="module")
def paper():
    return load_scenario(ROOT / "scenarios" / "paper.toml")


def _uniform(sc, seed=3):
    return replace(sc, noise_q=AMPLITUDES[0], noise_qdot=AMPLITUDES[1], noise_distribution="uniform", seed=seed)


def test_uniform_draws_stay_within_the_amplitude_and_are_uniform(paper):
    noise = _uniform(paper).sensor.for_loop(ROWS, paper.control_period).noise
    a = np.concatenate(AMPLITUDES)
    assert noise.shape == (ROWS, 12)
    assert np.all(np.abs(noise) <= a)
    assert np.all(np.abs(noise).max(axis=0) > 0.99 * a)  # it fills the interval, to its ends
    # Kolmogorov-Smirnov against U(-a, a), each column: seeded, so the p-values are fixed numbers
    p = [stats.kstest(noise[:, i], stats.uniform(-a[i], 2 * a[i]).cdf).pvalue for i in range(12)]
    assert min(p) > 1e-3, p
    assert stats.kstest(noise[:, 0] / a[0], "norm").pvalue < 1e-6  # and it is not the Gaussian


def test_uniform_draws_are_seeded(paper):
    first = _uniform(paper, seed=3).sensor.for_loop(500, paper.control_period).noise
    again = _uniform(paper, seed=3).sensor.for_loop(500, paper.control_period).noise
    other = _uniform(paper, seed=4).sensor.for_loop(500, paper.control_period).noise
    assert first.tobytes() == again.tobytes()
    assert not np.array_equal(first, other)


def test_the_default_stays_gaussian_with_the_same_bytes(paper):
    sc = replace(paper, noise_q=AMPLITUDES[0], noise_qdot=AMPLITUDES[1], seed=5)
    assert sc.noise_distribution == "gaussian"
    sigma = np.concatenate(AMPLITUDES)
    before = np.random.default_rng(5).standard_normal((300, 12)) * sigma  # the draw of every earlier run
    assert sc.sensor.for_loop(300, sc.control_period).noise.tobytes() == before.tobytes()
    explicit = replace(sc, noise_distribution="gaussian")
    assert explicit.sensor.for_loop(300, sc.control_period).noise.tobytes() == before.tobytes()


def test_a_run_with_uniform_noise_is_the_same_every_time(paper):
    sc = _uniform(replace(paper, duration=0.02))
    one, two = simulate(sc, "TCAC"), simulate(sc, "TCAC")
    assert one.status == two.status == "completed"
    assert one.tau_cmd.tobytes() == two.tau_cmd.tobytes()
    gaussian = simulate(replace(sc, noise_distribution="gaussian"), "TCAC")
    assert not np.array_equal(gaussian.tau_cmd, one.tau_cmd)  # the distribution reaches the loop


def test_a_file_gives_the_distribution(tmp_path):
    data = copy.deepcopy(SCENARIO)
    data["sensor"] = {"noise_q": 1e-4, "noise_distribution": "uniform"}
    sc = scenario_from_dict(data)
    assert sc.noise_distribution == "uniform" and np.all(sc.noise_q == 1e-4)


# -- bad values: exit 2, one line naming the key, nothing written --------------------------------------

#: (the [sensor] table, the substrings of the one error line: the key and what was found or is needed; the key
#: is known, so no line may be the unknown-key refusal)
WORDS = "'gaussian' or 'uniform'"
BAD = [
    ({"noise_distribution": "normal"}, ("sensor.noise_distribution = 'normal'", WORDS)),
    ({"noise_distribution": "Uniform"}, ("sensor.noise_distribution = 'Uniform'", WORDS)),
    ({"noise_distribution": ""}, ("sensor.noise_distribution = ''", WORDS)),
    ({"noise_distribution": 1}, ("sensor.noise_distribution = 1", WORDS)),
    ({"noise_distribution": True}, ("sensor.noise_distribution = True", WORDS)),
    ({"noise_distribution": ["uniform"]}, ("sensor.noise_distribution = ['uniform']", WORDS)),
    ({"noise_distribution": {"type": "uniform"}}, ("sensor.noise_distribution", WORDS)),
    ({"noise_distribution": "uniform", "noise_q": -1e-3}, ("sensor.noise_q = -0.001", "amplitudes", ">= 0")),
    ({"noise_distribution": "uniform", "noise_qdot": [1e-3, 1e-3, -1e-3, 1e-3, 1e-3, 1e-3]}, ("sensor.noise_qdot", "amplitudes")),
    ({"noise_distribution": "uniform", "noise_q": float("nan")}, ("sensor.noise_q = nan", "finite number")),
    ({"noise_distribution": "uniform", "noise_q": float("inf")}, ("sensor.noise_q = inf", "finite number")),
    ({"noise_distribution": "uniform", "noise_q": "1e-3"}, ("sensor.noise_q = '1e-3'", "valid number")),
]


@pytest.mark.parametrize("table,expect", BAD)
def test_bad_noise_values_exit_2_in_one_line_and_write_nothing(table, expect, tmp_path):
    data = copy.deepcopy(SCENARIO)
    data["sensor"] = table
    hardening._check("scenario", Case("noise", (("bad.toml", TEXT, tomli_w.dumps(data)),), expect), tmp_path)


def test_the_api_refuses_an_unknown_distribution(paper):
    with pytest.raises(ValidationError) as err:
        replace(paper, noise_distribution="laplace")
    assert err.value.field == "sensor.noise_distribution" and "gaussian, uniform" in str(err.value)


# -- what the certificate makes of it ------------------------------------------------------------------


def test_gaussian_noise_is_refused_because_it_has_no_bound(paper):
    reasons = [u.reason for u in loop_assumptions(replace(paper, noise_q=1e-4))]
    assert any("Gaussian noise has no bound" in r for r in reasons), reasons
    env = certify_scenario(replace(paper, noise_q=1e-4), "AC", theorem=False)
    assert env.failed_link.name == "assumptions" and "Gaussian noise has no bound" in env.verdict


def test_uniform_noise_is_not_a_difference_of_the_loop(paper):
    assert loop_assumptions(paper) == []
    assert loop_assumptions(_uniform(paper)) == []


@pytest.mark.parametrize(
    "change",
    [dict(bias_q=1e-4), dict(bias_qdot=[0, 0, 1e-3, 0, 0, 0]), dict(stale_start=0.1, stale_periods=3), dict(measure="legs")],
)
def test_the_rest_of_sensing_must_still_be_exact(paper, change):
    fields = [u.field for u in loop_assumptions(replace(_uniform(paper), **change))]
    assert fields == ["sensor"], fields


def test_theorem_1_never_covers_noise_even_bounded(paper):
    assert not any("noise" in note for note in theorem1_scope(paper)["not_covered"])
    notes = theorem1_scope(_uniform(paper))["not_covered"]
    assert any("uniform sensor noise" in note and "measured exactly" in note for note in notes), notes
