"""stewart.analysis.linearize: the state-space models against finite differences of the compiled
dynamics and of the controllers' own laws, their modes, their errors, and the docs' example."""

import re
import runpy
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER_QD, table1_gains

import stewart as st
from stewart import fast
from stewart.analysis.linearize import linearize
from stewart.control import (
    BoundedController,
    LegPID,
    LinearPD,
    adaptive_rate,
    bounded_wrench,
    lift_to_legs,
)
from stewart.errors import ValidationError

HOME = np.zeros(6)
DOCS = Path(__file__).resolve().parents[1] / "docs" / "linearize.md"


@pytest.fixture(scope="module")
def mw():
    return st.presets.mathworks()


def central_jacobian(F, x0, steps):
    """dF/dx at x0 by central differences, one step per coordinate."""
    cols = []
    for j, h in enumerate(steps):
        e = np.zeros_like(x0)
        e[j] = h
        cols.append((F(x0 + e) - F(x0 - e)) / (2 * h))
    return np.column_stack(cols)


def assert_rows_close(A_fd, A, tol=1e-6, floor=1e-4):
    """Each entry of A equal to A_fd within tol relative, entries below ``floor`` times their row's
    largest counting as that (rows carry different units: rates, accelerations, kg/s, and exact
    zeros come out of the differences as rounding)."""
    scale = np.maximum(np.abs(A), floor * np.abs(A).max(axis=1, keepdims=True))
    err = np.abs(A_fd - A) / np.maximum(scale, 1e-300)
    assert err.max() < tol, f"worst relative error {err.max():.3g} at {np.unravel_index(err.argmax(), err.shape)}"


def check_against_differences(lin, rate, x0):
    """A and B of ``lin`` against central differences of ``rate(x, d)`` (d: leg-force disturbance)."""
    steps = 1e-5 * np.maximum(1.0, np.abs(x0))
    A_fd = central_jacobian(lambda x: rate(x, np.zeros(6)), x0, steps)
    B_fd = central_jacobian(lambda d: rate(x0, d), np.zeros(6), np.full(6, 1.0))
    np.testing.assert_allclose(rate(x0, np.zeros(6)), 0.0, atol=1e-9)  # x0 is an equilibrium
    assert_rows_close(A_fd, np.asarray(lin.sys.A))
    assert_rows_close(B_fd, np.asarray(lin.sys.B))


@pytest.mark.parametrize("q", [HOME, PAPER_QD], ids=["home", "paper-qd"])
def test_open_loop_matches_compiled_dynamics(mw, q):
    lin = linearize(mw, q)
    tau0 = np.linalg.solve(fast.jacobian(mw, q).T, fast.gravity(mw, q))
    np.testing.assert_allclose(lin.hold, tau0, rtol=1e-12)

    def rate(x, d):
        return np.concatenate([x[6:], fast.forward_dynamics(mw, x[:6], x[6:], tau0 + d)])
    check_against_differences(lin, rate, np.concatenate([q, np.zeros(6)]))
    # outputs: the pose, then the legs' lengths to first order
    steps = np.full(6, 1e-6)
    J_fd = central_jacobian(lambda z: st.leg_lengths(mw, z), q, steps)
    np.testing.assert_allclose(np.asarray(lin.sys.C)[6:, :6], J_fd, atol=1e-8)
    assert lin.sys.output_labels[6] == "L1" and lin.sys.input_labels[0] == "tau1"


def _step_rate(platform, ctrl, q_d):
    """The closed-loop vector field from the controller's NumPy ``step`` (PD, TPD: stateless)."""
    ctrl.reset(platform, q_d, q_d, 1.0)

    def rate(x, d):
        q, qdot = x[:6], x[6:12]
        tau = ctrl.step(0.0, q, qdot)
        return np.concatenate([qdot, fast.forward_dynamics(platform, q, qdot, tau + d)])
    return rate


def _pid_rate(platform, ctrl, q_d):
    """PID: the integrator set before each step; with T_c = 1 s its forward-Euler increment is z'."""
    ctrl.reset(platform, q_d, q_d, 1.0)

    def rate(x, d):
        q, qdot, z = x[:6], x[6:12], x[12:]
        ctrl.integral = z.copy()
        tau = ctrl.step(0.0, q, qdot)
        return np.concatenate([qdot, fast.forward_dynamics(platform, q, qdot, tau + d), ctrl.integral - z])
    return rate


def _adaptive_rate(platform, g, q_d):
    """TCAC/AC with the estimate's dynamics, from the laws (17) and (20) on the compiled model."""
    def rate(x, d):
        q, qdot, phi_hat = x[:6], x[6:12], x[12:]
        Y = fast.gravity_regressor(platform, q)
        tau = lift_to_legs(fast.jacobian(platform, q), bounded_wrench(Y, phi_hat, q - q_d, qdot, g))
        return np.concatenate([qdot, fast.forward_dynamics(platform, q, qdot, tau + d),
                               adaptive_rate(Y, q - q_d, qdot, g)])
    return rate


@pytest.mark.parametrize("kind", ["pd", "pid", "pid-filtered", "tpd", "ac", "tcac-alpha1", "ac-frozen"])
@pytest.mark.parametrize("q_d", [HOME, PAPER_QD], ids=["home", "paper-qd"])
def test_closed_loop_matches_compiled_dynamics(mw, kind, q_d):
    x0 = np.concatenate([q_d, np.zeros(6)])
    ac_gains = table1_gains(LP1=1e5, LP2=0.0, LD=1e5, KD=0.2, alpha=1.0)
    tcac_gains = table1_gains(alpha=1.0)  # LP2 > 0: linear at alpha = 1
    if kind == "pd":
        ctrl = LinearPD("pd", KP=[2e6, 2.5e6, 3e6, 1e6, 1.5e6, 2e6], KD=[1e5, 2e5, 3e5, 1e5, 2e5, 3e5])
        rate, n_c = _step_rate(mw, ctrl, q_d), 0
    elif kind.startswith("pid"):
        ctrl = LegPID("pid", rate="filtered" if kind.endswith("filtered") else "analytic")
        rate, n_c = _pid_rate(mw, ctrl, q_d), 6
        x0 = np.concatenate([x0, np.linalg.solve(fast.jacobian(mw, q_d).T, fast.gravity(mw, q_d)) / ctrl.Ki])
    elif kind == "tpd":
        ctrl = BoundedController("tpd", tcac_gains, adaptive=False, type="tpd")
        rate, n_c = _step_rate(mw, ctrl, q_d), 0
    elif kind == "ac-frozen":
        ctrl = BoundedController("ac", ac_gains, type="ac")
        adaptive = _adaptive_rate(mw, ac_gains, q_d)

        def rate(x, d):  # phi_hat held at the model's masses
            return adaptive(np.concatenate([x, mw.phi]), d)[:12]
        n_c = 0
    else:
        g = ac_gains if kind == "ac" else tcac_gains
        ctrl = BoundedController(kind, g, type="ac" if kind == "ac" else "tcac")
        rate, n_c = _adaptive_rate(mw, g, q_d), 3
        x0 = np.concatenate([x0, mw.phi])
    lin = linearize(mw, q_d, ctrl, adaptation="frozen" if kind == "ac-frozen" else "dynamic")
    assert lin.sys.nstates == 12 + n_c and lin.controller == ctrl.name
    check_against_differences(lin, rate, x0)


def test_pd_eigenvalues_against_direct_computation(mw):
    KP = np.array([2e6, 2.5e6, 3e6, 1e6, 1.5e6, 2e6])
    KD = np.array([1e5, 2e5, 3e5, 1e5, 2e5, 3e5])
    lin = linearize(mw, PAPER_QD, LinearPD("pd", KP=KP, KD=KD))
    # exact gravity compensation cancels G and its gradient: M dq'' = -KP dq - KD dq'
    Minv = np.linalg.inv(st.mass_matrix(mw, PAPER_QD))
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-Minv * KP, -Minv * KD]])
    direct = np.linalg.eigvals(A)
    gap = np.abs(direct[:, None] - lin.poles[None, :])
    assert gap.min(axis=1).max() < 1e-9 * np.abs(direct).max()
    assert gap.min(axis=0).max() < 1e-9 * np.abs(direct).max()
    assert lin.stable
    np.testing.assert_allclose(lin.natural_frequencies, np.abs(lin.poles))
    np.testing.assert_allclose(lin.damping, -lin.poles.real / np.abs(lin.poles))
    # the mode shapes are eigenvectors of A
    np.testing.assert_allclose(np.asarray(lin.sys.A) @ lin.mode_shapes, lin.mode_shapes * lin.poles,
                               atol=1e-9 * np.abs(direct).max())


@pytest.mark.parametrize("q", [HOME, PAPER_QD], ids=["home", "paper-qd"])
def test_open_loop_is_conservative(mw, q):
    """Constant leg forces and gravity are conservative: K is a Hessian (symmetric), the poles are
    +-sqrt(mu) with mu real, so the open loop is never asymptotically stable."""
    lin = linearize(mw, q)
    A = np.asarray(lin.sys.A)
    stiffness = st.mass_matrix(mw, q) @ A[6:, :6]  # K = M (M^-1 K)
    np.testing.assert_allclose(stiffness, stiffness.T, atol=1e-9 * np.abs(stiffness).max())
    poles = lin.poles
    gap = np.abs(poles[:, None] + poles[None, :]).min(axis=1)  # -p is a pole for every pole p
    assert gap.max() < 1e-9 * np.abs(poles).max()
    assert np.all(np.minimum(np.abs(poles.real), np.abs(poles.imag)) < 1e-9 * np.abs(poles).max())
    assert not lin.stable


def test_fractional_term_refused_or_dropped(mw):
    tcac = BoundedController("TCAC", table1_gains())  # alpha = 0.6, LP2 > 0
    with pytest.raises(ValidationError) as err:
        linearize(mw, PAPER_QD, tcac)
    assert err.value.field == "alpha"
    dropped = linearize(mw, PAPER_QD, tcac, fractional="drop")
    assert any("LP2" in note and "left out" in note for note in dropped.notes)
    ac = BoundedController("AC", table1_gains(LP2=0.0), type="ac")  # the same law without the term
    np.testing.assert_allclose(np.asarray(dropped.sys.A), np.asarray(linearize(mw, PAPER_QD, ac).sys.A), rtol=1e-12)


def test_discrete_loop_tends_to_the_continuous_one(mw):
    """The sampled-data loop: x[k+1] = (I + T A) x[k] + O(T^2), for each kind of controller state."""
    for ctrl in (None, LegPID("pid"), BoundedController("AC", table1_gains(LP2=0.0, LP1=1e5), type="ac")):
        lin = linearize(mw, PAPER_QD, ctrl)
        A = np.asarray(lin.sys.A)
        errors = []
        for T in (1e-4, 1e-5):
            d = lin.discrete(T)
            assert d.dt == T and d.state_labels == lin.sys.state_labels
            errors.append(np.abs((np.asarray(d.A) - np.eye(A.shape[0])) / T - A).max() / np.abs(A).max())
        assert errors[1] < errors[0] / 5 and errors[1] < 1e-3  # first order in T


def _singular_delta(platform):
    """A twist about z where det J changes sign, to rounding (bisection)."""
    def det(d):
        return np.linalg.det(st.jacobian(platform, [0, 0, 0, 0, 0, d]))
    lo, hi = 1.5, 1.6
    assert np.sign(det(lo)) != np.sign(det(hi))
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(det(mid)) == np.sign(det(lo)) else (lo, mid)
    return lo


def test_bad_input_names_the_field(mw):
    outside = BoundedController("AC", table1_gains(LP2=0.0, phi_max=[1200, 108, 72]), type="ac")  # m_top = 1216.9
    cases = [
        (("x", HOME), {}, "platform"),
        ((mw, [0, 0, 0, np.pi / 2, 0, 0]), {}, "q"),  # cos(beta) = 0: E and M singular
        ((mw, [0, 0, 0, 0, 0, _singular_delta(mw)]), {}, "q"),  # J singular
        ((mw, [0, 0, np.nan, 0, 0, 0]), {}, "q"),
        ((mw, HOME[:5]), {}, "q"),
        ((mw, HOME, object()), {}, "controller"),
        ((mw, HOME), {"adaptation": "sometimes"}, "adaptation"),
        ((mw, HOME), {"fractional": "round"}, "fractional"),
        ((mw, HOME, outside), {}, "platform.phi"),
    ]
    for args, kwargs, field in cases:
        with pytest.raises(ValidationError) as err:
            linearize(*args, **kwargs)
        assert err.value.field == field, (field, str(err.value))
    assert linearize(mw, HOME, outside, adaptation="frozen").stable is not None  # frozen: no box needed
    with pytest.raises(ValidationError) as err:
        linearize(mw, HOME).discrete(0.0)
    assert err.value.field == "control_period"


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", DOCS.read_text(), flags=re.DOTALL)


def _run_block(block, tmp_path):
    script = tmp_path / "example.py"
    script.write_text(block)
    return runpy.run_path(str(script))


def test_docs_adaptive_example_prints_what_it_says(tmp_path, capsys):
    """The AC example's poles in docs/linearize.md are what linearize gives."""
    block = next(b for b in _python_blocks() if "BoundedController" in b)
    namespace = _run_block(block, tmp_path)
    said = re.search(r"# False \[(.*)\]", block).group(1)
    poles = np.array([complex(p.replace("j", "") + "j") for p in said.split()])
    unstable = namespace["lin"].poles[namespace["lin"].poles.real > 1e-9]  # the zero pole is +-1e-16
    assert not namespace["lin"].stable
    np.testing.assert_allclose(np.sort_complex(unstable), np.sort_complex(poles), atol=1e-3)


@pytest.mark.slow
def test_docs_example_draws_the_bode_plot(tmp_path, monkeypatch, capsys):
    """The Bode example in docs/linearize.md runs as written, prints what the page says, and
    writes its figure."""
    import control  # here, not at the top: python-control costs about a second to import
    import matplotlib
    matplotlib.use("Agg")
    example = [b for b in _python_blocks() if "linearize-bode-leg1.png" in b]
    assert len(example) == 1
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    namespace = _run_block(example[0], tmp_path)
    printed = capsys.readouterr().out
    said = re.search(r"It prints\n\n((?:    .*\n)+)", DOCS.read_text()).group(1)
    assert printed.split() == said.split()
    png = tmp_path / "docs" / "figures" / "linearize-bode-leg1.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    # what the figure shows: the open leg's static compliance J K^-1 J^T (M dq'' = K dq + J^T dtau,
    # so a constant dtau settles at dq = -K^-1 J^T dtau), and no static gain under the PID's integrators
    open_leg, closed_leg = namespace["legs"]
    lin, platform = namespace["open_loop"], namespace["platform"]
    J = st.jacobian(platform, HOME)
    K = st.mass_matrix(platform, HOME) @ np.asarray(lin.sys.A)[6:, :6]
    static = -(J @ np.linalg.solve(K, J.T))[0, 0]
    np.testing.assert_allclose(control.dcgain(open_leg), static, rtol=1e-9)
    low = control.frequency_response(open_leg, [1e-3])
    np.testing.assert_allclose(low.magnitude.ravel()[0], abs(static), rtol=1e-6)
    assert abs(control.dcgain(closed_leg)) < 1e-9 * abs(static)
