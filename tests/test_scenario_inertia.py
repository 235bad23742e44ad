"""The moving body's inertia in a scenario: given (top_inertia), or moving with its mass (inertia_with_mass), so a
campaign that sweeps the payload's mass sweeps a consistent body."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from stewart.campaign import load_campaign
from stewart.campaign.expand import expand
from stewart.errors import ValidationError
from stewart.simulation import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
PLATFORM = str(ROOT / "scenarios" / "platforms" / "simulator.toml")


def _data(**actual):
    data = tomllib.loads((ROOT / "scenarios" / "simulator.toml").read_text())
    data["plant"]["file"] = PLATFORM
    del data["plant"]["m_top_range"]  # a range's certificate holds the inertia: refused with inertia_with_mass (below)
    if actual:
        data["plant"]["actual"] = actual
    return data


def test_the_inertia_scales_with_the_mass_or_is_given():
    sc = scenario_from_dict(_data(m_top=880.0, inertia_with_mass=True))
    np.testing.assert_allclose(sc.plant.top.inertia, sc.model.top.inertia * 880.0 / 800.0, rtol=1e-15)
    assert np.array_equal(sc.model.top.inertia, np.diag([450.0, 450.0, 600.0]))  # the model keeps the file's
    given = [[500.0, 0.0, 0.0], [0.0, 520.0, 0.0], [0.0, 0.0, 700.0]]
    sc = scenario_from_dict(_data(top_inertia=given))
    assert np.array_equal(sc.plant.top.inertia, np.array(given)) and sc.plant.top.mass == 800.0
    plain = scenario_from_dict(_data(m_top=880.0))
    assert np.array_equal(plain.plant.top.inertia, plain.model.top.inertia)  # without either: the mass alone


@pytest.mark.parametrize(("actual", "field"), [
    ({"top_inertia": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 5.0]]}, "plant.actual.top_inertia"),
    ({"top_inertia": [[450.0, 0.0, 0.0], [0.0, 450.0, 0.0], [0.0, 0.0, 600.0]], "inertia_with_mass": True},
     "plant.actual.inertia_with_mass"),
])
def test_an_inertia_that_cannot_be_is_refused_by_name(actual, field):
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(_data(**actual), "s.toml")
    assert err.value.field == field


def test_a_payload_sweep_moves_the_inertia_with_the_mass(tmp_path):
    base = tmp_path / "base.toml"
    import tomli_w
    data = _data()
    data["task"]["duration"] = 1.0
    data["task"]["transient"] = 0.0
    base.write_text(tomli_w.dumps(data))
    camp = tmp_path / "c.toml"
    camp.write_text('base = "base.toml"\ncontrollers = ["AC"]\n[set]\n"plant.actual.inertia_with_mass" = true\n'
                    '[[axis]]\npath = "plant.actual.m_top"\nvalues = [720.0, 880.0]\n')
    runs = expand(load_campaign(camp))
    for run in runs:
        m = run.scenario.plant.top.mass
        np.testing.assert_allclose(run.scenario.plant.top.inertia, np.diag([450.0, 450.0, 600.0]) * m / 800.0,
                                   rtol=1e-15)
    assert sorted(r.scenario.plant.top.mass for r in runs) == [720.0, 880.0]


def test_a_payload_range_is_refused_with_an_inertia_that_follows_the_mass():
    """The range's certificate holds the inertia fixed: with inertia_with_mass it would not be the swept body's."""
    data = _data(inertia_with_mass=True)
    data["plant"]["m_top_range"] = [720.0, 880.0]
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert err.value.field == "plant.m_top_range" and "inertia_with_mass" in str(err.value)
