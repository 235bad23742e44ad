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

__all__ = ["fig_errors", "fig_forces", "fig_estimates", "fig_literal", "fig_long", "fig_sensitivity"]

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


#: Metadata of the saved files: none that changes from one run to the next (matplotlib stamps an
#: SVG with the date by default), so that the same runs give the same bytes.
_METADATA = {"png": {}, "svg": {"Date": None}}


def _save(fig, stem: Path) -> list[str]:
    # Lay out once, then freeze it: otherwise each format re-runs the constrained layout.
    fig.draw_without_rendering()  # runs the layout (text extents) without rasterising
    fig.set_layout_engine("none")
    names = []
    for ext in ("png", "svg"):
        path = stem.with_suffix(f".{ext}")
        # the SVG's ids (clip paths, markers) are hashes salted with a random number unless the
        # salt is fixed; it is, for this save only
        with matplotlib.rc_context({"svg.hashsalt": stem.name}):
            fig.savefig(path, dpi=90, metadata=_METADATA[ext])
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


#: The verdicts' colours in the sensitivity figure (holds, fails, cannot be decided).
_VERDICT_COLOURS = {"holds": "#8fd19e", "fails": "#f1948a", "cannot be decided": "#d5d8dc"}


def _settle_text(x) -> str:
    return "never" if x is None else f"{x:.2f}"


def fig_sensitivity(numbers: dict, stem: Path, title: str) -> list[str]:
    """C1 over the gain grid: one panel per LP scale, Gamma across and epsilon up, each cell
    coloured by the verdict and annotated with TCAC's and AC's overall settling times [s] at each
    tolerance; the scenario's own gains outlined in black.

    ``numbers``: as :func:`stewart.reproduce.sensitivity.sensitivity_numbers` returns them.
    """
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Patch, Rectangle
    ax_ = numbers["axes"]
    gammas, epsilons, scales = ax_["Gamma"], ax_["epsilon"], ax_["lp_scale"]
    cell = {(r["lp_scale"], r["Gamma"], r["epsilon"]): r for r in numbers["points"]}
    width = max(4.0, 1.9 * len(gammas))
    fig, axes = plt.subplots(1, len(scales), figsize=(width * len(scales), 1.3 * len(epsilons) + 1.6),
                             constrained_layout=True, squeeze=False)
    for ax, s in zip(axes[0], scales):
        rgb = np.array([[to_rgb(_VERDICT_COLOURS[cell[s, g, e]["verdict"]]) for g in gammas] for e in epsilons])
        ax.imshow(rgb, origin="lower", aspect="auto")
        for i, e in enumerate(epsilons):
            for j, g in enumerate(gammas):
                r = cell[s, g, e]
                lines = [r["verdict"], "tol: TCAC | AC [s]"] + [
                    f"{k}: {_settle_text(r['settling']['TCAC'][k])} | {_settle_text(r['settling']['AC'][k])}"
                    for k in numbers["tolerances"]]
                ax.text(j, i, "\n".join(lines), ha="center", va="center", fontsize=7, family="monospace")
                if r["own"]:
                    ax.add_patch(Rectangle((j - 0.48, i - 0.48), 0.96, 0.96, fill=False, lw=2.5, ec="k"))
        ax.set_xticks(range(len(gammas)), [f"{g:g}" for g in gammas])
        ax.set_yticks(range(len(epsilons)), [f"{e:g}" for e in epsilons])
        ax.set_xlabel("Gamma")
        ax.set_ylabel("epsilon")
        ax.set_title(f"LP scale {s:g}")
    handles = [Patch(fc=c, ec="0.4", label=v) for v, c in _VERDICT_COLOURS.items()]
    if numbers["own_point"] is not None:
        handles.append(Patch(fc="none", ec="k", lw=2.5, label="the scenario's own gains"))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8)
    fig.suptitle(title)
    return _save(fig, stem)
