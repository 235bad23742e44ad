"""`stewart certify --box` with the reference's feedforward: the wrench's proven box over the run's times,
and the force bound that includes it, against the wrench and the commands of the run itself."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import CachedCliRunner

from stewart.certify.box import box_gains, certify_box, feedforward_hull
from stewart.cli import app
from stewart.control.tracking import feedforward
from stewart.errors import ValidationError
from stewart.simulation import load_scenario, simulate

runner = CachedCliRunner()
DURATION = 0.6  # [s] of paper-planned's 4 s move: q_d barely leaves q0, and its rates are far from zero


@pytest.fixture(scope="module")
def planned():
    return replace(load_scenario("paper-planned"), duration=DURATION, m_top_range=None)


@pytest.mark.slow
def test_the_feedforward_hull_holds_the_wrench_at_every_sampled_time(planned):
    """The wrench M(q_d) q_d'' + C(q_d, q_d') q_d' from the NumPy model at 500 times of [0, T] and at both
    ends lies in the hull, which is no more than its sampled range plus a tenth of the largest |ff_k|
    per side."""
    hull = feedforward_hull(planned.model, planned.reference, DURATION)
    times = np.concatenate([[0.0, DURATION], np.random.default_rng(4).uniform(0.0, DURATION, 500)])
    qd, qd_dot, qd_ddot = planned.reference.evaluate(times)
    ff = np.array([feedforward(planned.model, *row) for row in zip(qd, qd_dot, qd_ddot)])
    assert np.all(np.isfinite(hull)) and np.all(hull[0] <= ff) and np.all(ff <= hull[1])
    slack = 0.1 * np.max(np.abs(ff))
    assert np.all(hull[0] >= ff.min(axis=0) - slack) and np.all(hull[1] <= ff.max(axis=0) + slack)
    assert np.max(np.abs(ff)) > 100.0  # a wrench worth enclosing: the move accelerates the platform


@pytest.mark.slow
def test_a_box_certificate_with_feedforward_bounds_every_command_of_the_run_inside_the_box(planned):
    """The box around the start that the first 0.6 s stay in: each command the compiled loop gave at a sample
    whose pose is in the box is within the proven bound, which says it includes the feedforward; without the
    feedforward's box the same bound would not hold that claim (it is smaller)."""
    run = simulate(planned, "AC")
    lo, hi = run.q.min(axis=0) - 1e-3, run.q.max(axis=0) + 1e-3
    (verdict,), _ = certify_box(planned, ["AC"], lo, hi, rel_gap=0.2, max_leaves=24)
    inside = np.all((run.q >= lo) & (run.q <= hi), axis=1)
    assert inside.sum() == len(run.q)
    assert np.all(np.abs(run.tau_cmd) <= verdict.certificate.upper), (np.abs(run.tau_cmd).max(axis=0), verdict.certificate.upper)
    assert verdict.feedforward is not None and verdict.feedforward_times == (0.0, DURATION)
    assert "feedforward wrench at every time of [0, 0.6] s" in verdict.verdict()
    plain = replace(planned, controllers=tuple(replace(c, params={**c.params, "feedforward": "none"})
                                               for c in planned.controllers))
    (without,), _ = certify_box(plain, ["AC"], lo, hi, rel_gap=0.2, max_leaves=24)
    assert without.feedforward is None and np.max(without.certificate.upper) < np.max(verdict.certificate.upper)


def test_the_workspace_map_still_refuses_a_feedforward_along_a_reference_by_name(planned):
    with pytest.raises(ValidationError, match=r"controller 'AC'\.feedforward.*stewart certify --box does"):
        box_gains(planned, "AC")
    assert box_gains(planned, "AC", feedforward=True) is not None


@pytest.mark.slow
def test_certify_box_on_a_tracking_scenario_with_feedforward_says_what_it_includes(tmp_path):
    q = "0.59,0.39,1.19,0.39,0.99,-0.01"
    res = runner.invoke(app, ["certify", "paper-planned", "--controller", "AC", "--box", q,
                              "0.61,0.41,1.21,0.41,1.01,0.01", "--max-leaves", "8", "--rel-gap", "1",
                              "--set", "task.duration=5.5"])  # the impulse at 5 s stays inside the run
    assert res.exit_code in (0, 3), res.output
    text = " ".join(res.output.split())
    assert "certified over the box" in text and "feedforward wrench at every time of [0, 5.5] s" in text
