"""Seeing the MuJoCo model (issue 13, part 2): visual geoms that change no physics, `stewart model
--mjcf FILE.xml`, and an offscreen video of a run (docs/mujoco.md, "Seeing the model")."""

import contextlib
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
import typer
from conftest import PRESET_FACTORIES
from typer.testing import CliRunner

import stewart as st
from stewart.cli.model import model as model_command
from stewart.mujoco_plant import MujocoPlant, build_mjcf
from stewart.mujoco_plant import plant as plant_module
from stewart.mujoco_plant.mjcf import VISUAL_GROUP, visual_sizes
from stewart.mujoco_plant.video import RenderError, frame_indices, render_run
from stewart.simulation import load_scenario, simulate

SCENARIOS = Path(__file__).parents[1] / "scenarios"
TC = 5e-4
AXES = ("X", "Y", "Z", "beta", "gamma", "delta")


def _model(platform, visuals):
    return mujoco.MjModel.from_xml_string(build_mjcf(platform, TC, visuals=visuals))


@contextlib.contextmanager
def _without_visuals(monkeypatch):
    """Within: MujocoPlant (and so every MuJoCo run) builds its model without the visual geoms.
    Yields the list of the writer's calls, so a test can tell that the patch was used."""
    calls = []

    def plain(platform, timestep, **kw):
        calls.append(kw)
        return build_mjcf(platform, timestep, **kw, visuals=False)
    with monkeypatch.context() as mp:
        mp.setattr(plant_module, "build_mjcf", plain)
        yield calls


# -- the geoms ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(PRESET_FACTORIES))
def test_visual_geoms_are_there_and_never_collide(name):
    """Base and top plates and a cylinder per leg body (14 >= 13 geoms), each visual only:
    contype = conaffinity = 0, group 2; without the keyword's visuals there are none."""
    p = PRESET_FACTORIES[name]()
    m = _model(p, True)
    assert m.ngeom == 14
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert np.all(m.geom_group == VISUAL_GROUP)
    assert np.all(m.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER)
    body_of = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g): mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
               for g, b in enumerate(m.geom_bodyid)}
    expected = {"base_visual": "world", "top_visual": "platform"}
    for n in range(1, 7):
        expected |= {f"leg{n}_lower_visual": f"leg{n}_lower", f"leg{n}_upper_visual": f"leg{n}_upper"}
    assert body_of == expected
    # sized from the platform: the plates reach the joints, the legs are the bodies' uniform lengths
    base_r = np.max(np.hypot(p.base_points[:, 0], p.base_points[:, 1]))
    top_r = np.max(np.hypot(p.top_points[:, 0], p.top_points[:, 1]))
    g = lambda geom: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, geom)  # noqa: E731
    np.testing.assert_allclose(m.geom_size[g("base_visual"), 0], base_r, rtol=1e-12)
    np.testing.assert_allclose(m.geom_size[g("top_visual"), 0], top_r, rtol=1e-12)
    half = 2 * np.array([m.geom_size[g(f"leg{n}_{part}_visual"), 1]
                         for n in range(1, 7) for part in ("lower", "upper")])
    lengths = [min(2 * body.com_distance, p.home_leg_lengths[0]) for body in (p.lower_leg, p.upper_leg)] * 6
    np.testing.assert_allclose(half, lengths, rtol=1e-12)
    assert _model(p, False).ngeom == 0 and _model(p, False).nkey == 0


def test_visual_sizes_follow_the_platform():
    """A wider base gives wider plates and legs; a body whose centre of mass sits at its joint is
    still drawn (half a leg), and a centre of mass beyond the leg is capped at the home length."""
    p = st.presets.mathworks()
    wide = replace(p, base_points=2 * p.base_points)
    v, w = visual_sizes(p), visual_sizes(wide)
    assert w.base_radius == pytest.approx(2 * v.base_radius) and w.lower_radius == pytest.approx(2 * v.lower_radius)
    assert 0 < v.upper_radius < v.lower_radius < v.plate_thickness < v.top_radius < v.base_radius
    odd = replace(p, lower_leg=replace(p.lower_leg, com_distance=0.0), upper_leg=replace(p.upper_leg, com_distance=9.0))
    o = visual_sizes(odd)
    np.testing.assert_allclose(o.lower_lengths, odd.home_leg_lengths / 2)
    np.testing.assert_allclose(o.upper_lengths, odd.home_leg_lengths)
    assert _model(odd, True).ngeom == 14


@pytest.mark.parametrize("name", sorted(PRESET_FACTORIES))
def test_visual_geoms_add_no_mass_and_change_no_cross_check_number(name, monkeypatch):
    """Bit for bit, with and without the geoms: body masses, inertias and frames, MuJoCo's mean
    inertia, the mass matrix, the holding forces (against J^-T G), the soft and exact accelerations."""
    p = PRESET_FACTORIES[name]()
    a, b = _model(p, True), _model(p, False)
    for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_subtreemass", "dof_invweight0"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.stat.meaninertia == b.stat.meaninertia
    rng = np.random.default_rng(13)
    q, qdot = rng.uniform(-0.2, 0.2, 6), rng.uniform(-0.3, 0.3, 6)

    def numbers():
        plant = MujocoPlant(p, TC)
        hold = plant.holding_forces(q)
        plant.set_state(q, qdot)
        M = np.empty((24, 24))
        mujoco.mj_fullM(plant.model, plant.data, M)
        return plant.model.ngeom, hold, M, plant.qacc(hold + 1e3), plant.exact_qacc(hold + 1e3)
    with _without_visuals(monkeypatch) as calls:
        plain = numbers()
    assert calls and plain[0] == 0
    visual = numbers()
    assert visual[0] == 14
    for x, y in zip(plain[1:], visual[1:]):
        np.testing.assert_array_equal(x, y)
    ours = np.linalg.solve(st.jacobian(p, q).T, st.gravity(p, q))
    assert np.abs(visual[1] - ours).max() <= 1e-10 * np.abs(ours).max()


def test_closed_loop_run_is_the_same_bit_for_bit_without_the_geoms(monkeypatch):
    """0.2 s of `paper` under TCAC on MuJoCo: the same states, forces and joint gap either way."""
    sc = replace(load_scenario(SCENARIOS / "paper.toml"), duration=0.2, engine="mujoco")
    with _without_visuals(monkeypatch) as calls:
        plain = simulate(sc, "TCAC")
    assert calls, "the run did not build its model through the patched writer"
    visual = simulate(sc, "TCAC")
    assert plain.status == visual.status == "completed" and visual.rows == 401
    for field in ("t", "q", "qdot", "tau", "tau_cmd", "phi_hat"):
        np.testing.assert_array_equal(getattr(plain, field), getattr(visual, field), err_msg=field)
    assert plain.meta["worst_constraint_violation"] == visual.meta["worst_constraint_violation"]
    assert np.abs(visual.q[-1] - visual.q[0]).max() > 1e-2  # the platform did move


def test_home_keyframe_holds_the_platform():
    """The keyframe `home` (for the viewer) has the holding forces as controls: the platform barely
    moves there (6e-5 g, measured: the give of MuJoCo's soft joints, the static sag of
    docs/mujoco.md), while with no control it falls at about g."""
    p = st.presets.mathworks()
    m = _model(p, True)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    mujoco.mj_forward(m, d)
    assert np.abs(d.qacc[:6]).max() < 2e-4 * p.gravity
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    assert d.qacc[2] < -0.5 * p.gravity


# -- stewart model --mjcf ---------------------------------------------------------------------
def _app():
    app = typer.Typer()
    app.callback()(lambda: None)
    app.command()(model_command)
    return app


def _invoke(*args):
    return CliRunner().invoke(_app(), ["model", *map(str, args)], env={"COLUMNS": "160"})


def test_model_mjcf_writes_a_model_mujoco_loads(tmp_path):
    out = tmp_path / "mathworks.xml"
    res = _invoke("mathworks", "--mjcf", out)
    assert res.exit_code == 0, res.output
    assert "Legs at home" in res.stdout and f"wrote {out}" in res.stdout.replace("\n", "")
    m = mujoco.MjModel.from_xml_path(str(out))
    p = st.presets.mathworks()
    assert (m.nq, m.nv, m.nu, m.neq, m.ngeom) == (25, 24, 6, 6, 14)
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert out.read_text() == build_mjcf(p, TC)
    np.testing.assert_array_equal(m.body_mass, MujocoPlant(p, TC).model.body_mass)
    # from a platform TOML file, with the TOML written by the same command, and another timestep
    toml, xml = tmp_path / "plant.toml", tmp_path / "plant.xml"
    assert _invoke("liu-6-3", "--save", toml).exit_code == 0
    res = _invoke(toml, "--mjcf", xml, "--timestep", "0.001")
    assert res.exit_code == 0, res.output
    m2 = mujoco.MjModel.from_xml_path(str(xml))
    assert m2.ngeom == 14 and m2.opt.timestep == 1e-3


def test_model_mjcf_refuses_bad_targets_and_writes_nothing(tmp_path):
    """Exit 2 with one `error:` line naming the option, and nothing written or replaced."""
    theirs = tmp_path / "theirs.xml"
    theirs.write_text("not ours")
    folder = tmp_path / "folder.xml"
    folder.mkdir()
    massless = tmp_path / "massless.toml"
    assert _invoke("mathworks", "--save", massless).exit_code == 0
    massless.write_text(massless.read_text().replace("mass = 92.11", "mass = 0.0"))
    cases = {
        "an existing file": (["mathworks", "--mjcf", theirs], "--mjcf"),
        "a folder": (["mathworks", "--mjcf", folder, "--force"], "--mjcf"),
        "not .xml": (["mathworks", "--mjcf", tmp_path / "m.txt"], ".xml"),
        "no such folder": (["mathworks", "--mjcf", tmp_path / "nowhere" / "m.xml"], "--mjcf"),
        "timestep 0": (["mathworks", "--mjcf", tmp_path / "t.xml", "--timestep", "0"], "--timestep"),
        "timestep nan": (["mathworks", "--mjcf", tmp_path / "t.xml", "--timestep", "nan"], "--timestep"),
        "massless leg": ([massless, "--mjcf", tmp_path / "z.xml"], "lower_leg.mass"),
        "same as --save": (["mathworks", "--save", tmp_path / "s.xml", "--mjcf", tmp_path / "s.xml"], "--save"),
    }
    before = sorted(tmp_path.iterdir())
    for label, (args, word) in cases.items():
        res = _invoke(*args)
        assert res.exit_code == 2, (label, res.output)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:") and word in lines[0], (label, res.stderr)
        assert res.stdout == "" and "Traceback" not in res.output, label
    assert sorted(tmp_path.iterdir()) == before
    assert theirs.read_text() == "not ours"
    # --force replaces a regular file
    assert _invoke("mathworks", "--mjcf", theirs, "--force").exit_code == 0
    assert mujoco.MjModel.from_xml_path(str(theirs)).ngeom == 14


# -- video --------------------------------------------------------------------------------------
def test_frame_indices_pick_the_nearest_sample():
    t = np.arange(0, 1.0001, 0.0005)  # 2001 samples, as a 1 s run at 0.5 ms
    idx = frame_indices(t, 30)
    assert len(idx) == 31 and idx[0] == 0
    np.testing.assert_array_equal(idx, np.rint(np.arange(31) / 30 / 0.0005).astype(int))
    assert list(frame_indices(np.array([0.0, 0.4, 1.0]), 2)) == [0, 1, 2]
    assert list(frame_indices(np.array([0.0]), 30)) == [0]


def test_a_run_table_reads_like_the_result_and_stops_at_divergence():
    from stewart.mujoco_plant.video import _run_arrays
    _, res = _short_run(0.01)
    t, q = _run_arrays(res)
    np.testing.assert_array_equal(t, res.t)
    np.testing.assert_array_equal(q, res.q)
    t2, q2 = _run_arrays(res.table)
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(q2, q)
    table = dict(res.table)
    table["q_Z"] = table["q_Z"].copy()
    table["q_Z"][5:] = np.inf  # a run that blew up at row 5 is drawn up to row 4
    assert _run_arrays(table)[1].shape == (5, 6)


def _short_run(duration=0.3):
    sc = replace(load_scenario(SCENARIOS / "paper.toml"), duration=duration)
    return sc, simulate(sc, "TCAC")


def test_render_run_refuses_bad_input_before_rendering(tmp_path):
    sc, res = _short_run(0.01)
    theirs = tmp_path / "theirs.mp4"
    theirs.write_bytes(b"x")
    bad = {"fps": {"fps": 0}, "width": {"width": 641}, "height": {"height": 8}}
    for field, kw in bad.items():
        with pytest.raises(st.ValidationError) as err:
            render_run(res, sc.plant, tmp_path / "v.mp4", **kw)
        assert err.value.field == field
    with pytest.raises(st.ValidationError, match=r"\.mp4"):
        render_run(res, sc.plant, tmp_path / "v.avi")
    with pytest.raises(st.ValidationError, match="--video"):
        render_run(res, sc.plant, theirs)
    with pytest.raises(st.ValidationError, match="q_X"):
        render_run({"t": res.t}, sc.plant, tmp_path / "v.mp4")
    nan_table = {"t": res.t, **{f"q_{a}": np.full(res.rows, np.nan) for a in AXES}}
    with pytest.raises(st.ValidationError, match="finite"):
        render_run(nan_table, sc.plant, tmp_path / "v.mp4")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["theirs.mp4"] and theirs.read_bytes() == b"x"


@pytest.mark.slow
def test_render_run_says_plainly_why_it_cannot(tmp_path, monkeypatch):
    """A backend that cannot render: a RenderError naming MUJOCO_GL, the backend tried and its
    error, and nothing written (the child process fails, not this one)."""
    pytest.importorskip("imageio_ffmpeg")
    sc, res = _short_run(0.01)
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")
    with pytest.raises(RenderError) as err:
        render_run(res, sc.plant, tmp_path / "v.mp4")
    text = str(err.value)
    assert "MUJOCO_GL=no-such-backend: " in text and "unset MUJOCO_GL" in text
    reason = text.split("MUJOCO_GL=no-such-backend: ")[1].split(". ")[0]
    assert "no-such-backend" in reason and not reason.startswith("exit code")  # the child's own error, passed on
    assert list(tmp_path.iterdir()) == []


def _egl_renders() -> bool:
    """An independent probe: can MuJoCo render offscreen with EGL on this machine?"""
    code = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\".1\"/>"
            "</worldbody></mujoco>'); r = mujoco.Renderer(m, 32, 32); d = mujoco.MjData(m); "
            "r.update_scene(d); assert r.render().shape == (32, 32, 3)")
    env = dict(os.environ, MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, timeout=120,
                          check=False).returncode == 0


@pytest.mark.slow
@pytest.mark.subprocess
def test_render_run_writes_an_mp4_of_the_run(tmp_path, monkeypatch):
    """Where EGL works (it does on the development machine): one frame per 1/fps, the frame size
    asked for, a platform that visibly moves."""
    iio = pytest.importorskip("imageio.v3")
    pytest.importorskip("imageio_ffmpeg")
    if not _egl_renders():
        pytest.skip("no EGL offscreen rendering on this machine (test_render_run_says_plainly_why_it_cannot "
                    "covers the message)")
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    sc, res = _short_run(0.3)
    out = tmp_path / "run.mp4"
    info = render_run(res, sc.plant, out, fps=20, width=160, height=120)
    assert info.backend == "egl" and info.frames == 7 and info.path == out
    frames = iio.imread(out)
    assert frames.shape == (7, 120, 160, 3)
    assert frames[0].std() > 10  # a picture, not a blank frame
    assert np.abs(frames[0].astype(float) - frames[-1]).mean() > 1.0  # the platform moved
    with pytest.raises(st.ValidationError, match="--video"):  # and it is not written over
        render_run(res, sc.plant, out, fps=20, width=160, height=120)
