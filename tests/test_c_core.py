"""The C core (stewart/_c): its layout header is the Python layouts, it builds once into a cache keyed on its
sources, and its pieces agree with independent truths. The law itself is held to the NumPy laws along whole
runs (tests/test_python_loop.py, tests/test_tracking.py) and to the exported library (tests/test_export.py)."""

from __future__ import annotations

import ctypes
import re

import numpy as np
import pytest

from stewart._jit import c_core, layouts
from stewart._jit import packed_model as pm


def _defines(text: str) -> dict[str, float]:
    return {m[1]: float(m[2]) for m in re.finditer(r"^#define (STEWART_\w+) (\S+)$", text, re.M)}


def test_the_layout_header_is_the_python_layouts():
    d = _defines(c_core.layout_header())
    assert d["STEWART_MODEL_SIZE"] == pm.MODEL_SIZE and d["STEWART_COM"] == pm.COM and d["STEWART_TOP"] == pm.TOP
    offsets = layouts.layout_offsets(layouts.BOUNDED_LAYOUT)
    assert d["STEWART_B_KP1"] == offsets["KP1"] and d["STEWART_B_ADAPTIVE"] == offsets["adaptive"]
    assert d["STEWART_BOUNDED_PARAMS"] == sum(n for _, n in layouts.BOUNDED_LAYOUT)
    assert d["STEWART_PID_STATE"] == 9 and d["STEWART_P_KD"] == 2
    assert [d[f"STEWART_REF_{n}"] for n in ("QD", "QD_DOT", "FF", "LD", "LD_DOT")] == list(range(5))
    assert d["STEWART_REF_SIZE"] == 30
    assert d["STEWART_FK_TOL"] == layouts.FK_TOL and d["STEWART_FK_MAX_ITER"] == layouts.FK_MAX_ITER
    assert d["STEWART_DEMO_SIZE"] == 10 and d["STEWART_DEMO_ANGLE"] == layouts.layout_offsets(layouts.DEMO_LAYOUT)["angle"]
    used = set()
    for name in c_core.SOURCES:
        used |= set(re.findall(r"\bSTEWART_[A-Z0-9_]+\b", (c_core.C_DIR / name).read_text()))
    assert used - {"STEWART_LAW_H"} <= set(d)  # every constant the C reads is defined from Python


def test_the_library_is_built_once_into_the_cache_and_found_there(tmp_path, monkeypatch):
    monkeypatch.setenv("STEWART_CACHE_DIR", str(tmp_path))
    path = c_core.library_path()
    assert path.parent == tmp_path and path.is_file() and path.name.startswith("libstewart_law-")
    stamp = path.stat().st_mtime_ns
    assert c_core.library_path() == path and path.stat().st_mtime_ns == stamp  # found, not built again
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left beside it
    lib = ctypes.CDLL(str(path))
    assert lib.stewart_law_step and lib.stewart_inverse6


def test_another_compiler_or_source_is_another_library(tmp_path, monkeypatch):
    monkeypatch.setenv("STEWART_CACHE_DIR", str(tmp_path))
    first = c_core.library_path()
    monkeypatch.setattr(c_core, "CFLAGS", (*c_core.CFLAGS, "-DSTEWART_TEST_FLAG=1"))
    assert c_core.library_path() != first


def test_no_compiler_is_a_clear_error(monkeypatch):
    monkeypatch.setenv("CC", "")
    monkeypatch.setattr(c_core.shutil, "which", lambda name: None)
    with pytest.raises(c_core.CCoreBuildError, match="no C compiler found"):
        c_core.compiler()


def test_a_failing_build_says_what_the_compiler_said(tmp_path, monkeypatch):
    monkeypatch.setenv("STEWART_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(c_core, "CFLAGS", (*c_core.CFLAGS, "-DSTEWART_LAW_H", "-include", "no/such/header.h"))
    with pytest.raises(c_core.CCoreBuildError, match="no/such/header.h"):
        c_core.library_path()
    assert list(tmp_path.iterdir()) == []  # nothing half-written


@pytest.fixture(scope="module")
def lib():
    lib = ctypes.CDLL(str(c_core.load()))
    lib.stewart_inverse6.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.stewart_inverse6.restype = ctypes.c_int
    return lib


def _inverse(lib, J):
    J = np.ascontiguousarray(J, dtype=float)
    out = np.full((6, 6), -7.0)
    ok = lib.stewart_inverse6(J.ctypes.data, out.ctypes.data)
    return ok, out


def test_the_c_inverse_is_numpys(lib):
    rng = np.random.default_rng(20261224)
    for _ in range(50):
        J = rng.normal(size=(6, 6))
        ok, inv = _inverse(lib, J)
        assert ok == 1
        np.testing.assert_allclose(inv, np.linalg.inv(J), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(inv @ J, np.eye(6), atol=1e-10)


@pytest.mark.parametrize("bad", ["rank5", "zero", "nan"])
def test_the_c_inverse_refuses_a_singular_or_non_finite_matrix(lib, bad):
    J = np.random.default_rng(3).normal(size=(6, 6))
    if bad == "rank5":
        J[5] = J[0] + 2.0 * J[1]
    elif bad == "zero":
        J[:] = 0.0
    else:
        J[2, 3] = np.nan
    ok, out = _inverse(lib, J)
    assert ok == 0 and np.all(out == -7.0)  # refused, and out not written


@pytest.mark.subprocess
def test_a_machine_without_a_c_compiler_gets_one_error_line_and_exit_2(tmp_path):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env.update(PATH=str(tmp_path / "empty"), STEWART_CACHE_DIR=str(tmp_path / "cache"))  # no compiler, no library
    run = subprocess.run([sys.executable, "-m", "stewart", "run", "paper", "--out", str(tmp_path / "out")], env=env,
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 2, run.stderr
    assert run.stderr.strip().splitlines() == ["error: no C compiler found (set CC, or install gcc or clang): stewart "
                                               "builds its control laws from C once, at first use"]
    assert not (tmp_path / "out").exists()


def test_the_c_feedforward_is_the_models_and_the_plant_kernels_bit_for_bit():
    """M(q_d) q_d'' + C(q_d, q_d') q_d' from the C core against the NumPy model (an independent implementation)
    and against the plant's compiled mass matrix and bias forces (the same operations in the same order), on a
    platform whose moving body's centre of mass is off the frame's origin (a payload) and on one where it is not."""
    from dataclasses import replace

    from stewart import presets
    from stewart._jit.control_law import feedforward_batch
    from stewart._jit.kernels import bias_forces_batch_into, mass_matrix_batch_into, pack
    from stewart.dynamics import bias_forces, mass_matrix
    from stewart.platform import Payload

    rng = np.random.default_rng(20261224)
    cockpit = replace(presets.mathworks(), payload=Payload(500.0, [0.1, -0.05, 0.5], np.diag([80.0, 60.0, 50.0])))
    assert np.all(pack(cockpit)[pm.COM:pm.COM + 3] != 0.0)  # the moving body's centre of mass is off the frame's origin
    for platform in (presets.mathworks(), cockpit):
        model = pack(platform)
        n = 15
        QD = np.column_stack([rng.normal(0, 0.05, (n, 3)), rng.normal(0, 0.1, (n, 3))])
        QDD, QDDD = rng.normal(0, 0.3, (n, 6)), rng.normal(0, 2.0, (n, 6))
        out = np.empty((n, 6))
        feedforward_batch(model, QD, QDD, QDDD, out)
        M, h = np.empty((n, 6, 6)), np.empty((n, 6))
        mass_matrix_batch_into(model, QD, M)
        bias_forces_batch_into(model, QD, QDD, h)
        for k in range(n):
            want = mass_matrix(platform, QD[k]) @ QDDD[k] + bias_forces(platform, QD[k], QDD[k])
            np.testing.assert_allclose(out[k], want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
            loop = [sum(M[k, r, c] * QDDD[k, c] for c in range(6)) + h[k, r] for r in range(6)]  # left to right
            np.testing.assert_array_equal(out[k], loop)


def test_the_sine_reference_the_c_core_evaluates_is_the_closed_form():
    from stewart.trajectory.sine import Sine

    s = Sine(offset=[0.0, 0.01, 0.05, 0.0, 0.0, 0.0], amplitude=[0.1, 0.0, 0.2, 0.05, 0.1, 0.0],
             omega=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], phase=[0.0, 1.0, 0.0, 0.5, 0.0, 0.0])
    t = np.linspace(0.0, 20.0, 2001)
    qd, qd_dot, qd_ddot = s.evaluate(t)
    arg = np.asarray(s.omega) * t[:, None] + np.asarray(s.phase)
    a, w = np.asarray(s.amplitude), np.asarray(s.omega)
    np.testing.assert_allclose(qd, np.asarray(s.offset) + a * np.sin(arg), rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(qd_dot, a * w * np.cos(arg), rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(qd_ddot, -a * w**2 * np.sin(arg), rtol=1e-15, atol=1e-15)
    # and the derivatives are the derivatives: central differences of q_d and q_d'
    h = 1e-5
    plus, minus = s.evaluate(t + h), s.evaluate(t - h)
    np.testing.assert_allclose((plus[0] - minus[0]) / (2 * h), qd_dot, atol=1e-9)
    np.testing.assert_allclose((plus[1] - minus[1]) / (2 * h), qd_ddot, atol=1e-8)
