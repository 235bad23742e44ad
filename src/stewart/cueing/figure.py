"""The cueing figure: demanded against delivered specific force and angular rate per axis (with the tilt's share of
the force), the leg lengths against the stroke and the leg forces against the limit."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["cue_figure"]

_AXES = ("x", "y", "z")


def cue_figure(cue, check, platform, path: Path, title: str = "", kappa=None, f_tilt=None) -> Path:
    """Draw ``cue`` (:class:`~stewart.cueing.washout.Cue`) and its ``check``
    (:class:`~stewart.cueing.check.MotionCheck`) on ``platform`` into ``path`` (.png or .svg); with ``kappa`` (n,)
    below 1 somewhere, the governor's scale over the leg lengths; ``f_tilt`` (n, 3): the tilt's share as delivered
    (default the classical cue's)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(14, 11))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(3, 6)
    f_tilt = cue.f_tilt if f_tilt is None else f_tilt
    for j in range(3):
        ax = fig.add_subplot(grid[0, 2 * j:2 * j + 2])
        ax.plot(cue.t, cue.f_demanded[:, j], color="0.2", lw=1.0, label="demanded (scaled, limited)")
        ax.plot(check.t, check.f_delivered[:, j], color="tab:red", lw=0.9, label="delivered at the eye point")
        if j < 2:
            ax.plot(cue.t, f_tilt[:, j], color="tab:blue", lw=0.8, ls="--",
                    label="tilt coordination's share")
        ax.set_title(f"specific force f_{_AXES[j]} [m/s^2]")
        if j == 0:
            ax.legend(fontsize=7, loc="best")
        ax = fig.add_subplot(grid[1, 2 * j:2 * j + 2])
        ax.plot(cue.t, cue.omega_demanded[:, j], color="0.2", lw=1.0, label="demanded (scaled)")
        ax.plot(check.t, check.omega_delivered[:, j], color="tab:red", lw=0.9, label="delivered")
        ax.set_title(f"angular rate omega_{_AXES[j]} [rad/s]")
        if j == 0:
            ax.legend(fontsize=7, loc="best")
    ax = fig.add_subplot(grid[2, :3])
    ax.plot(check.t, check.L, lw=0.8)
    if platform.stroke is not None:
        for limit in platform.stroke:
            ax.axhline(limit, color="k", lw=0.8, ls=":")
    ax.set_title("leg lengths [m]" + (" (stroke dotted)" if platform.stroke is not None else ""))
    ax.set_xlabel("t [s]")
    if kappa is not None and np.any(kappa < 1.0):
        scale = ax.twinx()
        scale.plot(cue.t, kappa, color="0.4", lw=1.2, ls="--")
        scale.set_ylim(0.0, 1.05)
        scale.set_ylabel("governor's scale (dashed)", fontsize=8)
    ax = fig.add_subplot(grid[2, 3:])
    ax.plot(check.t, check.tau, lw=0.8)
    for limit in (-platform.force_limit, platform.force_limit):
        ax.axhline(limit, color="k", lw=0.8, ls=":")
    peak = np.nanmax(np.abs(check.tau)) if np.isfinite(check.tau).any() else platform.force_limit
    ax.set_ylim(-1.15 * max(peak, 1.0), 1.15 * max(peak, 1.0))
    ax.set_title("leg forces of exact tracking [N] (an estimate; limit dotted when in range)")
    ax.set_xlabel("t [s]")
    for a in fig.axes:
        a.grid(True, color="0.9", lw=0.5)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.06, right=0.98, top=0.93, bottom=0.06, hspace=0.35, wspace=0.6)
    fmt = Path(path).suffix.lower().lstrip(".") or "png"
    fig.savefig(Path(path), dpi=90, metadata={"Software": None} if fmt == "png" else {"Date": None})
    return Path(path)
