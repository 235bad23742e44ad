"""Figures of runs: tracking errors (the angles in degrees), leg forces against the limit, and the gravity estimates.

Drawn for speed (it is part of every `stewart run`): matplotlib is imported on first use and only
its Agg canvas (no pyplot, no display, no global figure registry), the margins are fixed instead of
computed by a layout engine, titles sit at a fixed height (matplotlib would otherwise measure every
axis's tick labels once more to place them), and the log axes are labelled without mathtext (whose
parser costs a quarter of a second to build). The content is that of the constrained-layout figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .._internal.styles import LIMIT_STYLE, controller_style

__all__ = ["run_figure", "AXIS_LABELS", "RUN_AXIS_LABELS", "MAX_POINTS"]

AXIS_LABELS = ("X [m]", "Y [m]", "Z [m]", "beta [rad]", "gamma [rad]", "delta [rad]")
#: The run figure's labels: angles in degrees, as a person reads them (the tables keep rad).
RUN_AXIS_LABELS = ("X [m]", "Y [m]", "Z [m]", "beta (roll) [deg]", "gamma (pitch) [deg]", "delta (yaw) [deg]")
#: Points drawn per line at most: a figure 13 inches wide shows no more, and drawing fewer is what
#: makes the figure quick (a 4 s run has 8001 samples).
MAX_POINTS = 2000


def _thin(t: np.ndarray, *ys: np.ndarray):
    """Every k-th sample, k such that at most MAX_POINTS remain (the last sample kept)."""
    step = max(1, int(np.ceil(len(t) / MAX_POINTS)))
    idx = np.r_[np.arange(0, len(t), step), len(t) - 1] if len(t) else np.arange(0)
    idx = np.unique(idx)
    return (t[idx],) + tuple(y[idx] for y in ys)


def run_figure(results: Sequence, force_limit: float, path: Path, phi_true=None,
               phi_bounds=None, title: str = "") -> Path:
    """One figure per scenario: errors per axis, the largest error in m and in rad (log), cond_F(J),
    the leg forces on linear axes with the limit drawn (and an inset on the forces when they stay
    far below it), and the gravity estimates. Each controller keeps its style
    (:func:`stewart._internal.styles.controller_style`).

    Parameters
    ----------
    results : sequence of SimResult
    force_limit : float [N]
    path : Path
        Output file; the suffix picks the format (``.png``, ``.svg``).
    phi_true : array_like, shape (3,), optional [kg]
        The plant's true masses, drawn as thin black lines.
    phi_bounds : tuple of array_like, optional [kg]
        (phi_min, phi_max), drawn as grey dotted lines.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    # a fixed title height; the pad clears a y axis's offset text ("1e-6") where matplotlib would
    # have raised the title above it
    with matplotlib.rc_context({"axes.titley": 1.0, "axes.titlepad": 15}):
        fig = Figure(figsize=(13, 15))
        FigureCanvasAgg(fig)
        _draw(fig, results, force_limit, phi_true, phi_bounds, title)
        fig.savefig(Path(path), dpi=100)
    return Path(path)


def _draw(fig, results: Sequence, force_limit: float, phi_true, phi_bounds, title: str) -> None:
    """The panels of :func:`run_figure` on ``fig``, 13 x 15 inches: margins fixed in figure
    fractions, wide enough for six-digit force labels."""
    from matplotlib.ticker import LogFormatter
    grid = fig.add_gridspec(5, 3, left=0.085, right=0.985, bottom=0.035, top=0.945, wspace=0.25, hspace=0.45)
    err_axes = [fig.add_subplot(grid[j // 3, j % 3]) for j in range(6)]
    ax_m, ax_rad, ax_cond = (fig.add_subplot(grid[2, k]) for k in range(3))
    ax_tau = fig.add_subplot(grid[3, :])
    phi_axes = [fig.add_subplot(grid[4, k]) for k in range(3)]
    peak = 0.0
    for res in results:
        style = controller_style(res.controller, res.meta.get("type") if hasattr(res, "meta") else None)
        tab = res.table
        E = np.column_stack([tab[f"e_{a}"] for a in ("X", "Y", "Z", "beta", "gamma", "delta")])
        E[:, 3:] = np.degrees(E[:, 3:])  # drawn in degrees
        t, E, tau, phi, cond = _thin(tab["t"], E, np.column_stack([tab[f"tau_{i}"] for i in range(1, 7)]),
                                     np.column_stack([tab[f"phi_hat_{k}"] for k in range(1, 4)]), tab["cond_J"])
        for j, ax in enumerate(err_axes):
            ax.plot(t, E[:, j], label=res.controller, lw=1.2, **style)
        with np.errstate(invalid="ignore"):
            ax_m.semilogy(t, np.maximum(np.nanmax(np.abs(E[:, :3]), axis=1), 1e-12), label=res.controller, **style)
            ax_rad.semilogy(t, np.maximum(np.nanmax(np.abs(E[:, 3:]), axis=1), 1e-12), label=res.controller, **style)
        ax_cond.plot(t, cond, label=res.controller, **style)
        for i in range(6):
            ax_tau.plot(t, tau[:, i], lw=0.8, alpha=0.8, label=res.controller if i == 0 else None, **style)
        if np.any(np.isfinite(tau)):
            peak = max(peak, float(np.nanmax(np.abs(tau))))
        for k, ax in enumerate(phi_axes):
            ax.plot(t, phi[:, k], label=res.controller, **style)
    for j, ax in enumerate(err_axes):
        ax.set_title(f"error e = q - q_d, {RUN_AXIS_LABELS[j]}")
        ax.set_ylabel(RUN_AXIS_LABELS[j])
    for ax in (ax_m, ax_rad):
        ax.yaxis.set_major_formatter(LogFormatter(labelOnlyBase=True))  # "1e-04", not mathtext's 10^-4
    ax_m.set_title("max |e| over X, Y, Z [m] (log)")
    ax_m.set_ylabel("[m]")
    ax_rad.set_title("max |e| over beta, gamma, delta [deg] (log)")
    ax_rad.set_ylabel("[deg]")
    ax_cond.set_title("cond_F(J) at the sampled pose [1]")
    for sign in (1, -1):
        ax_tau.axhline(sign * force_limit, **LIMIT_STYLE)
    ax_tau.set_title(f"applied leg forces, six legs per controller [N]; limit +-{force_limit:.3g} N (black)")
    ax_tau.set_ylabel("tau [N]")
    ax_tau.set_ylim(-1.08 * max(force_limit, peak), 1.08 * max(force_limit, peak))
    if 0 < peak < 0.2 * force_limit:  # the forces are a thin band next to the limit: show them too
        inset = ax_tau.inset_axes([0.62, 0.56, 0.36, 0.4])
        for line in ax_tau.get_lines()[: len(results) * 6]:
            inset.plot(line.get_xdata(), line.get_ydata(), lw=0.6, color=line.get_color(), ls=line.get_linestyle())
        inset.set_ylim(-1.1 * peak, 1.1 * peak)
        inset.set_title(f"detail: +-{1.1 * peak:.3g} N", fontsize=8, pad=3)
        inset.tick_params(labelsize=7)
    for k, ax in enumerate(phi_axes):
        ax.set_title(("m_top", "m_lower", "m_upper")[k] + " estimate [kg]")
        ax.set_ylabel("[kg]")
        if phi_true is not None:
            ax.axhline(phi_true[k], color="k", lw=0.8, label="true")
        if phi_bounds is not None:
            for b in phi_bounds:
                ax.axhline(b[k], color="0.5", ls=":", lw=0.8)
    for ax in err_axes + [ax_m, ax_rad, ax_cond, ax_tau] + phi_axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    err_axes[0].legend()
    ax_tau.legend(loc="lower left")
    phi_axes[0].legend()
    if title:
        fig.suptitle(title, y=0.99)
