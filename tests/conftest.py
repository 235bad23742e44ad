import sys
import weakref
from pathlib import Path

import numpy as np
import pytest
import typer
import typer.testing

import stewart as st

sys.path.insert(0, str(Path(__file__).parent))  # for the appendix transcription helper

PRESET_FACTORIES = {"mathworks": st.presets.mathworks, "liu-6-3": st.presets.liu_6_3}


@pytest.fixture(params=sorted(PRESET_FACTORIES))
def platform(request):
    return PRESET_FACTORIES[request.param]()


def random_poses(n, seed, trans=0.3, rot=0.3):
    """Seeded poses in the box +-trans [m], +-rot [rad] about home, shape (n, 6)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, 6)) * np.array([trans] * 3 + [rot] * 3)


def random_states(n, seed, vel=1.0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, (n, 6)) * 0.3
    qdot = rng.uniform(-vel, vel, (n, 6))
    return q, qdot


def read_csv_columns(path) -> dict:
    """A result CSV read back independently of the package's loader (pyarrow): the csv module for
    the header, numpy's parser for the numbers (every float in its shortest exact form, nan and inf
    included). Column name -> 1-D array."""
    import csv
    with open(path, newline="") as fh:
        header = next(csv.reader(fh))
    numbers = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: numbers[:, i] for i, h in enumerate(header)}


def unforced_energy_drift(platform, x, steps, dt=1e-4, every=250):
    """RK4 with tau = 0 from the state x (12,) on the compiled forward dynamics: the largest |T + V - E0|
    met every ``every`` steps [J], E0, the initial kinetic energy T0 [J] and the final state."""
    from stewart import fast
    from stewart._jit.kernels import forward_dynamics_into
    model = fast.packed(platform)
    zero, acc = np.zeros(6), np.empty(6)

    def f(x):
        assert forward_dynamics_into(model, x[:6], x[6:], zero, acc)
        return np.concatenate([x[6:], acc])

    E0, T0 = st.total_energy(platform, x[:6], x[6:]), st.kinetic_energy(platform, x[:6], x[6:])
    worst = 0.0
    for k in range(steps):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if k % every == every - 1:
            worst = max(worst, abs(st.total_energy(platform, x[:6], x[6:]) - E0))
    return worst, E0, T0, x


def rel_err(a, b):
    """max |a - b| / max |b|: the relative error measure used throughout the tests."""
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


#: The click command built for each Typer app, with the shape of the app it was built from.
_BUILT: "weakref.WeakKeyDictionary[typer.Typer, tuple]" = weakref.WeakKeyDictionary()
_build_command = typer.testing._get_command


def _kept_command(app: typer.Typer):
    """typer's ``_get_command``, built once per app (and again only if commands were added since).

    ``typer.testing.CliRunner.invoke`` rebuilds the click command from the Typer app on each call:
    about 10 ms of CPU for ``stewart.cli.app``, more than most refusals take to run, and the suite
    invokes the CLI in-process thousands of times. The command depends on the app's registered
    commands, groups and callback alone, so one build serves every call while those stay the same
    (click makes a fresh context for each run). Kept by the app object itself (a weak key), never by
    its id, which a later app may reuse.
    """
    shape = (len(app.registered_commands), len(app.registered_groups), app.registered_callback)
    kept = _BUILT.get(app)
    if kept is None or kept[0] != shape:
        kept = _BUILT[app] = (shape, _build_command(app))
    return kept[1]


# Every CliRunner of every test module (xdist workers import this file too) goes through it.
typer.testing._get_command = _kept_command
#: The name some tests import; every typer CliRunner now keeps its commands (above).
CachedCliRunner = typer.testing.CliRunner


#: The paper's Section 4 poses (with the twist error mirrored, as in the `paper` scenario).
PAPER_Q0 = np.array([0.6, 0.4, 1.2, 0.4, 1.0, 0.0])
PAPER_QD = np.array([0.3, 0.2, 0.6, 0.2, 0.5, 1.0])


def table1_gains(**overrides):
    """The paper's Table 1 TCAC gains as BoundedGains, with optional overrides."""
    from stewart.control.gains import BoundedGains
    base = dict(LP1=1e6, LP2=1e6, LD=4.5e4, KP1=1, KP2=1, KD=1, alpha=0.6, Gamma=5, epsilon=500,
                phi_min=[1000, 62, 31], phi_max=[1300, 108, 72], phi0=[1000, 62, 31])
    base.update(overrides)
    return BoundedGains(**base)


#: Test files that take longest on two workers (about 20 s to 3 min each), heaviest first. `make test`
#: hands whole files to its two workers in collection order (``--dist loadfile --no-loadscope-reorder``),
#: so starting with these is longest-processing-time-first scheduling: both workers end together
#: instead of one waiting for the other's last long file. Measured with ``--durations=0``; the order
#: only changes how the files are shared, never what runs.
HEAVY_FIRST = (  # by their measured time (make test, --durations=0), longest first
    "test_reproduce.py", "test_cueing_certified.py", "test_kill_matrix.py", "test_signals_more.py", "test_packaging.py",
    "test_design_cli.py",
    "test_certify_envelope.py", "test_certify_sampled.py", "test_campaign.py", "test_campaign_reliability.py",
    "test_animate.py", "test_reliability.py", "test_certify_bound.py", "test_dask_cluster.py", "test_design.py",
    "test_plugin_entry_point.py", "test_certify_tracking.py", "test_hostile_environment.py", "test_analysis_advice.py",
    "test_certify_record.py", "test_shipped_tracking.py", "test_reproduce_sensitivity.py", "test_design_tracking.py",
    "test_certify_theorem.py",
    "test_tracking.py", "test_reproduce_tracking.py", "test_sil.py", "test_export.py", "test_tightness.py",
    "test_control_types.py",
)
#: Run after everything else (none today: the wheel test, which copies the numba cache, runs early
#: enough to balance the workers; the package's warm-up has filled the cache by then).
LAST: tuple[str, ...] = ()


#: Compiles the batch and single-pose kernels of stewart.fast (the analysis functions' compiled
#: twins), which the package's warm-up leaves to their first call: about 23 s of CPU, cold.
_WARM_FAST = """\
import numpy as np
from stewart import fast, presets
platform = presets.mathworks()
for q in (np.zeros(6), np.zeros((2, 6))):
    for name in ("jacobian", "mass_matrix", "gravity", "gravity_regressor"):
        getattr(fast, name)(platform, q)
    fast.bias_forces(platform, q, q)
    fast.forward_dynamics(platform, q, q, q)
"""
_WARM_LOOP = "from stewart.simulation.warmup import warm_in_parallel\nwarm_in_parallel()\n"


def _kernels_cached() -> bool:
    from stewart import fast
    from stewart.simulation.warmup import _cached, loop_cached
    return loop_cached() and all(_cached(k) for k in (fast._jacobian_one, fast._forward_dynamics_batch))


def pytest_configure(config):
    """With workers (``-n 2``), compile numba's kernels once, before they start.

    On a fresh clone the cache is empty, and each worker would compile the same kernels at the
    same time (about two minutes of CPU each: the closed loop, the control laws and stewart.fast),
    as would every subprocess started before the cache fills. Here the package's own warm-up and
    the fast kernels compile in parallel, in subprocesses of this (the controlling) process, and
    the workers load them from the cache. With a warm cache this only checks that it is there.
    """
    import subprocess
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return  # a worker, or no workers at all: compile on first use, as ever
    try:
        if _kernels_cached():
            return
    except Exception:  # stewart does not import: the workers' tests report why
        return
    helpers = [subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL) for code in (_WARM_LOOP, _WARM_FAST)]
    for helper in helpers:
        helper.wait()


def pytest_collection_modifyitems(config, items):
    def rank(item) -> int:
        name = item.path.name
        if name in LAST:
            return len(HEAVY_FIRST) + 1
        return HEAVY_FIRST.index(name) if name in HEAVY_FIRST else len(HEAVY_FIRST)

    items.sort(key=rank)  # stable: each file's tests, and the other files, keep their order
