"""The reproduction's figures, analogues of the paper's Figs. 2-6, each saved as PNG and SVG.

As in the paper, AC is drawn solid and TCAC dashed. Any other controller of the scenarios (a pd or
pid run, say) is drawn dotted in the error, force and `paper-literal` figures; the estimate figures
show the adaptive controllers only (the others have no estimates).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..plots import AXIS_LABELS  # noqa: E402
from ..simulation import AXES  # noqa: E402

__all__ = ["fig_errors", "fig_forces", "fig_estimates", "fig_literal", "fig_long"]

_STYLE = {"AC": dict(ls="-", color="C0"), "TCAC": dict(ls="--", color="C3")}
_ORDER = ("AC", "TCAC")
_OTHER_COLOURS = ("C2", "C4", "C1", "C5", "C6", "C8", "C9")


def _names(tables: dict) -> list[str]:
    """The controllers to draw: AC and TCAC first (when present), then the others in their order."""
    return [n for n in _ORDER if n in tables] + [n for n in tables if n not in _ORDER]


def _style(name: str, tables: dict) -> dict:
    if name in _STYLE:
        return _STYLE[name]
    others = [n for n in tables if n not in _STYLE]
    return dict(ls=":", color=_OTHER_COLOURS[others.index(name) % len(_OTHER_COLOURS)])


def _thin(t: np.ndarray, y: np.ndarray, buckets: int = 1200) -> tuple[np.ndarray, np.ndarray]:
    """At most two points per bucket, the bucket's min and max: a 40 000-sample run draws as fast
    as a short one and looks the same (every peak and every dip of the log plots is kept)."""
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    edges = np.linspace(0, n, buckets + 1).astype(int)
    keep = []
    for a, b in zip(edges[:-1], edges[1:]):
        seg = y[a:b]
        finite = np.isfinite(seg)
        if not finite.any():
            keep.append(a)
            continue
        idx = np.flatnonzero(finite)
        keep += [a + idx[np.argmin(seg[idx])], a + idx[np.argmax(seg[idx])]]
    keep = np.unique(np.array(keep + [n - 1]))
    return t[keep], y[keep]


def _line(ax, t, y, *, log: bool = False, **kw):
    tt, yy = _thin(np.asarray(t), np.asarray(y))
    return (ax.semilogy if log else ax.plot)(tt, yy, **kw)


def _save(fig, stem: Path) -> list[str]:
    # Lay out once, then freeze it: otherwise each format re-runs the constrained layout.
    fig.draw_without_rendering()  # runs the layout (text extents) without rasterising
    fig.set_layout_engine("none")
    names = []
    for ext in ("png", "svg"):
        path = stem.with_suffix(f".{ext}")
        fig.savefig(path, dpi=90)
        names.append(path.name)
    plt.close(fig)
    return names


def _maxabs_err(table) -> np.ndarray:
    return np.max(np.abs(np.column_stack([table[f"e_{a}"] for a in AXES])), axis=1)


def fig_errors(tables: dict, stem: Path, title: str, mark: float | None = None) -> list[str]:
    """Fig. 2 / Fig. 5: the six tracking errors, and max |e| on a log scale (the terminal phase)."""
    fig, axes = plt.subplots(2, 4, figsize=(15, 6.5), constrained_layout=True)
    for name in _names(tables):
        t = tables[name]
        for j, a in enumerate(AXES):
            _line(axes.flat[j], t["t"], t[f"e_{a}"], lw=1.1, label=name, **_style(name, tables))
        _line(axes.flat[6], t["t"], np.maximum(_maxabs_err(t), 1e-12), log=True, lw=1.1, label=name, **_style(name, tables))
    for j, label in enumerate(AXIS_LABELS):
        axes.flat[j].set_title(f"error {label}")
    axes.flat[6].set_title("max |error| (log scale)")
    for tol in (1e-2, 1e-3, 1e-4):
        axes.flat[6].axhline(tol, color="0.6", lw=0.6, ls=":")
    axes.flat[7].axis("off")
    for ax in axes.flat[:7]:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
        if mark is not None:
            ax.axvline(mark, color="0.4", lw=0.8, ls="-.")
    axes.flat[0].legend()
    fig.suptitle(title)
    return _save(fig, stem)


def fig_forces(tables: dict, limit: float, stem: Path, title: str) -> list[str]:
    """Fig. 3 / Fig. 6: the six applied leg forces with the actuator limit."""
    fig, axes = plt.subplots(2, 3, figsize=(14, 6.5), constrained_layout=True, sharex=True)
    for name in _names(tables):
        t = tables[name]
        for i in range(6):
            _line(axes.flat[i], t["t"], t[f"tau_{i + 1}"], lw=1.0, label=name, **_style(name, tables))
    for i, ax in enumerate(axes.flat):
        ax.axhline(limit, color="k", lw=0.8)
        ax.axhline(-limit, color="k", lw=0.8)
        # symlog: the forces (1e3-1e5 N) and the limit (5e5 N) are both readable
        ax.set_yscale("symlog", linthresh=limit / 100)
        ax.set_ylim(-2 * limit, 2 * limit)
        ticks = [-limit, -limit / 5, -limit / 50, 0.0, limit / 50, limit / 5, limit]
        ax.set_yticks(ticks, [f"{x:.0e}" if x else "0" for x in ticks])
        ax.set_title(f"leg {i + 1} force [N], limit +-{limit:.0e} (symlog)")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes.flat[0].legend()
    fig.suptitle(title)
    return _save(fig, stem)


def fig_estimates(tables: dict, phi_min, phi_max, phi_true, stem: Path, title: str) -> list[str]:
    """Fig. 4: the gravity-parameter estimates with their bounds and the true masses."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    names = ("m_top (platform)", "m_lower (leg lower body)", "m_upper (leg upper body)")
    for name in _names(tables):
        t = tables[name]
        for k in range(3):
            _line(axes[k], t["t"], t[f"phi_hat_{k + 1}"], lw=1.2, label=name, **_style(name, tables))
    for k, ax in enumerate(axes):
        ax.axhline(phi_true[k], color="k", lw=1.0, label="true")
        ax.axhline(phi_min[k], color="0.5", lw=0.8, ls=":", label="bounds")
        ax.axhline(phi_max[k], color="0.5", lw=0.8, ls=":")
        ax.set_title(f"{names[k]} estimate [kg]")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0].legend()
    fig.suptitle(title)
    return _save(fig, stem)


def fig_literal(tables: dict, statuses: dict, crossing_delta: float | None, stem: Path, title: str) -> list[str]:
    """What happens on `paper-literal`: twist angle with the straight path's singular crossing,
    cond_F(J) at the samples, and max |e|, with each run's stop marked."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for name in _names(tables):
        t = tables[name]
        _line(axes[0], t["t"], t["q_delta"], lw=1.1, label=name, **_style(name, tables))
        _line(axes[1], t["t"], np.where(np.isfinite(t["cond_J"]), t["cond_J"], np.nan), log=True, lw=1.1, label=name, **_style(name, tables))
        _line(axes[2], t["t"], np.maximum(_maxabs_err(t), 1e-12), log=True, lw=1.1, label=name, **_style(name, tables))
        if statuses[name] != "completed":
            for ax in axes:
                ax.axvline(t["t"][-1], color=_style(name, tables)["color"], lw=0.8, ls=":")
            axes[2].annotate(f"{name}: {statuses[name]}", (t["t"][-1], np.nanmax(_maxabs_err(t)[np.isfinite(_maxabs_err(t))])),
                             fontsize=8, color=_style(name, tables)["color"])
    if crossing_delta is not None:
        axes[0].axhline(crossing_delta, color="k", lw=0.8, ls="--",
                        label=f"straight path crosses det J = 0 at delta = {crossing_delta:.2f}")
    axes[0].set_title("twist delta [rad]")
    axes[1].set_title("cond_F(J) at the sampled pose")
    axes[2].set_title("max |error|")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, stem)


def fig_long(tables: dict, phi_true, stem: Path, title: str, estimates: tuple[str, ...] | None = None) -> list[str]:
    """The long horizon: where the terminal error and the estimates go.

    ``estimates``: the controllers whose estimates are drawn (the adaptive ones); all by default.
    """
    fig, axes = plt.subplots(1, 4, figsize=(17, 4), constrained_layout=True)
    for name in _names(tables):
        t = tables[name]
        _line(axes[0], t["t"], np.maximum(_maxabs_err(t), 1e-12), log=True, lw=1.0, label=name, **_style(name, tables))
        if estimates is not None and name not in estimates:
            continue
        for k in range(3):
            _line(axes[k + 1], t["t"], t[f"phi_hat_{k + 1}"], lw=1.0, label=name, **_style(name, tables))
    axes[0].set_title("max |error| (log scale)")
    for k, n in enumerate(("m_top", "m_lower", "m_upper")):
        axes[k + 1].axhline(phi_true[k], color="k", lw=1.0, label="true")
        axes[k + 1].set_title(f"{n} estimate [kg]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0].legend()
    fig.suptitle(title)
    return _save(fig, stem)
