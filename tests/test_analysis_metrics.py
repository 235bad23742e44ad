"""Run metrics on synthetic tables whose values are known in closed form."""

import json

import numpy as np

from stewart.analysis.metrics import AXES, hold_intervals, run_metrics, settling_time

DT = 1e-3
N = 5001  # t = 0 .. 5 s
LIMIT = 5e5
E0 = np.array([0.3, -0.2, 0.6, 0.2, -0.5, 1e-5])  # the last starts inside every tolerance
RATE = np.array([2.0, 3.0, 2.0, 4.0, 2.5, 1.0])  # [1/s]


def _table(extra_cols=True):
    k = np.arange(N)
    t = k * DT
    table = {"t": t}
    for i, a in enumerate(AXES):
        table[f"e_{a}"] = E0[i] * np.exp(-RATE[i] * t)
    tau = np.full((N, 6), 0.3 * LIMIT)
    tau[(k >= 1000) & (k < 2000), 0] = LIMIT  # leg 1 at +limit for 1000 rows
    tau[(k >= 500) & (k < 700), 1] = -LIMIT * (1 - 1e-12)  # leg 2 at -limit (within 1e-9) for 200 rows
    tau[(k >= 1500) & (k < 2500), 2] = LIMIT * (1 - 1e-6)  # leg 3 just under: never at the limit
    tau[3000, 3] = -0.9 * LIMIT
    for i in range(6):
        table[f"tau_{i + 1}"] = tau[:, i]
    phi = np.column_stack([np.linspace(1000, 1210, N), np.full(N, 90.0), np.full(N, 50.0)])
    for j in range(3):
        table[f"phi_hat_{j + 1}"] = phi[:, j]
    if extra_cols:
        table["cond_J"] = 10 + np.sin(t)
    return table


def test_exponential_settling_times_match_closed_form():
    m = run_metrics(_table(), LIMIT)
    for tol in (1e-2, 1e-3, 1e-4):
        per_axis = m["settling_time"][f"{tol:g}"]
        expected = np.where(np.abs(E0) < tol, 0.0, np.log(np.abs(E0) / tol) / RATE)
        for i, a in enumerate(AXES):
            # the first sample at or after the closed-form time: within one sample spacing
            assert expected[i] - 1e-12 <= per_axis[a] <= expected[i] + DT + 1e-12
        assert per_axis["overall"] == max(per_axis[a] for a in AXES)
        assert per_axis["delta"] == 0.0  # always below


def test_iae_itae_match_closed_form():
    m = run_metrics(_table(), LIMIT)
    T = (N - 1) * DT
    for i, a in enumerate(AXES):
        e0, r = abs(E0[i]), RATE[i]
        iae = e0 / r * (1 - np.exp(-r * T))
        itae = e0 / r**2 * (1 - np.exp(-r * T) * (1 + r * T))
        # trapezoid error ~ T dt^2 r^2 e0 / 12
        np.testing.assert_allclose(m["iae"][a], iae, rtol=1e-5, atol=0)
        np.testing.assert_allclose(m["itae"][a], itae, rtol=1e-5, atol=0)


def test_forces_peaks_and_time_at_limit():
    m = run_metrics(_table(), LIMIT)
    assert m["peak_abs_tau"]["tau_1"] == LIMIT
    np.testing.assert_allclose(m["peak_abs_tau"]["tau_2"], LIMIT * (1 - 1e-12), rtol=1e-15)
    np.testing.assert_allclose(m["peak_abs_tau"]["tau_4"], 0.9 * LIMIT, rtol=1e-15)
    assert m["peak_abs_tau"]["overall"] == LIMIT
    tl = m["time_at_limit"]
    np.testing.assert_allclose(tl["tau_1"], 1000 * DT, rtol=1e-9)
    np.testing.assert_allclose(tl["tau_2"], 200 * DT, rtol=1e-9)
    assert tl["tau_3"] == 0.0 and tl["tau_4"] == 0.0
    np.testing.assert_allclose(tl["any"], 1200 * DT, rtol=1e-9)  # the two intervals do not overlap
    np.testing.assert_allclose(m["fraction_at_limit_any"], 1200 / N, rtol=1e-9)


def test_final_values_and_cond_and_json():
    tab = _table()
    m = run_metrics(tab, LIMIT)
    for i, a in enumerate(AXES):
        assert m["final_error"][a] == tab[f"e_{a}"][-1]
    assert m["final_error_max_abs"] == max(abs(tab[f"e_{a}"][-1]) for a in AXES)
    assert m["final_phi_hat"] == [1210.0, 90.0, 50.0]
    np.testing.assert_allclose(m["worst_cond_J"], 11.0, rtol=1e-6)
    json.dumps(m, allow_nan=False)
    assert "worst_cond_J" not in run_metrics(_table(extra_cols=False), LIMIT)


def test_never_settling_axis_and_late_excursion():
    tab = _table()
    tab["e_Y"] = np.full(N, 0.5)  # never below any tolerance
    e = np.zeros(N)
    e[4000] = 0.02  # one excursion at t = 4 s: settles at the next sample
    tab["e_Z"] = e
    m = run_metrics(tab, LIMIT)
    for tol in ("0.01", "0.001", "0.0001"):
        assert m["settling_time"][tol]["Y"] is None
        assert m["settling_time"][tol]["overall"] is None
        np.testing.assert_allclose(m["settling_time"][tol]["Z"], 4001 * DT, rtol=1e-12)
    json.dumps(m, allow_nan=False)


def test_settling_time_relative_to_first_sample_and_nan():
    t = 10.0 + np.arange(11) * 0.1
    e = np.array([1, 1, 1, 0, 0, np.nan, 0, 0, 0, 0, 0], dtype=float)
    # the NaN counts as outside the tolerance: settled from sample 6 on, at t - t0 = 0.6
    np.testing.assert_allclose(settling_time(t, e, 0.5), 0.6, rtol=1e-12)
    assert settling_time(t, np.r_[e[:-1], 1.0], 0.5) is None


def test_hold_intervals_cover_the_run():
    t = np.array([0.0, 0.5, 1.0, 2.0])
    np.testing.assert_array_equal(hold_intervals(t), [0.5, 0.5, 1.0, 1.0])
    np.testing.assert_array_equal(hold_intervals(np.array([3.0])), [0.0])
