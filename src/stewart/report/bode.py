"""The reference-to-pose and reference-to-force Bode figure of a linearised closed loop
(:meth:`stewart.analysis.linearize.Linearization.reference_response`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.linearize import tracking_bandwidth  # re-exported: the figure's companion number

__all__ = ["reference_bode_figure", "tracking_bandwidth"]

_AXES = ("X", "Y", "Z", "beta", "gamma", "delta")


def reference_bode_figure(lin, path: Path, freq_hz=None, title: str = "") -> Path:
    """Draw |H_q[j, j]| and its phase for each axis j, and the largest leg force per unit reference
    ``max_i |H_tau[i, j]|``, against frequency; write ``path`` (.png or .svg, the same bytes each time).

    Parameters
    ----------
    lin : Linearization
        A closed loop (``stewart.linearize(..., controller)``).
    path : Path
    freq_hz : array_like, optional [Hz]
        Default: 200 points from 0.01 Hz to 100 Hz, log spaced.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    f = np.logspace(-2, 2, 200) if freq_hz is None else np.asarray(freq_hz, dtype=float)
    pose, force = lin.reference_response(2 * np.pi * f)
    diag = pose[:, np.arange(6), np.arange(6)]
    with matplotlib.rc_context({"axes.titley": 1.0, "axes.titlepad": 6}):
        fig = Figure(figsize=(11, 9))
        FigureCanvasAgg(fig)
        ax = fig.subplots(3, 1, sharex=True)
        colors = [f"C{j}" for j in range(6)]
        for j, name in enumerate(_AXES):
            unit = "m/m" if j < 3 else "rad/rad"
            ax[0].semilogx(f, 20 * np.log10(np.abs(diag[:, j])), color=colors[j], label=f"{name} [{unit}]")
            ax[1].semilogx(f, np.degrees(np.unwrap(np.angle(diag[:, j]))), color=colors[j])
            leg_unit = "N/m" if j < 3 else "N/rad"
            ax[2].loglog(f, np.abs(force[:, :, j]).max(axis=1), color=colors[j], label=f"per {name} [{leg_unit}]")
        ax[0].axhline(-3, color="0.5", lw=0.8, ls=":")
        ax[0].set_ylabel("|q_j / q_d,j| [dB]")
        ax[0].legend(fontsize=8, ncol=3, loc="lower left")
        ax[0].set_title(title or f"{lin.controller}: reference to pose and to leg force, linearised at q_d")
        ax[1].set_ylabel("phase [deg]")
        ax[2].set_ylabel("max_i |tau_i / q_d,j|")
        ax[2].set_xlabel("frequency [Hz]")
        ax[2].legend(fontsize=8, ncol=3, loc="upper left")
        for a in ax:
            a.grid(True, which="both", color="0.9", lw=0.5)
        fig.subplots_adjust(left=0.1, right=0.97, top=0.95, bottom=0.07, hspace=0.15)
        fmt = Path(path).suffix.lower().lstrip(".") or "png"
        metadata = {"Software": None} if fmt == "png" else {"Date": None}
        fig.savefig(Path(path), dpi=100, metadata=metadata)
    return Path(path)
