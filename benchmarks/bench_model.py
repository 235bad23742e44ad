"""Median wall time per call of the model kernels: NumPy reference vs the compiled (numba) path.

    .venv/bin/python benchmarks/bench_model.py [--preset mathworks] [--repeats 15] [--cold]

Columns (microseconds; batched columns per state, N = 1000 states):

* ``numpy``        the reference (stewart.kinematics / stewart.dynamics), one state per call;
* ``fast``         the facade (stewart.fast) with one state: argument conversion, shape checks,
                   output allocation, then the kernel;
* ``raw _into``    the compiled kernel called directly from Python with preallocated outputs
                   (stewart._jit.kernels.*_into): only numba's dispatch and the kernel;
* ``fast batch``   the facade with q of shape (N, 6), divided by N;
* ``raw batch``    the batched kernel (*_batch_into) with preallocated outputs, divided by N.

Every cell is the median over ``--repeats`` timing runs (time.perf_counter through timeit, each
run long enough to last about 20 ms). The first call of each compiled kernel (compilation, or
loading numba's on-disk cache) is excluded from the medians and reported separately; ``--cold``
points numba at an empty cache directory first, so that the warm-up line shows true compile times.

Target: forward dynamics <= 3 us per single-state evaluation, compiled.
"""

from __future__ import annotations

import argparse
import os
import platform as _platform
import sys
import tempfile
import time
import timeit


def _parse():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="mathworks", choices=["mathworks", "liu_6_3"])
    ap.add_argument("--repeats", type=int, default=15, help="timing runs per cell (median quoted)")
    ap.add_argument("--batch", type=int, default=1000, help="states in the batched columns")
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--cold", action="store_true",
                    help="compile from scratch (empty NUMBA_CACHE_DIR) so warm-up = compile time")
    return ap.parse_args()


ARGS = _parse()
if ARGS.cold:  # must happen before numba is imported
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="stewart-bench-numba-")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from stewart import fast  # noqa: E402
from stewart._jit import kernels as K  # noqa: E402
from stewart._jit.packed_dynamics import _rhs, _terms_outlined  # noqa: E402
from stewart.dynamics import bias_forces, forward_dynamics, gravity, gravity_regressor, mass_matrix  # noqa: E402
from stewart.kinematics import jacobian  # noqa: E402
from stewart.platform import presets  # noqa: E402

# Three kernels the package does not use, built here (not cached, so that their first call below is
# always a compile): all five terms of the model in one pass (one state, and a batch), and the forward
# dynamics with LAPACK's solve in place of the 6x6 Cholesky, which shows the cost that motivated it.


@numba.njit(cache=False, fastmath=False)
def terms_into(model, q, qdot, J, M, h, G, Y):
    """J (6, 6), M (6, 6), h (6,), G (6,) and Y (6, 3) at one state, in one pass sharing the geometry."""
    _terms_outlined(model, q, qdot, K._workspace(), J, M, h, G, Y)


@numba.njit(cache=False, fastmath=False)
def terms_batch_into(model, Q, Qdot, J, M, h, G, Y):
    """:func:`terms_into` at every state, into (N, 6, 6), (N, 6, 6), (N, 6), (N, 6), (N, 6, 3)."""
    ws = K._workspace()
    for n in range(Q.shape[0]):
        _terms_outlined(model, Q[n], Qdot[n], ws, J[n], M[n], h[n], G[n], Y[n])


@numba.njit(cache=False, fastmath=False)
def forward_dynamics_lapack_into(model, q, qdot, tau, qddot):
    """q'' as ``K.forward_dynamics_into``, solving with np.linalg.solve (LAPACK dgesv)."""
    ws = K._workspace()
    h, G, rhs, J, M, Y = ws[9], ws[10], ws[11], ws[12], ws[13], ws[15]
    _terms_outlined(model, q, qdot, ws, J, M, h, G, Y)
    _rhs(J, tau, h, G, rhs)
    qddot[:] = np.linalg.solve(M, rhs)

TARGET_US = 3.0
RUN_SECONDS = 0.02


def median_us(stmt: str, env: dict, per: int = 1) -> float:
    """Median microseconds per call of ``stmt`` (divided by ``per`` for batched calls)."""
    timer = timeit.Timer(stmt, globals=env, timer=time.perf_counter)
    number, t = 1, 0.0
    while True:  # calls per run so that one run lasts about RUN_SECONDS
        t = timer.timeit(number)
        if t >= RUN_SECONDS:
            break
        number = max(number * 2, int(number * RUN_SECONDS / max(t, 1e-9) * 1.1))
    runs = timer.repeat(repeat=ARGS.repeats, number=number)
    return float(np.median(runs)) / number / per * 1e6


def first_call_ms(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return (time.perf_counter() - t0) * 1e3


def check_local_kernels(model, q, qd, tau, Q, Qd) -> None:
    """The kernels built here compute what the package's do (else their timings mean nothing)."""
    J, M, h, G, Y = np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(6), np.empty((6, 3))
    terms_into(model, q, qd, J, M, h, G, Y)
    for name, got, args, shape in (("J", J, (q,), (6, 6)), ("M", M, (q,), (6, 6)), ("h", h, (q, qd), (6,)),
                                   ("G", G, (q,), (6,)), ("Y", Y, (q,), (6, 3))):
        want = np.empty(shape)
        kernel = {"J": K.jacobian_into, "M": K.mass_matrix_into, "h": K.bias_forces_into, "G": K.gravity_into,
                  "Y": K.gravity_regressor_into}[name]
        kernel(model, *args, want)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9, err_msg=f"terms_into: {name}")
    n = Q.shape[0]
    Mb = np.empty((n, 6, 6))
    terms_batch_into(model, Q, Qd, np.empty((n, 6, 6)), Mb, np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6, 3)))
    Mw = np.empty((n, 6, 6))
    K.mass_matrix_batch_into(model, Q, Mw)
    np.testing.assert_allclose(Mb, Mw, rtol=1e-12, atol=1e-9, err_msg="terms_batch_into: M")
    a, b = np.empty(6), np.empty(6)
    forward_dynamics_lapack_into(model, q, qd, tau, a)
    K.forward_dynamics_into(model, q, qd, tau, b)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9, err_msg="forward_dynamics_lapack_into")


def main() -> None:
    p = getattr(presets, ARGS.preset)()
    model = fast.packed(p)
    rng = np.random.default_rng(ARGS.seed)
    N = ARGS.batch
    Q = rng.uniform(-0.3, 0.3, (N, 6))
    Qd = rng.uniform(-1.0, 1.0, (N, 6))
    Tau = rng.uniform(-2e4, 2e4, (N, 6))
    q, qd, tau = Q[0].copy(), Qd[0].copy(), Tau[0].copy()

    o66, o6, o63 = np.empty((6, 6)), np.empty(6), np.empty((6, 3))
    o66b, o66c, o6b = np.empty((6, 6)), np.empty((6, 6)), np.empty(6)
    B66, B6, B63 = np.empty((N, 6, 6)), np.empty((N, 6)), np.empty((N, 6, 3))
    B66b, B6b, B6c = np.empty((N, 6, 6)), np.empty((N, 6)), np.empty((N, 6))

    # -- warm-up: the first call of every compiled kernel (compile or cache load) --------------
    warm = [
        ("jacobian_into", first_call_ms(K.jacobian_into, model, q, o66)),
        ("mass_matrix_into", first_call_ms(K.mass_matrix_into, model, q, o66)),
        ("bias_forces_into", first_call_ms(K.bias_forces_into, model, q, qd, o6)),
        ("gravity_regressor_into", first_call_ms(K.gravity_regressor_into, model, q, o63)),
        ("gravity_into", first_call_ms(K.gravity_into, model, q, o6)),
        ("terms_into (here, compiled)", first_call_ms(terms_into, model, q, qd, o66, o66b, o6, o6b, o63)),
        ("forward_dynamics_into", first_call_ms(K.forward_dynamics_into, model, q, qd, tau, o6)),
        ("forward_dynamics_lapack_into (here)", first_call_ms(forward_dynamics_lapack_into, model, q, qd, tau, o6)),
        ("jacobian_batch_into", first_call_ms(K.jacobian_batch_into, model, Q, B66)),
        ("mass_matrix_batch_into", first_call_ms(K.mass_matrix_batch_into, model, Q, B66)),
        ("bias_forces_batch_into", first_call_ms(K.bias_forces_batch_into, model, Q, Qd, B6)),
        ("gravity_regressor_batch_into", first_call_ms(K.gravity_regressor_batch_into, model, Q, B63)),
        ("gravity_batch_into", first_call_ms(K.gravity_batch_into, model, Q, B6)),
        ("terms_batch_into (here, compiled)", first_call_ms(terms_batch_into, model, Q, Qd, B66, B66b, B6, B6b, B63)),
        ("forward_dynamics_batch_into", first_call_ms(K.forward_dynamics_batch_into, model, Q, Qd, Tau, B6)),
    ]
    # the facade's own first calls (its kernels are now loaded; this is conversion + dispatch)
    for fn, args in [(fast.jacobian, (p, q)), (fast.forward_dynamics, (p, q, qd, tau)),
                     (fast.forward_dynamics, (p, Q, Qd, Tau))]:
        fn(*args)

    check_local_kernels(model, q, qd, tau, Q, Qd)
    env = dict(p=p, model=model, q=q, qd=qd, tau=tau, Q=Q, Qd=Qd, Tau=Tau, K=K, fast=fast,
               terms_into=terms_into, terms_batch_into=terms_batch_into,
               forward_dynamics_lapack_into=forward_dynamics_lapack_into,
               o66=o66, o66b=o66b, o66c=o66c, o6=o6, o6b=o6b, o63=o63,
               B66=B66, B66b=B66b, B6=B6, B6b=B6b, B6c=B6c, B63=B63,
               jacobian=jacobian, mass_matrix=mass_matrix, bias_forces=bias_forces,
               gravity=gravity, gravity_regressor=gravity_regressor,
               forward_dynamics=forward_dynamics)

    rows = [
        # label, numpy, fast single, raw single, fast batch, raw batch
        ("J  jacobian",
         "jacobian(p, q)", "fast.jacobian(p, q)", "K.jacobian_into(model, q, o66)",
         "fast.jacobian(p, Q)", "K.jacobian_batch_into(model, Q, B66)"),
        ("M  mass_matrix",
         "mass_matrix(p, q)", "fast.mass_matrix(p, q)", "K.mass_matrix_into(model, q, o66)",
         "fast.mass_matrix(p, Q)", "K.mass_matrix_batch_into(model, Q, B66)"),
        ("h  bias_forces",
         "bias_forces(p, q, qd)", "fast.bias_forces(p, q, qd)", "K.bias_forces_into(model, q, qd, o6)",
         "fast.bias_forces(p, Q, Qd)", "K.bias_forces_batch_into(model, Q, Qd, B6)"),
        ("Y  gravity_regressor",
         "gravity_regressor(p, q)", "fast.gravity_regressor(p, q)", "K.gravity_regressor_into(model, q, o63)",
         "fast.gravity_regressor(p, Q)", "K.gravity_regressor_batch_into(model, Q, B63)"),
        ("G  gravity",
         "gravity(p, q)", "fast.gravity(p, q)", "K.gravity_into(model, q, o6)",
         "fast.gravity(p, Q)", "K.gravity_batch_into(model, Q, B6)"),
        ("J,M,h,G,Y  terms_into",
         "jacobian(p, q); mass_matrix(p, q); bias_forces(p, q, qd); gravity(p, q); gravity_regressor(p, q)",
         None, "terms_into(model, q, qd, o66, o66b, o6, o6b, o63)",
         None, "terms_batch_into(model, Q, Qd, B66, B66b, B6, B6b, B63)"),
        ("qdd forward_dynamics",
         "forward_dynamics(p, q, qd, tau)", "fast.forward_dynamics(p, q, qd, tau)",
         "K.forward_dynamics_into(model, q, qd, tau, o6)",
         "fast.forward_dynamics(p, Q, Qd, Tau)", "K.forward_dynamics_batch_into(model, Q, Qd, Tau, B6)"),
        ("qdd  (np.linalg.solve)",
         None, None, "forward_dynamics_lapack_into(model, q, qd, tau, o6)", None, None),
    ]

    results = {}
    for label, *stmts in rows:
        cells = []
        for col, stmt in enumerate(stmts):
            if stmt is None:
                cells.append(None)
                continue
            cells.append(median_us(stmt, env, per=N if col >= 3 else 1))
        results[label] = cells

    # -- report ----------------------------------------------------------------------------
    cpu = _cpu_name()
    print(f"stewart model kernels, preset {p.name!r}; median of {ARGS.repeats} runs of ~{RUN_SECONDS * 1e3:.0f} ms "
          f"each, time.perf_counter")
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, numba {numba.__version__}, "
          f"{_platform.machine()} {cpu}")
    print()
    head = ["kernel", "numpy", "fast", "raw _into", "fast batch", "raw batch", "numpy/raw"]
    print(f"{head[0]:<24}{head[1]:>10}{head[2]:>10}{head[3]:>11}{head[4]:>12}{head[5]:>11}{head[6]:>11}")
    print(f"{'':<24}{'us/call':>10}{'us/call':>10}{'us/call':>11}{'us/state':>12}{'us/state':>11}{'speed-up':>11}")
    print("-" * 89)
    for label, cells in results.items():
        def f(x, w):
            return f"{'-':>{w}}" if x is None else f"{x:>{w}.2f}"
        speedup = (f"{cells[0] / cells[2]:>10.0f}x" if cells[0] is not None and cells[2] is not None
                   else f"{'-':>11}")
        print(f"{label:<24}{f(cells[0], 10)}{f(cells[1], 10)}{f(cells[2], 11)}{f(cells[3], 12)}"
              f"{f(cells[4], 11)}{speedup}")
    print()
    print("warm-up (first call of each compiled kernel, excluded above; "
          + ("compiled from scratch" if ARGS.cold else "compile, or load from numba's on-disk cache")
          + "):")
    total = 0.0
    for name, ms in warm:
        total += ms
        print(f"  {name:<32}{ms:>10.1f} ms")
    print(f"  {'total':<32}{total:>10.1f} ms")
    print()

    fd = results["qdd forward_dynamics"]
    fd_lapack = results["qdd  (np.linalg.solve)"][2]
    raw_ok, fast_ok = fd[2] <= TARGET_US, fd[1] <= TARGET_US
    print(f"target: forward dynamics <= {TARGET_US:g} us per single-state evaluation, compiled")
    print(f"  raw kernel  forward_dynamics_into : {fd[2]:.2f} us  -> {'MET' if raw_ok else 'NOT MET'}")
    print(f"  facade      fast.forward_dynamics : {fd[1]:.2f} us  -> {'MET' if fast_ok else 'NOT MET'}")
    if raw_ok and not fast_ok:
        print(f"  The facade's own Python work (np.ascontiguousarray and shape checks on three inputs, "
              f"allocating the output, the cached-model lookup) adds {fd[1] - fd[2]:.2f} us on top of the "
              f"kernel call here; the target is met by the raw kernel path: call "
              f"stewart._jit.kernels.forward_dynamics_into(fast.packed(platform), q, qdot, tau, out) "
              f"with a preallocated out in hot loops (or batch the states: {fd[4]:.2f} us/state).")
    print(f"  with np.linalg.solve instead of the 6x6 Cholesky the raw kernel takes {fd_lapack:.2f} us "
          f"(+{fd_lapack - fd[2]:.2f} us: LAPACK call overhead at 6x6)")


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return _platform.processor() or "unknown CPU"


if __name__ == "__main__":
    main()
