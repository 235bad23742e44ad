"""The two shipped tracking scenarios, `simulator` and `paper-planned`: they load with the task their opening
comments state, `stewart list` shows them, a short run of each controller completes, the simulator platform's
geometry is the one its file states, and its legs stay inside their stroke over the whole reference (checked
with an independent inverse kinematics, not a run). The list's descriptions: test_shipped.py."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from stewart.cli import app
from stewart.kinematics import leg_lengths
from stewart.platform.toml_file import platform_to_dict
from stewart.simulation import load_scenario, simulate

runner = CliRunner()

#: The simulator's stated numbers: joint circles [m], stroke about its mid length [m], the moving mass [kg].
BASE_RADIUS, TOP_RADIUS, HALF_STROKE, MOVING_MASS = 1.5, 1.0, 0.35, 800.0
#: The simulator's motion: a 0.5 Hz heave of 0.1 m and a 0.2 Hz pitch (about y, gamma) of 5 deg.
HEAVE, HEAVE_HZ, PITCH, PITCH_HZ = 0.1, 0.5, np.deg2rad(5.0), 0.2
#: `paper`'s start and set point [m, rad], and the planned move's length [s].
PAPER_Q0 = np.array([0.6, 0.4, 1.2, 0.4, 1.0, 0.0])
PAPER_QD = np.array([0.3, 0.2, 0.6, 0.2, 0.5, 1.0])
MOVE = 4.0


@pytest.fixture(scope="module")
def simulator():
    return load_scenario("simulator")


@pytest.fixture(scope="module")
def planned():
    return load_scenario("paper-planned")


def _independent_leg_lengths(platform, q):
    """|p + R a_i - b_i| per leg, shape (n, 6) [m], for poses q (n, 6): p = (X, Y, h0 + Z) and
    R = Ry(gamma) Rx(beta) Rz(delta) (docs/model.md) by scipy's intrinsic y-x-z Euler angles."""
    rot = Rotation.from_euler("YXZ", np.column_stack([q[:, 4], q[:, 3], q[:, 5]])).as_matrix()  # (n, 3, 3)
    p = q[:, :3] + np.array([0.0, 0.0, platform.home_height])
    tops = p[:, None, :] + np.einsum("njk,ik->nij", rot, platform.top_points)  # (n, 6, 3)
    return np.linalg.norm(tops - platform.base_points[None], axis=2)


def test_the_simulator_platform_has_its_stated_geometry_masses_and_stroke(simulator):
    p = simulator.plant
    np.testing.assert_allclose(np.linalg.norm(p.base_points[:, :2], axis=1), BASE_RADIUS, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(p.top_points[:, :2], axis=1), TOP_RADIUS, rtol=0, atol=1e-9)
    assert np.all(p.base_points[:, 2] == 0.0) and np.all(p.top_points[:, 2] == 0.0)
    assert p.top.mass == MOVING_MASS and p.force_limit == simulator.force_limit == 2e4
    low, high = simulator.stroke
    home = _independent_leg_lengths(p, np.zeros((1, 6)))[0]
    assert high - low == pytest.approx(2 * HALF_STROKE, abs=1e-12)
    assert abs((low + high) / 2 - home.mean()) < 1e-3  # the mid length is the home leg length (1.62538 m)
    assert 30.0 < p.lower_leg.mass + p.upper_leg.mass < 120.0  # a leg of an actuator's mass, not a massless strut
    assert simulator.m_top_range == pytest.approx((0.9 * MOVING_MASS, 1.1 * MOVING_MASS), rel=1e-12)


def test_the_simulator_reference_is_the_stated_heave_and_pitch_from_rest(simulator):
    t = np.linspace(0.0, simulator.duration, 2001)
    qd, qd_dot, _ = simulator.reference.evaluate(t)
    heave = -HEAVE * np.cos(2 * np.pi * HEAVE_HZ * t)  # starts at rest at the bottom of each sine
    pitch = -PITCH * np.cos(2 * np.pi * PITCH_HZ * t)
    expected = np.zeros((t.size, 6))
    expected[:, 2], expected[:, 4] = heave, pitch
    np.testing.assert_allclose(qd, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(simulator.q0, qd[0], rtol=0, atol=0)
    assert np.all(simulator.qdot0 == 0.0) and np.abs(qd_dot[0]).max() < 1e-15
    assert simulator.control_period == 1e-3
    assert {c.name: (c.type, c.params["feedforward"]) for c in simulator.controllers} == {
        "TCAC": ("tcac", "reference"),
        "AC": ("ac", "reference"),
    }


def test_the_simulator_legs_stay_inside_their_stroke_over_the_whole_reference(simulator):
    """Every 1 ms over the 10 s (the heave's and the pitch's common period), by inverse kinematics
    written out here, and the package's leg lengths agree with it."""
    t = np.arange(0.0, simulator.duration + 1e-9, 1e-3)
    qd = simulator.reference.evaluate(t)[0]
    lengths = _independent_leg_lengths(simulator.plant, qd)
    for k in range(0, t.size, 997):
        np.testing.assert_allclose(leg_lengths(simulator.plant, qd[k]), lengths[k], rtol=0, atol=1e-12)
    low, high = simulator.stroke
    assert low + 0.1 < lengths.min() and lengths.max() < high - 0.1  # 0.15 m of margin at either end


def test_paper_planned_is_papers_plant_impulse_and_pose_reached_by_a_smooth_move(planned):
    paper = load_scenario("paper")
    assert platform_to_dict(planned.plant) == platform_to_dict(paper.plant) and planned.force_limit == paper.force_limit
    assert [(d.start, d.stop, list(d.force)) for d in planned.disturbances] == [(5.0, 5.01, [5e4] * 6)]
    assert [(d.stop - d.start, list(d.force)) for d in paper.disturbances] == [(pytest.approx(0.01), [5e4] * 6)]
    assert planned.m_top_range == pytest.approx((0.9 * 1216.9, 1.1 * 1216.9), rel=1e-12)
    np.testing.assert_array_equal(planned.q0, PAPER_Q0)
    assert np.all(planned.qdot0 == 0.0)
    t = np.linspace(0.0, planned.duration, 7001)
    qd, qd_dot, _ = planned.reference.evaluate(t)
    x = np.clip(t / MOVE, 0.0, 1.0)
    s = 10 * x**3 - 15 * x**4 + 6 * x**5  # the quintic smoothstep, written out
    np.testing.assert_allclose(qd, PAPER_Q0 + s[:, None] * (PAPER_QD - PAPER_Q0), rtol=0, atol=1e-6)
    assert np.abs(qd_dot[0]).max() < 1e-4 and np.abs(qd_dot[t >= MOVE + 0.1]).max() < 1e-4  # at rest, then held
    assert {c.name: c.params["feedforward"] for c in planned.controllers} == {"TCAC": "reference", "AC": "reference"}


# the error a short run may reach [m, rad]: the simulator's estimate starts at the plant's masses; paper-planned's
# at phi_min (1000 kg for 1216.9 kg), as `paper`'s, so the platform sags a little before the estimate catches up
@pytest.mark.parametrize("name, error", [("simulator", 1e-4), ("paper-planned", 5e-3)])
@pytest.mark.parametrize("controller", ["TCAC", "AC"])
def test_a_short_run_completes_on_the_analytic_plant(name, error, controller):
    sc = load_scenario(name)
    short = replace(sc, duration=0.05)
    res = simulate(short, controller)
    assert res.status == "completed"
    n = round(short.duration / short.control_period)
    assert res.table["t"].size in (n, n + 1) and res.table["t"][-1] == pytest.approx(short.duration, abs=sc.control_period)
    tau = np.column_stack([res.table[f"tau_cmd_{i}"] for i in range(1, 7)])
    assert np.abs(tau).max() < sc.force_limit
    e = np.column_stack([res.table[f"e_{a}"] for a in ("X", "Y", "Z", "beta", "gamma", "delta")])
    assert np.abs(e).max() < error  # it starts on the reference and stays near it


def test_stewart_list_shows_both():
    res = runner.invoke(app, ["list"], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    names = {line.split(None, 1)[0] for line in res.output.splitlines() if line.strip()}
    assert {"simulator", "paper-planned"} <= names


@pytest.fixture(scope="module")
def simulator_certificate(simulator):
    """AC's tracking certificate on `simulator` at a smaller leaf budget than the CLI's (a looser bound, the same
    links; about 13 s of CPU)."""
    from stewart.certify import certify_scenario

    return certify_scenario(simulator, "AC", max_leaves=32, mass_leaves=8, xi_leaves=8)


@pytest.mark.slow
@pytest.mark.parametrize("m_top", [720.0, 880.0], ids=["light", "heavy"])  # the range's ends
def test_simulator_continuous_loop_is_certified_and_a_near_continuous_run_stays_in_its_tube(
    simulator, simulator_certificate, m_top
):
    """The continuous-time loop (23) is certified along the whole 10 s path for the payload range; the 1 ms
    sampled-data loop is not (the verdict names the sampled-data link). Runs at a 20 us hold (near the continuous
    loop, an estimate, not a proof) over the first 3 s at both ends of the payload range stay inside the tube
    |e_i| <= r_i and under the force bound; the bound is not vacuous (the run's force is over a third of it)."""
    env = simulator_certificate
    assert env.continuous_certified and not env.certified
    assert env.failed_link.name == "sampled-data tube over [0, duration]"
    # why: the update's overshoot alone takes more than the kept dissipation at Gamma = 2e4 and 1 ms
    assert env.decay.overshoot >= 1 and "that bound alone exceeds the dissipation on any tube" in env.failed_link.text
    assert np.all(np.isfinite(env.radius)) and env.force_bound < simulator.force_limit
    plant = simulator.plant.with_masses(m_top=m_top)
    run = simulate(replace(simulator, plant=plant, duration=3.0, control_period=2e-5), "AC")
    assert run.status == "completed", run.message
    e = np.column_stack([run.table[f"e_{a}"] for a in ("X", "Y", "Z", "beta", "gamma", "delta")])
    tau = np.column_stack([run.table[f"tau_cmd_{i}"] for i in range(1, 7)])
    assert np.all(np.abs(e).max(axis=0) <= env.radius)
    assert np.abs(tau).max() <= env.force_bound
    assert np.abs(tau).max() > env.force_bound / 3


@pytest.mark.slow
def test_the_reports_tightness_section_gives_the_monte_carlos_own_numbers(simulator, simulator_certificate, tmp_path,
                                                                          monkeypatch):
    """The report's Monte Carlo (stewart.reproduce.tightness) on `simulator`'s AC certificate (the fixture's, in place
    of a second proof), 2 draws on the analytic plant (MuJoCo's runs go through the same code): the row holds the
    numbers measure_tightness wrote, the largest commanded force is that of the two draws simulated again here, and
    the figure is there."""
    import json

    import stewart.certify.envelope as envelope
    from stewart.reproduce.certified import CertifyBudget
    from stewart.reproduce.document import to_markdown
    from stewart.reproduce.tightness import run_tightness, steps, tightness_numbers, tightness_section

    monkeypatch.setattr(envelope, "certify_scenario", lambda sc, name, **kw: simulator_certificate)
    only_ac = replace(simulator, controllers=tuple(c for c in simulator.controllers if c.name == "AC"))
    said = []
    run_tightness({"simulator": only_ac}, tmp_path, 2, CertifyBudget(), workers=1, engines=("analytic",),
                  progress=lambda text, advance: said.append((text, advance)))
    assert [a for _, a in said] == [0, 1, 1] and sum(a for _, a in said) == steps({"simulator": only_ac}) == 2
    assert "proving AC's certificate" in said[0][0] and "2 draws on 1 plant(s)" in said[1][0]
    assert (tmp_path / "fig_tightness_simulator.png").is_file()
    written = json.loads((tmp_path / "tightness" / "simulator" / "AC.json").read_text())
    n = tightness_numbers(tmp_path, 2)
    text = to_markdown(tightness_section(n))
    X = float(simulator_certificate.force_bound)
    assert written["loop"] == "continuous-time" and "continuous-time closed loop (23) alone" in text
    from stewart.campaign.tightness import draw_runs, drawn_scenario

    again = [simulate(drawn_scenario(only_ac, d), "AC") for d in draw_runs(only_ac, 2, 0)]
    peak = max(float(np.max([np.abs(r.table[f"tau_cmd_{i}"]).max() for i in range(1, 7)])) for r in again)
    assert [p["engine"] for p in written["plants"]] == ["analytic"]
    for plant in written["plants"]:
        seen = plant["force_seen"]
        assert seen == pytest.approx(peak, rel=1e-12)
        assert plant["force_ratio"] == pytest.approx(X / seen, rel=1e-12)
        z = written["radius"][2] / plant["error_seen"][2]
        row = f"| AC | {plant['engine']} | 2/2 | 0 | {X:.6g} | {seen:.6g} | {X / seen:.3g} | Z: "
        assert row in text and f"= {z:.3g} |" in text
    assert "No run left its certificate." in text
    assert "Not run in this reproduction" in to_markdown(tightness_section(tightness_numbers(tmp_path / "none", 0)))


@pytest.mark.slow
def test_the_legs_link_states_the_range_over_the_whole_path(simulator, simulator_certificate):
    """The link's leg-length range is over every window of the path, not the last one: it holds the leg lengths of
    the reference at every sample (scipy's rotation, not stewart's), with the tube's room on both sides."""
    import re

    link = next(link for link in simulator_certificate.links if link.name == "legs inside their stroke")
    lo, hi = (float(x) for x in re.search(r"proven within \[([0-9.e+-]+), ([0-9.e+-]+)\] m", link.text).groups())
    t = np.arange(0.0, simulator.duration + 1e-9, 0.01)
    L = _independent_leg_lengths(simulator.plant, simulator.reference.evaluate(t)[0])
    assert lo < L.min() and L.max() < hi
    assert hi - lo < 1.5 * (L.max() - L.min())  # the path's span plus a tube of millimetres, not a wider box
