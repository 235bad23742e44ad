"""The compiled laws' layouts: each kind's parameter vector and the reference rows of a sample, the one
definition that the Python side packs by, the numba loop indexes by, and the C laws read
(``stewart_layout.h`` is written from these by :func:`stewart._jit.c_core.layout_header`).

Controller description (from ``Controller.kernel_spec()``)
----------------------------------------------------------
``(kind, params, state)``. ``params`` is laid out by the kind's layout below (named fields in
order; :func:`pack_params` builds it, and the offsets are derived from the same tuple, so no
offset is counted by hand):

* ``KIND_BOUNDED`` (0), the family (17) (TCAC, AC, TPD): :data:`BOUNDED_LAYOUT`, ``state`` = ``phi_hat(3)``;
* ``KIND_PID`` (1), per-leg PID: :data:`PID_LAYOUT`, ``state`` = ``[phi(3), integral(6)]``;
* ``KIND_LINEAR_PD`` (2), linear PD with exact gravity: :data:`PD_LAYOUT`, ``state`` = ``phi(3)``.

The reference rows (``ref``, one per sample, from :meth:`stewart.control.Controller.reference_rows`)
are laid out by :data:`REF_ROWS`: q_d(t_k), q_d'(t_k), the feedforward wrench, and the legs'
reference length and rate (the PID's). With a set point the rates and the feedforward are zero,
and each law reduces to its regulator exactly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["KIND_BOUNDED", "KIND_PID", "KIND_LINEAR_PD", "KINDS", "BOUNDED_LAYOUT", "PID_LAYOUT", "PD_LAYOUT", "LAYOUTS",
           "STATE_SIZES", "layout_offsets", "pack_params", "REF_ROWS", "REF_QD", "REF_QD_DOT", "REF_FF", "REF_LD",
           "REF_LD_DOT", "FK_TOL", "FK_MAX_ITER", "DEMO_LAYOUT"]

KIND_BOUNDED, KIND_PID, KIND_LINEAR_PD = 0, 1, 2

#: (field, length) of each kind's parameter vector, in order.
BOUNDED_LAYOUT = (("LP1", 6), ("LP2", 6), ("LD", 6), ("KP1", 6), ("KP2", 6), ("KD", 6), ("alpha", 1),
                  ("epsilon", 1), ("Gamma", 3), ("phi_min", 3), ("phi_max", 3), ("adaptive", 1))
PID_LAYOUT = (("Kp", 1), ("Ki", 1), ("Kd", 1))
PD_LAYOUT = (("KP", 6), ("KD", 6))

#: The reference rows of one sample, each 6 long: ``ref[REF_QD]`` is q_d(t_k) [m, rad],
#: ``ref[REF_QD_DOT]`` q_d'(t_k), ``ref[REF_FF]`` the feedforward wrench [N, N m],
#: ``ref[REF_LD]`` and ``ref[REF_LD_DOT]`` the legs' reference lengths [m] and rates [m/s].
REF_ROWS = ("qd", "qd_dot", "ff", "L_d", "L_d_dot")
REF_QD, REF_QD_DOT, REF_FF, REF_LD, REF_LD_DOT = range(len(REF_ROWS))

#: Leg-length sensing's forward kinematics (the C core's ``stewart_forward_kinematics``): converged when
#: max |L(q) - L_measured| <= FK_TOL [m], within FK_MAX_ITER damped Newton steps.
FK_TOL, FK_MAX_ITER = 1e-11, 50

#: The MathWorks demo's motion in the C core (``stewart_demo_reference``): its frequency [rad/s], centred (1.0 or
#: 0.0), the ramp's rise time [s], the lift added to Z [m], the amplitudes of X, Y, Z [m] and of roll, pitch, yaw [rad].
DEMO_LAYOUT = (("omega", 1), ("centred", 1), ("ramp", 1), ("lift", 1), ("position", 3), ("angle", 3))

#: Each kind's name in C (``STEWART_KIND_<name>``), its layout and its state's length.
KINDS = {KIND_BOUNDED: "BOUNDED", KIND_PID: "PID", KIND_LINEAR_PD: "LINEAR_PD"}
LAYOUTS = {KIND_BOUNDED: BOUNDED_LAYOUT, KIND_PID: PID_LAYOUT, KIND_LINEAR_PD: PD_LAYOUT}
STATE_SIZES = {KIND_BOUNDED: 3, KIND_PID: 9, KIND_LINEAR_PD: 3}


def layout_offsets(layout) -> dict[str, int]:
    """Each field's first index in the parameter vector."""
    out, at = {}, 0
    for name, size in layout:
        out[name] = at
        at += size
    return out


def pack_params(layout, **fields) -> np.ndarray:
    """The parameter vector of ``layout`` from its fields (each a scalar or an array of its length).

    Raises
    ------
    ValueError
        A field is missing, extra, or of the wrong length (a programming error, not user input).
    """
    names = [name for name, _ in layout]
    if set(fields) != set(names):
        raise ValueError(f"fields {sorted(fields)} != layout {names}")
    parts = []
    for name, size in layout:
        v = np.atleast_1d(np.asarray(fields[name], dtype=float))
        if v.shape != (size,):
            raise ValueError(f"{name}: shape {v.shape}, layout wants ({size},)")
        parts.append(v)
    return np.concatenate(parts)

