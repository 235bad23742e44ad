"""`stewart certify`: exit 0 when the force is proven under the limit over the box, 3 when not, 2 on bad input."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from conftest import CachedCliRunner

import stewart as st
from stewart.analysis import force_bound as float_bound
from stewart.analysis.bounds import peak_force
from stewart.certify.box import certify_box
from stewart.cli import app
from stewart.simulation import build_controller

ROOT = Path(__file__).parents[1]
runner = CachedCliRunner()
BOX = ["--box", "0.28,0.18,0.58,0.18,0.48,0.98", "0.32,0.22,0.62,0.22,0.52,1.02"]


def _scenario(tmp_path, scale: float) -> Path:
    """`paper` with every TCAC and AC force gain (LP1, LP2, LP, LD) multiplied by ``scale``."""
    data = tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())
    for c in data["controller"]:
        for k in ("LP1", "LP2", "LP", "LD"):
            if k in c:
                c[k] = (np.asarray(c[k]) * scale).tolist() if isinstance(c[k], list) else c[k] * scale
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.mark.slow
def test_small_gains_are_certified_and_the_bound_holds_at_sampled_poses(tmp_path):
    path = _scenario(tmp_path, 0.2)
    res = runner.invoke(app, ["certify", str(path), *BOX])
    assert res.exit_code == 0, res.output
    assert res.output.count("certified over the box") == 2
    sc = st.load_scenario(path)
    lo, hi = (np.array([float(x) for x in b.split(",")]) for b in BOX[1:])
    verdicts, mass = certify_box(sc, ["TCAC"], lo, hi)
    gains = build_controller(sc.controller("TCAC")).gains
    rng = np.random.default_rng(7)
    cert = verdicts[0].certificate
    for q in rng.uniform(lo, hi, (300, 6)):  # an independent truth: the float bounds at poses of the box
        assert np.all(float_bound(sc.model, q, gains).rowwise <= cert.upper_rowwise)
        # upper is the peak form (the signs of J^-T Y kept), at most the row-wise bound
        assert np.all(peak_force(sc.model, q, gains) <= cert.upper) and np.all(cert.upper <= cert.upper_rowwise)
        assert mass.m_low <= np.linalg.eigvalsh(st.mass_matrix(sc.model, q))[0]


@pytest.mark.slow
def test_paper_gains_are_not_certified_exit_3(tmp_path):
    res = runner.invoke(app, ["certify", str(ROOT / "scenarios" / "paper.toml"), *BOX, "--controller", "AC"])
    assert res.exit_code == 3, res.output
    assert "not certified" in res.output and "above the limit" in res.output


@pytest.mark.parametrize("args, key", [
    (["--box", "1,2,3,4,5", "1,2,3,4,5,6"], "--box LOWER"),
    (["--box", "0.3,0.2,0.6,0.2,0.5,1.0", "0.2,0.2,0.6,0.2,0.5,1.0"], "lower <= upper"),
    (["--controller", "nope"], "controller"),
    (["--max-leaves", "0"], "--max-leaves"),
    (["--rel-gap", "-1"], "--rel-gap"),
    (["--windows", "0"], "--windows"),
    (["--workers", "0"], "--workers"),
])
def test_bad_input_exits_2_in_one_line(args, key):
    res = runner.invoke(app, ["certify", str(ROOT / "scenarios" / "paper.toml"), *args])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and key in lines[0], res.output


def test_the_windows_option_reaches_the_tracking_certificate(tmp_path):
    """`--windows N` cuts a reference's path into at most N windows (the default is the tracking certificate's own)."""
    import inspect

    from stewart.certify.tracking import MAX_WINDOWS
    from stewart.cli.certify import certify

    assert inspect.signature(certify).parameters["windows"].default.default == MAX_WINDOWS
    res = runner.invoke(app, ["certify", "simulator", "--controller", "AC", "--windows", "3", "--set", "task.duration=0.3",
                              "--set", "task.transient=0.1", "--max-leaves", "32", "--mass-leaves", "8"])
    assert res.exit_code in (0, 3) and "over 3 window(s) of [0, 0.3] s" in res.output, res.output


def test_the_windows_constants_proven_in_two_processes_give_the_same_certificate(tmp_path):
    """`--workers 2` proves the windows' constants in two forked processes: the certificate saved is the same
    document as in one process, but for the time it took."""
    import json

    docs = []
    for n in ("1", "2"):
        target = tmp_path / f"w{n}.json"
        res = runner.invoke(app, ["certify", "simulator", "--controller", "AC", "--windows", "4", "--set",
                                  "task.duration=0.4", "--set", "task.transient=0.1", "--max-leaves", "32",
                                  "--mass-leaves", "8", "--workers", n, "--save", str(target)])
        assert res.exit_code in (0, 3) and "over 4 window(s) of [0, 0.4] s" in res.output, res.output
        docs.append(json.loads(target.read_text()))

    def timeless(x):
        if isinstance(x, dict):
            return {k: timeless(v) for k, v in x.items() if "elapsed" not in k and k not in ("seconds", "created")}
        return [timeless(v) for v in x] if isinstance(x, list) else x

    assert timeless(docs[0]) == timeless(docs[1])


def test_a_start_no_tube_holds_is_a_verdict_not_an_error():
    """An adaptation gain so small that V(0)'s phi~^T Gamma^-1 phi~ / 2 fills an unbounded sublevel set: along a
    reference the certificate says so and exits 3 (it used to stop on an internal bound's complaint, exit 2)."""
    res = runner.invoke(app, ["certify", "simulator", "--controller", "AC", "--set", "controller.AC.Gamma=[1e-6, 0.0, 0.0]",
                              "--set", "task.duration=0.5", "--set", "task.transient=0.1"])
    assert res.exit_code == 3, res.output
    assert "sublevel box inside R fails at the start" in res.output and "its sublevel set is not bounded" in res.output
