"""Figures of runs: tracking errors, leg forces against the limit, and the gravity estimates."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["run_figure", "AXIS_LABELS"]

AXIS_LABELS = ("X [m]", "Y [m]", "Z [m]", "beta [rad]", "gamma [rad]", "delta [rad]")
_STYLES = ("-", "--", ":", "-.")


def run_figure(results: Sequence, force_limit: float, path: Path, phi_true=None,
               phi_bounds=None, title: str = "") -> Path:
    """One figure per scenario: errors (linear and log |e|), forces with the limit, estimates.

    Parameters
    ----------
    results : sequence of SimResult
        Drawn solid, dashed, dotted, ... in order.
    force_limit : float [N]
    path : Path
        Output file; the suffix picks the format (``.png``, ``.svg``).
    phi_true : array_like, shape (3,), optional [kg]
        The plant's true masses, drawn as thin black lines.
    phi_bounds : tuple of array_like, optional [kg]
        (phi_min, phi_max), drawn as grey dotted lines.
    """
    fig, axes = plt.subplots(4, 3, figsize=(13, 12), constrained_layout=True)
    for r_i, res in enumerate(results):
        ls = _STYLES[r_i % len(_STYLES)]
        t = res.table["t"]
        err_norm = np.max(np.abs(np.column_stack([res.table[k] for k in res.table if k.startswith("e_")])), axis=1)
        for j, key in enumerate(("e_X", "e_Y", "e_Z", "e_beta", "e_gamma", "e_delta")):
            ax = axes[j // 3, j % 3]
            ax.plot(t, res.table[key], ls, label=res.controller, lw=1.2)
            ax.set_title(f"error {AXIS_LABELS[j]}")
        ax = axes[2, 0]
        ax.semilogy(t, np.maximum(err_norm, 1e-12), ls, label=res.controller)
        ax.set_title("max |error| (log)")
        ax = axes[2, 1]
        for i in range(6):
            ax.plot(t, res.table[f"tau_{i + 1}"], ls, lw=0.8, color=f"C{i}",
                    label=f"{res.controller} leg {i + 1}" if r_i == 0 else None)
        ax.set_title("applied leg forces [N]")
        for k in range(3):
            ax = axes[3, k] if k < 3 else None
            ax.plot(t, res.table[f"phi_hat_{k + 1}"], ls, label=res.controller)
            ax.set_title(("m_top", "m_lower", "m_upper")[k] + " estimate [kg]")
        axes[2, 2].plot(t, res.table["cond_J"], ls, label=res.controller)
        axes[2, 2].set_title("cond_F(J) at the sampled pose")
    axes[2, 1].axhline(force_limit, color="k", lw=0.8)
    axes[2, 1].axhline(-force_limit, color="k", lw=0.8)
    for k in range(3):
        if phi_true is not None:
            axes[3, k].axhline(phi_true[k], color="k", lw=0.8, label="true")
        if phi_bounds is not None:
            for b in phi_bounds:
                axes[3, k].axhline(b[k], color="0.5", ls=":", lw=0.8)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0, 0].legend()
    axes[3, 0].legend()
    if title:
        fig.suptitle(title)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
