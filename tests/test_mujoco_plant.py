"""The MuJoCo plant: the same platform as an independent multibody simulation, cross-checked
against the analytic model (issue 5; docs/mujoco.md)."""

import json
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import PRESET_FACTORIES, random_poses

import stewart as st
from stewart.dynamics.spin import spin_inertia, universal_joint_axes
from stewart.errors import ValidationError
from stewart.mujoco_plant import MujocoPlant, build_mjcf, euler_to_quat, pose_to_qpos, quat_to_euler
from stewart.mujoco_plant.plant import acceleration_check, spin_bias
from stewart.simulation import AXES, load_scenario, scenario_from_dict, simulate

SCENARIOS = Path(__file__).parents[1] / "scenarios"
TC = 5e-4


@pytest.fixture(scope="module", params=sorted(PRESET_FACTORIES))
def plant(request):
    return MujocoPlant(PRESET_FACTORIES[request.param](), TC, 1)


@pytest.fixture(scope="module")
def mw_plant():
    return MujocoPlant(st.presets.mathworks(), TC, 1)


def _holding(platform, q):
    return np.linalg.solve(st.jacobian(platform, q).T, st.gravity(platform, q))


def _random_state(platform, rng, vel=0.5, dtau=2e4):
    q = rng.uniform(-0.3, 0.3, 6)
    qdot = rng.uniform(-vel, vel, 6)
    return q, qdot, _holding(platform, q) + rng.uniform(-dtau, dtau, 6)


# -- the MJCF model --------------------------------------------------------------------------
def test_mjcf_is_generated_from_the_platform(plant):
    p, m = plant.platform, plant.model
    assert (m.nq, m.nv, m.nu, m.neq) == (25, 24, 6, 6)
    # masses only from <inertial>: the platform and 6 x (lower, upper), nothing else; the 14 geoms
    # are visual only, with no contact and no mass (tests/test_mujoco_visuals.py)
    assert m.ngeom == 14 and not np.any(m.geom_contype) and not np.any(m.geom_conaffinity)
    np.testing.assert_allclose(sorted(m.body_mass[1:]), sorted([p.top.mass] + 6 * [p.lower_leg.mass, p.upper_leg.mass]),
                               rtol=1e-15)
    assert m.body_subtreemass[0] == pytest.approx(p.total_mass, rel=1e-14)
    # contacts off, no control clipping, site-based connects tied to the timestep
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not np.any(m.actuator_ctrllimited) and not np.any(m.actuator_forcelimited)
    assert np.all(m.eq_type == mujoco.mjtEq.mjEQ_CONNECT)
    assert np.all(m.eq_objtype == mujoco.mjtObj.mjOBJ_SITE)
    np.testing.assert_allclose(m.eq_solref, [[2 * TC, 1.0]] * 6, rtol=1e-15)
    np.testing.assert_allclose(m.eq_solimp[:, :2], 0.9999, rtol=1e-15)
    # one motor per slide, in leg order
    slides = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"leg{i}_slide") for i in range(1, 7)]
    assert list(m.actuator_trnid[:, 0]) == slides
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)


def test_mjcf_follows_a_changed_platform():
    """Nothing is per preset: other masses and another geometry flow into the model."""
    p = st.presets.liu_6_3(a=1.5, b=0.7, d=3.0).with_masses(m_top=900.0, m_upper=40.0)
    m = mujoco.MjModel.from_xml_string(build_mjcf(p, 1e-4))
    assert m.body_subtreemass[0] == pytest.approx(p.total_mass, rel=1e-14)
    d = mujoco.MjData(m)
    d.qpos[:] = pose_to_qpos(p, np.zeros(6))
    mujoco.mj_kinematics(m, d)
    sites = lambda pre: np.array([d.site(f"{pre}{i}").xpos for i in range(1, 7)])  # noqa: E731
    np.testing.assert_allclose(sites("base"), p.base_points, rtol=0, atol=1e-15)
    np.testing.assert_allclose(sites("tip"), p.home_position + p.top_points, rtol=0, atol=1e-14)


def test_universal_joints_use_the_spin_module_mounting(plant):
    """First hinge axis = universal_joint_axes (fixed in the base), second perpendicular to it and
    to the leg, at home and at random poses; and the legs' spin about their axis carries exactly
    the kinetic energy stewart.dynamics.spin says the model neglects."""
    p, m, d = plant.platform, plant.model, plant.data
    a1 = universal_joint_axes(p)
    u1 = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"leg{i}_u1") for i in range(1, 7)]
    u2 = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"leg{i}_u2") for i in range(1, 7)]
    lower = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"leg{i}_lower") for i in range(1, 7)]
    rng = np.random.default_rng(11)
    I_axial = p.lower_leg.inertia_axial + p.upper_leg.inertia_axial
    for k in range(10):
        q = np.zeros(6) if k == 0 else rng.uniform(-0.3, 0.3, 6)
        qdot = rng.uniform(-1, 1, 6)
        plant.set_state(q, qdot)
        u = st.leg_unit_vectors(p, q)
        np.testing.assert_allclose(d.xaxis[u1], a1, rtol=0, atol=1e-14)
        np.testing.assert_allclose(np.sum(d.xaxis[u2] * a1, axis=1), 0, atol=1e-14)
        np.testing.assert_allclose(np.sum(d.xaxis[u2] * u, axis=1), 0, atol=1e-14)
        spin = []
        for b in lower:
            v = np.empty(6)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, v, 0)
            spin.append(v[:3])
        w = np.sum(np.array(spin) * u, axis=1)
        energy = qdot @ spin_inertia(p, q) @ qdot
        assert I_axial * np.sum(w * w) == pytest.approx(energy, rel=1e-10, abs=1e-14 * I_axial)


# -- the state mapping -----------------------------------------------------------------------
def test_euler_round_trip_through_mujoco_quaternion():
    """q -> our quaternion -> MuJoCo (its own quat -> matrix) -> Euler, exact to 1e-12."""
    p = st.presets.mathworks()
    m = mujoco.MjModel.from_xml_string(build_mjcf(p, TC))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    theta = np.column_stack([rng.uniform(-1.5, 1.5, 500), rng.uniform(-np.pi, np.pi, 500),
                             rng.uniform(-np.pi, np.pi, 500)])
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")
    worst_R = worst_theta = 0.0
    for th in theta:
        q = np.concatenate([rng.uniform(-0.3, 0.3, 3), th])
        d.qpos[:] = pose_to_qpos(p, q)
        mujoco.mj_kinematics(m, d)
        worst_R = max(worst_R, np.abs(d.xmat[body].reshape(3, 3) - st.kinematics.rotation(th)).max())
        back = quat_to_euler(d.xquat[body])  # MuJoCo's normalised quaternion, w first
        worst_theta = max(worst_theta, np.abs(back - th).max())
        np.testing.assert_allclose(d.xpos[body], q[:3] + p.home_position, rtol=0, atol=1e-15)
    assert worst_R <= 1e-15 * 4
    assert worst_theta <= 1e-12
    # the w-first order and the sign convention: a pure twist delta about z
    np.testing.assert_allclose(euler_to_quat([0, 0, 0.5]), [np.cos(0.25), 0, 0, np.sin(0.25)], rtol=0, atol=1e-16)
    # the branch is picked next to a reference
    np.testing.assert_allclose(quat_to_euler(euler_to_quat([0.1, 3.0, -3.0]), reference=[0.1, 3.5, -3.5]),
                               [0.1, 3.0, -3.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(quat_to_euler(euler_to_quat([0.1, 3.0, 3.5])), [0.1, 3.0, 3.5 - 2 * np.pi],
                               rtol=0, atol=1e-12)


def test_assembled_state_is_consistent(plant):
    """Legs assembled by inverse kinematics: the gap is ~1e-15 m at the start, the leg joint
    velocities solve the constraint-Jacobian equations, and (q, q') read back exactly."""
    p, m, d = plant.platform, plant.model, plant.data
    rng = np.random.default_rng(7)
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")
    for q in random_poses(25, seed=8):
        qdot = rng.uniform(-1, 1, 6)
        plant.set_state(q, qdot)
        assert plant.constraint_violation() <= 1e-12
        assert np.abs(d.efc_pos[:18]).max() <= 1e-12  # MuJoCo's own connect residuals
        Jc = plant.constraint_jacobian()
        np.testing.assert_allclose(Jc, d.efc_J.reshape(d.nefc, m.nv)[:18], rtol=0, atol=1e-14)
        assert np.abs(Jc @ d.qvel).max() <= 1e-12 * np.abs(d.qvel).max()
        q2, qdot2 = plant.state()
        np.testing.assert_allclose(q2, q, rtol=0, atol=1e-14)
        np.testing.assert_allclose(qdot2, qdot, rtol=0, atol=1e-13)
        x = np.empty(12)
        plant.read_state_into(x)
        np.testing.assert_allclose(x, np.concatenate([q, qdot]), rtol=0, atol=1e-13)
        # free-joint angular velocity is in the body frame: MuJoCo's world-frame omega is E theta'
        v = np.empty(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, v, 0)
        np.testing.assert_allclose(v[:3], st.kinematics.euler_rate_matrix(q[3:]) @ qdot[3:], rtol=0, atol=1e-13)
        np.testing.assert_allclose(v[3:], qdot[:3], rtol=0, atol=1e-13)
        # the slides sit at the inverse-kinematics leg lengths
        np.testing.assert_allclose(d.qpos[9::3], st.leg_lengths(p, q) - p.home_leg_lengths, rtol=0, atol=1e-14)


def test_assembly_refuses_an_unreachable_gap(mw_plant):
    with pytest.raises(RuntimeError, match="gap"):
        mw_plant.set_state(np.zeros(6), np.zeros(6), tol=-1.0)


# -- static check ----------------------------------------------------------------------------
def test_holding_forces_match_analytic(plant):
    """mj_inverse at rest, split by least squares into actuator and constraint forces, equals
    J^-T G at home and at 20 random poses (measured: about 1e-14)."""
    p = plant.platform
    poses = np.vstack([np.zeros(6), random_poses(20, seed=21)])
    worst = 0.0
    for q in poses:
        tau = plant.holding_forces(q)
        ref = _holding(p, q)
        worst = max(worst, np.abs(tau - ref).max() / np.abs(ref).max())
    assert worst <= 1e-6  # acceptance; the measured value is near rounding
    assert worst <= 1e-12


def test_holding_forces_hold_the_platform_briefly(mw_plant):
    """Open loop, kept short (compressed legs have negative stiffness): 20 ms at the holding
    forces leave the platform where it was."""
    q0 = np.array([0.05, -0.03, 0.1, 0.05, -0.05, 0.1])
    tau = mw_plant.holding_forces(q0)
    mw_plant.set_state(q0, np.zeros(6))
    for _ in range(40):
        mw_plant.advance(tau)
    q, qdot = mw_plant.state()
    assert np.abs(q - q0).max() <= 1e-9
    assert np.abs(qdot).max() <= 1e-7
    # a 1 % heavier push does move it: the check has teeth
    mw_plant.set_state(q0, np.zeros(6))
    for _ in range(40):
        mw_plant.advance(1.01 * tau)
    assert np.abs(mw_plant.state()[0] - q0).max() > 1e-5


# -- dynamic check ---------------------------------------------------------------------------
def test_exact_constrained_acceleration_is_our_model_plus_leg_spin(plant):
    """The hard-constraint acceleration rebuilt from MuJoCo's M, bias and constraint Jacobian
    is our model with the neglected spin added back ((M + Delta M) a = F - h_spin), to rounding."""
    p = plant.platform
    rng = np.random.default_rng(31)
    for _ in range(10):
        q, qdot, tau = _random_state(p, rng, vel=1.0)
        plant.set_state(q, qdot)
        a_exact = plant.exact_task_acceleration(tau)
        F = st.jacobian(p, q).T @ tau - st.dynamics.bias_forces(p, q, qdot) - st.gravity(p, q)
        a_spin = np.linalg.solve(st.mass_matrix(p, q) + spin_inertia(p, q), F - spin_bias(p, q, qdot))
        assert np.abs(a_exact - a_spin).max() <= 1e-11 * np.abs(a_spin).max()
        a_model = st.forward_dynamics(p, q, qdot, tau)
        assert np.abs(a_exact - a_model).max() > 1e-3 * np.abs(a_exact - a_spin).max()  # spin is visible


@pytest.mark.slow
def test_dynamic_acceleration_within_derived_bound(plant):
    """At 50 random (q, q', tau): MuJoCo's platform acceleration, as q'', is within the bound of
    docs/mujoco.md (soft constraints + neglected spin) of our forward dynamics, and that bound is
    below 1 % of ||q''||_M, as required. Measured (M norm, relative): errors <= 7.8e-5 (mathworks),
    9.4e-5 (liu-6-3); bounds <= 4.1e-4 and 1.6e-3."""
    p = plant.platform
    rng = np.random.default_rng(41)
    rel_err, rel_bound = [], []
    for _ in range(50):
        q, qdot, tau = _random_state(p, rng)
        c = acceleration_check(plant, q, qdot, tau)
        assert c.error <= c.bound
        assert c.exact_error <= c.bound_spin  # the spin part alone, against MuJoCo's exact acceleration
        rel_err.append(c.rel_error)
        rel_bound.append(c.rel_bound)
    assert max(rel_bound) <= 1e-2
    assert max(rel_err) <= 2e-4
    assert min(rel_err) > 1e-6  # MuJoCo's soft constraints do show: not comparing a thing with itself


def test_soft_constraint_error_scales_with_impedance():
    """The soft-constraint part is (1 - d)-proportional (measured: 5e-3, 5e-4, 5e-5 for d = 0.99, 0.999,
    0.9999): the comparison resolves MuJoCo's own approximation."""
    p = st.presets.mathworks()
    rng = np.random.default_rng(51)
    q, qdot, tau = _random_state(p, rng)
    errs = []
    for dd in (0.99, 0.999, 0.9999):
        pl = MujocoPlant(p, TC, 1, solimp_d=dd)
        pl.set_state(q, qdot)
        a_mj, a_ex = pl.task_acceleration(tau), pl.exact_task_acceleration(tau)
        errs.append(np.abs(a_mj - a_ex).max() / np.abs(a_ex).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    np.testing.assert_allclose(ratios, 10.0, rtol=0.05)


# -- the closed loop -------------------------------------------------------------------------
def _errors(res):
    return np.column_stack([res.table[f"e_{a}"] for a in AXES])


@pytest.fixture(scope="module")
def paper_1s():
    return replace(load_scenario(SCENARIOS / "paper.toml"), duration=1.0)


@pytest.mark.parametrize("name", ["TCAC", "AC"])
def test_closed_loop_paper_agrees_on_both_plants(paper_1s, name):
    """Acceptance: on `paper`, the error histories on the analytic and MuJoCo plants agree within
    2 % of the initial error at every row up to 1 s (measured: about 4e-7 of it)."""
    ana = simulate(paper_1s, name)
    mj = simulate(replace(paper_1s, engine="mujoco"), name)
    assert ana.status == mj.status == "completed"
    assert mj.rows == ana.rows == 2001
    np.testing.assert_array_equal(mj.table["t"], ana.table["t"])
    e0 = np.abs(_errors(ana)[0]).max()
    gap = np.abs(_errors(mj) - _errors(ana)).max(axis=1)
    assert gap.max() <= 0.02 * e0
    assert gap.max() <= 1e-5 * e0  # what we measure, with a margin of about 25x
    assert 0 < mj.meta["worst_constraint_violation"] <= 1e-6
    assert mj.meta["engine"] == "mujoco" and mj.meta["mujoco_bad_qacc_warnings"] == 0
    assert abs(mj.table["tau_1"] - ana.table["tau_1"]).max() <= 1e-3 * abs(ana.table["tau_1"]).max()


def test_disturbance_edges_inside_an_interval_are_honoured(paper_1s):
    """A disturbance whose edges fall inside control intervals: MuJoCo's steps are cut there too,
    so the two plants still agree; applied over whole intervals they would not."""
    base = replace(paper_1s, duration=0.03, disturbances=())
    from stewart.simulation.scenario import Disturbance
    dist = (Disturbance(0.01025, 0.02015, np.full(6, 5e4)),)
    sc = replace(base, disturbances=dist)
    ana = simulate(sc, "TCAC")
    mj = simulate(replace(sc, engine="mujoco"), "TCAC")
    sloppy = simulate(replace(base, disturbances=(Disturbance(0.0100, 0.0205, np.full(6, 5e4)),)), "TCAC")
    gap = np.abs(_errors(mj) - _errors(ana)).max()
    assert gap <= 1e-7  # measured 1.9e-8, the same as without the disturbance
    assert np.abs(_errors(sloppy) - _errors(ana)).max() > 1e4 * gap  # measured 1.2e-3


def test_scenario_engine_key_and_summary(tmp_path):
    text = (SCENARIOS / "paper.toml").read_text()
    text = text.replace('preset = "mathworks"', 'preset = "mathworks"\nengine = "mujoco"')
    text = text.replace("duration = 4.0", "duration = 0.02").replace("start = 2.0", "start = 0.01")
    text = text.replace("stop = 2.01", "stop = 0.01025")  # an edge inside a control interval
    path = tmp_path / "paper-mujoco.toml"
    path.write_text(text)
    sc = load_scenario(path)
    assert sc.engine == "mujoco"
    res = simulate(sc, "AC")
    assert res.status == "completed" and res.rows == 41
    assert 0 < res.meta["worst_constraint_violation"] < 1e-6
    with pytest.raises(ValidationError, match="engine"):
        scenario_from_dict({"plant": {"preset": "mathworks", "engine": "bullet"},
                            "task": {"q0": [0] * 6, "qd": [0] * 6, "duration": 0.01, "control_period": 5e-4},
                            "controller": [{"name": "PD", "type": "pd", "KP": 1e5, "KD": 1e4}]})


@pytest.mark.slow
def test_cli_plant_option(tmp_path):
    from conftest import CachedCliRunner

    from stewart.cli import app
    text = (SCENARIOS / "paper.toml").read_text().replace("duration = 4.0", "duration = 0.01")
    text = text.replace("start = 2.0", "start = 0.005").replace("stop = 2.01", "stop = 0.006")
    path = tmp_path / "short.toml"
    path.write_text(text)
    out = tmp_path / "res"
    res = CachedCliRunner().invoke(app, ["run", str(path), "--out", str(out), "--plant", "mujoco", "--controller", "TCAC"],
                                   env={"COLUMNS": "160"})
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["engine"] == "mujoco"
    assert 0 < summary["runs"]["TCAC"]["worst_constraint_violation"] < 1e-6
    bad = CachedCliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "x"), "--plant", "ode"])
    assert bad.exit_code == 2 and "--plant" in bad.output


@pytest.mark.parametrize("case", ["stroke", "stop"])
def test_mujoco_driver_ends_runs_like_the_analytic_one(paper_1s, case):
    """The statuses of the other drivers: a leg reaching its stroke (stroke_limit, with the offending
    row recorded) and the stop condition (a stop row's force is NaN), at the same row."""
    if case == "stroke":
        sc = replace(paper_1s, plant=replace(paper_1s.plant, stroke=(2.85, 6.0)))  # leg 1 reaches 2.817 m
    else:
        sc = replace(paper_1s, stop_error=0.3)  # stops at once: |e(0)| = 1
    ana = simulate(sc, "TCAC")
    mj = simulate(replace(sc, engine="mujoco"), "TCAC")
    assert mj.status == ana.status == ("stroke_limit" if case == "stroke" else "stopped")
    assert mj.rows == ana.rows and mj.rows == (1 if case == "stop" else mj.rows) and mj.rows < sc.n_steps
    if case == "stroke":
        assert mj.rows > 400  # 486: the run goes a good way first
    assert np.all(np.isnan(mj.table["tau_1"][-1])) and np.all(np.isnan(ana.table["tau_1"][-1]))
    np.testing.assert_allclose(_errors(mj)[:-1], _errors(ana)[:-1], rtol=0, atol=1e-6)


# -- what MuJoCo needs of a platform (refused before a model is built or a run starts) ----------
def test_mjcf_escapes_the_platform_name():
    """The writer is safe on its own: a name with quotes, angle brackets and ampersands (which the
    Platform's own name rule would refuse) ends up in the model name verbatim, not in the markup."""
    import xml.etree.ElementTree as ET
    p = st.presets.mathworks()
    nasty = 'x" /><body name="evil"/><x a="&amp;<\'&>'
    object.__setattr__(p, "name", nasty)  # bypass the Platform's check: the writer must not rely on it
    xml = build_mjcf(p, TC)
    root = ET.fromstring(xml)
    assert root.get("model") == f"stewart-{nasty}"
    assert len(root.findall(".//body")) == 13  # the platform and 12 leg bodies: nothing injected
    m = mujoco.MjModel.from_xml_string(xml)
    assert (m.nbody, m.nq) == (14, 25)


def test_mujoco_constants_are_mujocos():
    from stewart.mujoco_plant import MJ_MAXVAL, MJ_MINVAL
    assert MJ_MINVAL == mujoco.mjMINVAL and MJ_MAXVAL == mujoco.mjMAXVAL


def _leg(p, which, **kw):
    return replace(p, **{which: replace(getattr(p, which), **kw)})


_REFUSED = {
    "lower_leg.mass = 0": (lambda p: p.with_masses(m_lower=0.0), "lower_leg.mass"),
    "lower_leg.mass = 1e-300": (lambda p: p.with_masses(m_lower=1e-300), "lower_leg.mass"),
    "upper_leg.mass = 0": (lambda p: p.with_masses(m_upper=0.0), "upper_leg.mass"),
    "upper axial inertia 0": (lambda p: _leg(p, "upper_leg", inertia_axial=0.0), "upper_leg.inertia_axial"),
    "lower inertias 1e-16": (lambda p: _leg(p, "lower_leg", inertia_transverse=1e-16, inertia_axial=1e-16),
                             "lower_leg.inertia_transverse"),
    "top inertia 1e-16": (lambda p: replace(p, top=st.RigidBody(p.top.mass, np.eye(3) * 1e-16)), "top.inertia"),
    "top 1e5 x the upper leg": (lambda p: p.with_masses(m_upper=p.top.mass / 1e5), "upper_leg.mass"),
    "force limit 2e10 N": (lambda p: replace(p, force_limit=2e10), "force_limit"),
}


@pytest.mark.parametrize("case", sorted(_REFUSED))
def test_mujoco_refuses_a_platform_it_cannot_simulate(case):
    """Each of these is a valid Platform; MuJoCo's compiler refuses the first six, and simulates
    the last two wrongly (soft joints that give way; forces above mjMAXVAL zeroed). The plant
    refuses them all with a ValidationError naming the field, the value and the MuJoCo rule."""
    from stewart.mujoco_plant import check_platform_for_mujoco
    make, field = _REFUSED[case]
    p = make(st.presets.mathworks())
    with pytest.raises(ValidationError, match="MuJoCo") as err:
        check_platform_for_mujoco(p)
    assert err.value.field == field
    with pytest.raises(ValidationError, match="MuJoCo") as err:
        MujocoPlant(p, TC)
    assert err.value.field == field and str(err.value).startswith(f"{field} = ")


def test_mujoco_accepts_the_smallest_values_it_can_compile():
    from stewart.mujoco_plant import MJ_MINVAL, check_platform_for_mujoco
    p = _leg(st.presets.mathworks().with_masses(m_lower=MJ_MINVAL), "upper_leg", inertia_axial=MJ_MINVAL)
    check_platform_for_mujoco(p)
    plant = MujocoPlant(p, TC)
    assert plant.model.body_mass[2] == MJ_MINVAL
    with pytest.raises(ValidationError, match="task.force_limit"):
        check_platform_for_mujoco(p, force_limit=1e11)


def test_mass_ratio_limit_keeps_mujocos_acceleration_close():
    """The rule behind upper_leg.mass: at the largest accepted ratio MuJoCo's acceleration is
    within 1 % of ours; 30 times beyond it, it is not (the soft joints give way)."""
    from stewart.mujoco_plant import MAX_TOP_TO_UPPER_MASS_RATIO, check_platform_for_mujoco
    base = st.presets.mathworks()
    rng = np.random.default_rng(7)
    q, qdot = rng.uniform(-0.2, 0.2, 6), rng.uniform(-0.3, 0.3, 6)
    errors = []
    for factor in (1.0, 30.0):
        p = base.with_masses(m_upper=base.top.mass / (factor * MAX_TOP_TO_UPPER_MASS_RATIO))
        plant = MujocoPlant(p, TC) if factor == 1.0 else _unchecked_plant(p)
        tau = plant.holding_forces(q) + rng.uniform(-1e3, 1e3, 6)
        errors.append(acceleration_check(plant, q, qdot, tau).rel_error)
    check_platform_for_mujoco(base.with_masses(m_upper=base.top.mass / MAX_TOP_TO_UPPER_MASS_RATIO))
    assert errors[0] < 1e-2 < errors[1]


def _unchecked_plant(p):
    from unittest import mock
    with mock.patch("stewart.mujoco_plant.plant.check_platform_for_mujoco"):
        return MujocoPlant(p, TC)


def test_cli_mujoco_run_refuses_a_massless_leg_cleanly(tmp_path):
    """`stewart run --plant mujoco` with 0 kg lower legs (valid for the analytic plant): exit 2,
    one error line naming the field, nothing written; the same from a scenario's engine key."""
    from conftest import CachedCliRunner

    from stewart.cli import app
    text = (SCENARIOS / "paper.toml").read_text().replace("duration = 4.0", "duration = 0.01")
    text = text.replace("start = 2.0", "start = 0.005").replace("stop = 2.01", "stop = 0.006")
    text = text.replace('preset = "mathworks"', 'preset = "mathworks"\nm_lower = 0.0')
    path = tmp_path / "massless.toml"
    path.write_text(text)
    out = tmp_path / "res"
    res = CachedCliRunner().invoke(app, ["run", str(path), "--out", str(out), "--plant", "mujoco", "--controller", "AC"])
    assert res.exit_code == 2, res.output
    assert "lower_leg.mass" in res.output and "mjMINVAL" in res.output and "Traceback" not in res.output
    assert not out.exists()
    sc = load_scenario(path)
    assert simulate(sc, "AC").status == "completed"  # the analytic plant takes it
    with pytest.raises(ValidationError, match="lower_leg.mass"):
        simulate(replace(sc, engine="mujoco"), "AC")


@pytest.mark.subprocess
def test_mujoco_warnings_go_to_logging_not_to_a_file_in_the_current_folder(tmp_path):
    """MuJoCo's default handler appends to MUJOCO_LOG.TXT in the working folder; stewart routes it."""
    import subprocess
    import sys
    code = ("import numpy as np, mujoco, stewart.mujoco_plant\n"
            "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><joint name=\"j\"/><geom size=\".1\"/>"
            "</body></worldbody><actuator><motor joint=\"j\"/></actuator></mujoco>')\n"
            "d = mujoco.MjData(m); d.ctrl[:] = np.nan; mujoco.mj_step(m, d)\n")
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "unstable" in res.stderr  # the warning is still shown ...
    assert list(tmp_path.iterdir()) == []  # ... and no file was written
