"""Vehicle logs: read with their units, refused by column; the shipped logs are their model's output."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from stewart.cueing import read_vehicle_log
from stewart.cueing.vehicle_log import STANDARD_GRAVITY
from stewart.cueing.vehicles import VEHICLES, Profile, body_signals, make_log
from stewart.errors import ValidationError

LOGS = Path(__file__).parents[1] / "src" / "stewart" / "cueing" / "logs"


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def test_units_declared_in_the_header_are_converted(tmp_path):
    header = ["time [ms]", "f_x [g]", "f_y", "f_z [g]", "omega_x [deg/s]", "omega_y", "omega_z", "speed"]
    rows = [[0, 0.1, 0.5, 1.0, 90, 0.1, 0, 3], [10, 0.2, 0.5, 1.0, 0, 0, 0, 3], [20, 0.3, 0.5, 1.0, 0, 0, 0, 3]]
    log = read_vehicle_log(_write(tmp_path / "a.csv", header, rows))
    np.testing.assert_allclose(log.t, [0.0, 0.01, 0.02])
    np.testing.assert_allclose(log.f[:, 0], np.array([0.1, 0.2, 0.3]) * STANDARD_GRAVITY)
    np.testing.assert_allclose(log.f[:, 2], STANDARD_GRAVITY)
    assert log.omega[0, 0] == pytest.approx(np.pi / 2) and log.step == pytest.approx(0.01)
    table = pa.table({h: [float(r[i]) for r in rows] for i, h in enumerate(header)})
    pq.write_table(table, tmp_path / "a.parquet")
    again = read_vehicle_log(tmp_path / "a.parquet")
    np.testing.assert_array_equal(again.f, log.f)


@pytest.mark.parametrize("change, field, words", [
    (lambda h, r: (h[:-1], [x[:-1] for x in r]), "omega_z", "a column named omega_z"),
    (lambda h, r: (["f_x [furlong]" if c == "f_x" else c for c in h], r), "f_x", "a unit in m/s"),
    (lambda h, r: (h, [r[0], [0.015] + r[1][1:], r[2]]), "time", "evenly spaced"),
    (lambda h, r: (h, [r[0], r[1][:3] + ["nan"] + r[1][4:], r[2]]), "f_z", "finite values"),
    (lambda h, r: (h + ["f_x [g]"], [x + [0] for x in r]), "f_x", "one column"),
])
def test_a_bad_log_is_refused_naming_the_column(tmp_path, change, field, words):
    header = ["time", "f_x", "f_y", "f_z", "omega_x", "omega_y", "omega_z"]
    rows = [[0.0, 0, 0, 9.8, 0, 0, 0], [0.01, 0, 0, 9.8, 0, 0, 0], [0.02, 0, 0, 9.8, 0, 0, 0]]
    h, r = change(header, rows)
    with pytest.raises(ValidationError, match=words) as err:
        read_vehicle_log(_write(tmp_path / "bad.csv", h, r))
    assert err.value.field == field and "bad.csv" in str(err.value)


def test_the_shipped_logs_are_the_vehicle_models_output():
    for name in VEHICLES:
        log = read_vehicle_log(LOGS / f"{name}.csv")
        t, f, omega = make_log(name)
        np.testing.assert_array_equal(log.t, t)
        np.testing.assert_array_equal(log.f, f)
        np.testing.assert_array_equal(log.omega, omega)
        np.testing.assert_allclose(f[0], [0, 0, STANDARD_GRAVITY])  # each starts at rest


def test_profiles_derivatives_and_integral_are_their_finite_differences_and_quadrature():
    p = Profile(0.5, [(1.0, 2.0, -1.0), (4.0, 0.5, 2.0)])
    t = np.linspace(0.0, 6.0, 60001)
    y, dy, ddy, integral = p(t)
    h = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(y, h)[1:-1], dy[1:-1], atol=1e-5)  # h^2 y''' / 6 <= 2.4e-6
    # y''' jumps at the steps' ends (C^2, not C^3): there the central difference of y' is off by h y''' / 4
    away = np.min(np.abs(t[:, None] - np.array([1.0, 3.0, 4.0, 4.5])), axis=1) > 2 * h
    np.testing.assert_allclose(np.gradient(dy, h)[away], ddy[away], atol=1e-4)
    from scipy.integrate import cumulative_trapezoid

    np.testing.assert_allclose(cumulative_trapezoid(y, t, initial=0.0), integral, atol=1e-5)  # trapezoid: O(h^2)
    assert y[0] == 0.5 and y[-1] == 2.0


def test_body_signals_are_the_attitudes_finite_differences():
    """f = R^T (a_world + g e_z) and [omega]x = R^T R' for R = Rz(psi) Ry(theta) Rx(phi), built independently with
    psi integrated numerically and the world acceleration differenced."""
    from scipy.integrate import cumulative_trapezoid
    from scipy.spatial.transform import Rotation

    t = np.linspace(0.0, 4.0, 40001)
    v, v_dot = 5.0 + 2.0 * t**2 / 8, 0.5 * t
    kappa, kappa_dot = 0.02 * np.sin(t), 0.02 * np.cos(t)
    phi, phi_dot = 0.1 * np.sin(2 * t), 0.2 * np.cos(2 * t)
    theta, theta_dot = -0.05 * t, np.full_like(t, -0.05)
    a_up = 0.3 * np.cos(t)
    f, omega = body_signals(t, v, v_dot, kappa, kappa_dot, a_up, phi, phi_dot, theta, theta_dot)
    psi = cumulative_trapezoid(v * kappa, t, initial=0.0)
    vel = np.column_stack([v * np.cos(psi), v * np.sin(psi), cumulative_trapezoid(a_up, t, initial=0.0)])
    h = t[1] - t[0]
    a = np.gradient(vel, h, axis=0)
    R = Rotation.from_euler("ZYX", np.column_stack([psi, theta, phi])).as_matrix()
    k = slice(100, -100, 997)
    np.testing.assert_allclose(f[k], np.einsum("nji,nj->ni", R, a + [0, 0, STANDARD_GRAVITY])[k], atol=1e-5)
    dR = np.gradient(R, h, axis=0)
    skew = np.einsum("nji,njk->nik", R, dR)
    np.testing.assert_allclose(omega[k], np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)[k], atol=1e-6)
