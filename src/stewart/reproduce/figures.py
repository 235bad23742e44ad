"""The reproduction's figures, analogues of the paper's Figs. 2-6, each saved as PNG and SVG.

Every controller keeps the one style it has in every figure of the package
(:func:`stewart._internal.styles.controller_style`): as in the paper, AC solid and TCAC dashed; a
feedforward variant ``<name>-ff`` its base's colour dash-dotted; the limits as
:data:`stewart._internal.styles.LIMIT_STYLE`. Forces are drawn on linear axes with the limit, with an inset
when they stay far below it; the largest error is drawn per unit (m, rad), never mixed. The
estimate figures show the adaptive controllers only (the others have no estimates).

Each figure has a fixed layout (:func:`_subplots`): margins and gaps in inches, chosen per figure
for its labels, and the titles at a fixed height over their panels. Matplotlib's constrained
layout would measure every text of the figure first (about 40 % of a figure's CPU) to arrive at
much the same place.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import LogLocator, NullFormatter  # noqa: E402

from .._internal.styles import LIMIT_STYLE, controller_style  # noqa: E402
from ..report.plots import AXIS_LABELS  # noqa: E402
from ..simulation import AXES  # noqa: E402
from . import verdicts as V  # noqa: E402

__all__ = ["fig_errors", "fig_forces", "fig_estimates", "fig_literal", "fig_long", "fig_sensitivity",
           "fig_tracking_errors", "fig_tracking_forces", "fig_kick", "INSET_BELOW"]

_ORDER = ("AC", "TCAC")
#: An inset shows the forces in detail when their peak is below this fraction of the limit (on
#: the limit's scale they would be a flat band).
INSET_BELOW = 0.2
#: The two unit groups of q: (axes, unit) for the translation and the rotation.
_GROUPS = ((AXES[:3], "m"), (AXES[3:], "rad"))
#: Floor of the log panels [m or rad]: a run that starts on its reference has |e(0)| = 0.
_LOG_FLOOR = 1e-9
#: A log axis spanning more decades than this has its minor ticks at the decades only (those its
#: labels skip): 2 x 10^k ... 9 x 10^k would be a band of marks a pixel or two apart, and each tick
#: costs as much to draw as a labelled one (some 40 % of such a figure's CPU).
_MINOR_DECADES = 5


#: Margins of a figure [in]: room for the tick labels and the label of the x axis below the panels,
#: for the suptitle and a panel title above them, and for the last x tick label's overhang on the right.
_BOTTOM, _TOP, _RIGHT = 0.47, 0.53, 0.12
#: The suptitle's top, below the figure's top edge [in].
_SUPTITLE_FROM_TOP = 0.06
#: Title pad [pt] that puts a panel title above the offset text of its y axis (the "1e5" of a
#: scientific axis, which sits just above the panel's top left corner).
_ABOVE_OFFSET = 17.0
#: The linear error panels label ticks all below 10^-2 (m or rad) as multiples of a power of ten
#: shown above the panel ("1e-3", matplotlib's default is below 10^-4): their labels then have at
#: most 7 characters ("-0.0125"), which the fixed margins hold.
_ERROR_SCILIMITS = (-3, 6)


def _subplots(nrows: int, ncols: int, figsize: tuple[float, float], *, left: float, gaps, hgap: float = 0.0,
              bottom: float = _BOTTOM, top: float = _TOP, right: float = _RIGHT, squeeze: bool = True, **kw):
    """:func:`matplotlib.pyplot.subplots` with a fixed layout: panels of one size, ``left``,
    ``bottom``, ``top`` and ``right`` [in] from the figure's edges, ``gaps`` [in] between the
    columns (one number, or one per gap: each holds the next column's y tick labels and label),
    ``hgap`` [in] between the rows. ``kw`` goes to :func:`~matplotlib.pyplot.subplots`
    (``sharex``...); the figure has no layout engine. Returns (figure, axes) as it does."""
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, squeeze=False, **kw)
    width, height = figsize
    gaps = np.broadcast_to(np.asarray(gaps, dtype=float), (ncols - 1,))
    panel_w = (width - left - right - gaps.sum()) / ncols
    panel_h = (height - bottom - top - (nrows - 1) * hgap) / nrows
    for r in range(nrows):
        for c in range(ncols):
            x = left + c * panel_w + gaps[:c].sum()
            y = height - top - (r + 1) * panel_h - r * hgap
            axes[r, c].set_position([x / width, y / height, panel_w / width, panel_h / height])
    if squeeze:
        axes = axes.squeeze()
        axes = axes.item() if axes.ndim == 0 else axes
    return fig, axes


def _suptitle(fig, title: str) -> None:
    """The figure's title, centred, its top :data:`_SUPTITLE_FROM_TOP` below the figure's top."""
    fig.suptitle(title, y=1.0 - _SUPTITLE_FROM_TOP / fig.get_figheight(), va="top")


def _fixed_titles(draw):
    """Draw ``draw``'s figure with the panel titles at a fixed height, :rc:`axes.titlepad` above
    their panel (an automatic one measures the tick labels of every panel at each draw, to lift a
    title over labels that are not there: the x tick labels are below the panels)."""
    @functools.wraps(draw)
    def drawn(*args, **kwargs):
        with matplotlib.rc_context({"axes.titley": 1.0}):
            return draw(*args, **kwargs)
    return drawn


def _inset_title(inset, text: str) -> None:
    """An inset's small title, flush right, clear of the inset's y offset text ("1e4") at its top
    left; placed at each draw, so that a title too wide for that is lifted above the offset text
    (measuring one inset's y axis costs little)."""
    with matplotlib.rc_context({"axes.titley": None}):
        inset.set_title(text, fontsize=7, pad=2, loc="right")


def _names(tables: dict) -> list[str]:
    """The controllers to draw: AC and TCAC first (when present), then the others in their order."""
    return [n for n in _ORDER if n in tables] + [n for n in tables if n not in _ORDER]


def _style(name: str) -> dict:
    return controller_style(name)


def _thin(t: np.ndarray, y: np.ndarray, buckets: int = 1200) -> tuple[np.ndarray, np.ndarray]:
    """At most two points per bucket, the bucket's min and max: a 40 000-sample run draws as fast
    as a short one and looks the same (every peak and every dip of the log plots is kept).

    Each bucket keeps the first index of its smallest and of its largest finite value (its first
    index if it has none), and the last sample is always kept; ``t`` and ``y`` have shape (n,)."""
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    starts = np.linspace(0, n, buckets + 1).astype(int)[:-1]  # every bucket holds at least 2 samples here
    bucket = np.repeat(np.arange(buckets), np.diff(np.append(starts, n)))
    finite = np.isfinite(y)
    keep = [[n - 1]]
    # A non-finite value can be neither extreme: it is +inf for the min and -inf for the max, so that
    # a bucket with no finite value keeps its first sample, as both its min and its max.
    for fill, reduce in ((np.inf, np.minimum), (-np.inf, np.maximum)):
        v = np.where(finite, y, fill)
        hit = np.flatnonzero(v == reduce.reduceat(v, starts)[bucket])
        keep.append(hit[np.unique(bucket[hit], return_index=True)[1]])  # the first hit of each bucket
    keep = np.unique(np.concatenate(keep))
    return t[keep], y[keep]


def _line(ax, t, y, *, log: bool = False, **kw):
    tt, yy = _thin(np.asarray(t), np.asarray(y))
    return (ax.semilogy if log else ax.plot)(tt, yy, **kw)


#: Metadata of the saved files: none that changes from one run to the next (matplotlib stamps an
#: SVG with the date by default), so that the same runs give the same bytes.
_METADATA = {"png": {}, "svg": {"Date": None}}


def _decade_minor_ticks(fig) -> None:
    """Minor ticks at the decades only, unlabelled as before, on every log y axis of ``fig``
    spanning more than :data:`_MINOR_DECADES` decades (its limits as drawn)."""
    for ax in fig.axes:
        if ax.get_yscale() != "log":
            continue
        low, high = ax.get_ylim()
        if low > 0 and np.log10(high / low) > _MINOR_DECADES:
            ax.yaxis.set_minor_locator(LogLocator(base=10.0, subs=(1.0,), numticks=100))
            ax.yaxis.set_minor_formatter(NullFormatter())


def _save(fig, stem: Path) -> list[str]:
    _decade_minor_ticks(fig)
    names = []
    for ext in ("png", "svg"):
        path = stem.with_suffix(f".{ext}")
        # the SVG's ids (clip paths, markers) are hashes salted with a random number unless the
        # salt is fixed; it is, for this save only
        with matplotlib.rc_context({"svg.hashsalt": stem.name}):
            # no layout engine (the layout is fixed): savefig then draws each file once, with no
            # layout-only draw first
            fig.savefig(path, dpi=90, metadata=_METADATA[ext])
        names.append(path.name)
    plt.close(fig)
    return names


def _group_max(table, group) -> np.ndarray:
    """max |e| over the axes of ``group`` (one unit: m or rad), shape (n,)."""
    return np.max(np.abs(np.column_stack([table[f"e_{a}"] for a in group])), axis=1)


def _error_panels(axes, tables: dict, floor: float = 1e-12, lw: float = 1.1) -> None:
    """max |e| over X, Y, Z [m] in ``axes[0]`` and over beta, gamma, delta [rad] in ``axes[1]``,
    log scale: the two units are never mixed in one number."""
    for name in _names(tables):
        t = tables[name]
        for ax, (group, _) in zip(axes, _GROUPS):
            _line(ax, t["t"], np.maximum(_group_max(t, group), floor), log=True, lw=lw, label=name, **_style(name))
    for ax, (group, unit) in zip(axes, _GROUPS):
        ax.set_title(f"max |e| over {', '.join(group)}")
        ax.set_ylabel(f"max |e| [{unit}] (log)")


@_fixed_titles
def fig_errors(tables: dict, stem: Path, title: str, mark: float | None = None) -> list[str]:
    """Fig. 2 / Fig. 5: the six tracking errors, and the largest |e| in m and in rad on log scales
    (the terminal phase)."""
    fig, axes = _subplots(2, 4, (15, 6.5), left=0.92, gaps=0.92, hgap=0.78)
    for name in _names(tables):
        t = tables[name]
        for j, a in enumerate(AXES):
            _line(axes.flat[j], t["t"], t[f"e_{a}"], lw=1.1, label=name, **_style(name))
    _error_panels(axes.flat[6:8], tables)
    for j, label in enumerate(AXIS_LABELS):
        axes.flat[j].set_title(f"error {label}")
        axes.flat[j].set_ylabel(f"e {label}")
        axes.flat[j].ticklabel_format(axis="y", style="sci", scilimits=_ERROR_SCILIMITS)
    for ax in axes.flat[6:8]:
        for tol in (1e-2, 1e-3, 1e-4):
            ax.axhline(tol, color="0.6", lw=0.6, ls=":")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
        if mark is not None:
            ax.axvline(mark, color="0.4", lw=0.8, ls="-.")
    axes.flat[0].legend()
    _suptitle(fig, title)
    return _save(fig, stem)


def _finite_peak(tables: dict, columns) -> float:
    """The largest finite |value| of ``columns`` over all runs, 0 if none."""
    vals = [np.abs(np.asarray(tables[n][c], dtype=float)) for n in tables for c in columns]
    vals = [v[np.isfinite(v)] for v in vals]
    return max((float(v.max()) for v in vals if v.size), default=0.0)


@_fixed_titles
def fig_forces(tables: dict, limit: float, stem: Path, title: str) -> list[str]:
    """Fig. 3 / Fig. 6: the six applied leg forces on linear axes with the actuator limit drawn
    (:data:`~stewart._internal.styles.LIMIT_STYLE`); a leg whose forces stay below :data:`INSET_BELOW` of the
    limit gets an inset on its own scale (on the limit's they are a flat band)."""
    fig, axes = _subplots(2, 3, (14, 6.5), left=0.75, gaps=0.78, hgap=0.38, sharex=True)
    span = 1.08 * max(limit, _finite_peak(tables, [f"tau_{i}" for i in range(1, 7)]))
    for i, ax in enumerate(axes.flat):
        peak = _finite_peak(tables, [f"tau_{i + 1}"])
        inset = ax.inset_axes([0.1, 0.12, 0.87, 0.3]) if 0.0 < peak < INSET_BELOW * limit else None
        for name in _names(tables):
            t = tables[name]
            _line(ax, t["t"], t[f"tau_{i + 1}"], lw=1.0, label=name, **_style(name))
            if inset is not None:
                _line(inset, t["t"], t[f"tau_{i + 1}"], lw=0.9, **_style(name))
        for sign in (1, -1):
            ax.axhline(sign * limit, **LIMIT_STYLE, label=f"limit +-{limit:.3g} N" if sign > 0 else None)
        ax.set_ylim(-span, span)
        ax.set_title(f"leg {i + 1} force")
        ax.set_ylabel(f"tau_{i + 1} [N]")
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
        if inset is not None:
            inset.set_ylim(-1.1 * peak, 1.1 * peak)
            _inset_title(inset, f"detail, +-{1.1 * peak:.3g} N ({peak / limit:.1%} of the limit at most)")
            inset.tick_params(labelsize=6, pad=1)
            inset.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
            inset.yaxis.get_offset_text().set_fontsize(6)
            inset.grid(True, alpha=0.3)
            inset.set_facecolor((1, 1, 1, 0.92))
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes.flat[0].legend(loc="upper right", fontsize=8, ncols=3)
    _suptitle(fig, title)
    return _save(fig, stem)


@_fixed_titles
def fig_estimates(tables: dict, phi_min, phi_max, phi_true, stem: Path, title: str) -> list[str]:
    """Fig. 4: the gravity-parameter estimates with their bounds and the true masses."""
    fig, axes = _subplots(1, 3, (14, 4), left=0.75, gaps=0.75)
    names = ("m_top (platform)", "m_lower (leg lower body)", "m_upper (leg upper body)")
    for name in _names(tables):
        t = tables[name]
        for k in range(3):
            _line(axes[k], t["t"], t[f"phi_hat_{k + 1}"], lw=1.2, label=name, **_style(name))
    for k, ax in enumerate(axes):
        ax.axhline(phi_true[k], color="k", lw=1.0, label="true")
        ax.axhline(phi_min[k], color="0.5", lw=0.8, ls=":", label="bounds")
        ax.axhline(phi_max[k], color="0.5", lw=0.8, ls=":")
        ax.set_title(f"{names[k]} estimate")
        ax.set_ylabel(f"phi_hat_{k + 1} [kg]")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0].legend()
    _suptitle(fig, title)
    return _save(fig, stem)


def _stop_label(ax, text: str, xy: tuple[float, float], color: str, row: int) -> None:
    """``text`` inside the axes' top left (one row per run), with an arrow to the stop ``xy`` (data
    coordinates): a label at the stop itself would be cut by the axes' right edge."""
    ax.annotate(text, xy=xy, xycoords="data", xytext=(0.03, 0.94 - 0.09 * row), textcoords="axes fraction",
                ha="left", va="top", fontsize=8, color=color, clip_on=False,
                arrowprops={"arrowstyle": "->", "color": color, "lw": 0.7},
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": color, "lw": 0.6, "alpha": 0.9})


@_fixed_titles
def fig_literal(tables: dict, statuses: dict, crossing_delta: float | None, stem: Path, title: str) -> list[str]:
    """What happens on `paper-literal`: twist angle with the straight path's singular crossing,
    cond_F(J) at the samples, and the largest |e| in m and in rad, with each run's stop marked."""
    # the last gap is wider: a log axis spanning less than a decade labels its minor ticks ("6x10^-1")
    fig, axes = _subplots(1, 4, (18, 4.2), left=0.7, gaps=(0.72, 0.78, 1.02))
    for name in _names(tables):
        t = tables[name]
        _line(axes[0], t["t"], t["q_delta"], lw=1.1, label=name, **_style(name))
        _line(axes[1], t["t"], np.where(np.isfinite(t["cond_J"]), t["cond_J"], np.nan), log=True, lw=1.1, label=name,
              **_style(name))
    _error_panels(axes[2:], tables)
    row = 0
    for name in _names(tables):
        if statuses[name] == "completed":
            continue
        t, color = tables[name], _style(name)["color"]
        for ax in axes:
            ax.axvline(t["t"][-1], color=color, lw=0.8, ls=":")
        for ax, (group, _) in zip(axes[2:], _GROUPS):
            e = _group_max(t, group)
            finite = e[np.isfinite(e)]
            y = max(float(finite[-1]), 1e-12) if finite.size else 1e-12
            _stop_label(ax, f"{name}: {statuses[name]}", (float(t["t"][-1]), y), color, row)
        row += 1
    if crossing_delta is not None:
        axes[0].axhline(crossing_delta, color="k", lw=0.8, ls="--",
                        label=f"straight path crosses det J = 0 at delta = {crossing_delta:.2f} rad")
    axes[0].set_title("twist delta")
    axes[0].set_ylabel("delta [rad]")
    axes[1].set_title("cond_F(J) at the sampled pose (log)")
    axes[1].set_ylabel("cond_F(J) [1]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    _suptitle(fig, title)
    return _save(fig, stem)


@_fixed_titles
def fig_long(tables: dict, phi_true, stem: Path, title: str, estimates: tuple[str, ...] | None = None) -> list[str]:
    """The long horizon: where the terminal error (in m and in rad) and the estimates go.

    ``estimates``: the controllers whose estimates are drawn (the adaptive ones); all by default.
    """
    fig, axes = _subplots(1, 5, (20, 4), left=0.72, gaps=0.8)
    _error_panels(axes[:2], tables, lw=1.0)
    for name in _names(tables):
        if estimates is not None and name not in estimates:
            continue
        t = tables[name]
        for k in range(3):
            _line(axes[k + 2], t["t"], t[f"phi_hat_{k + 1}"], lw=1.0, label=name, **_style(name))
    for k, n in enumerate(("m_top", "m_lower", "m_upper")):
        axes[k + 2].axhline(phi_true[k], color="k", lw=1.0, label="true")
        axes[k + 2].set_title(f"{n} estimate")
        axes[k + 2].set_ylabel(f"phi_hat_{k + 1} [kg]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0].legend()
    _suptitle(fig, title)
    return _save(fig, stem)


#: The verdicts' colours in the sensitivity figure (holds, fails, undecided).
_VERDICT_COLOURS = {V.HOLDS: "#8fd19e", V.FAILS: "#f1948a", V.UNDECIDED: "#d5d8dc"}


def _settle_text(x) -> str:
    return "never" if x is None else f"{x:.2f}"


@_fixed_titles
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
    # the bottom margin holds the x axis and, below it, the figure's legend
    fig, axes = _subplots(1, len(scales), (width * len(scales), 1.3 * len(epsilons) + 1.6), left=0.66, gaps=0.74,
                          bottom=0.8, squeeze=False)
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
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncols=len(handles), fontsize=8)
    _suptitle(fig, title)
    return _save(fig, stem)


def _mark_transient(ax, transient: float) -> None:
    """Shade the transient, the part of the run the tracking numbers leave out."""
    if transient > 0:
        ax.axvspan(0.0, transient, color="0.85", alpha=0.5, lw=0, zorder=0)


@_fixed_titles
def fig_tracking_errors(tables: dict, transient: float, stem: Path, title: str) -> list[str]:
    """The six tracking errors over time, translation (m) above and rotation (rad) below, each row
    ending with the group's largest |e| on a log scale; the transient shaded."""
    fig, axes = _subplots(2, 4, (16, 6.5), left=0.95, gaps=0.95, hgap=0.4, sharex=True)
    for name in _names(tables):
        t, style = tables[name], _style(name)
        for row, (group, _) in enumerate(_GROUPS):
            for col, a in enumerate(group):
                _line(axes[row, col], t["t"], t[f"e_{a}"], lw=1.0, label=name, **style)
            _line(axes[row, 3], t["t"], np.maximum(_group_max(t, group), _LOG_FLOOR), log=True, lw=1.0, label=name,
                  **style)
    for row, (group, unit) in enumerate(_GROUPS):
        for col, a in enumerate(group):
            axes[row, col].set_title(f"error {a}")
            axes[row, col].set_ylabel(f"e_{a} [{unit}]")
            axes[row, col].ticklabel_format(axis="y", style="sci", scilimits=_ERROR_SCILIMITS)
        axes[row, 3].set_title(f"max |e| over {', '.join(group)}")
        axes[row, 3].set_ylabel(f"max |e| [{unit}] (log)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        _mark_transient(ax, transient)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    _suptitle(fig, title)
    return _save(fig, stem)


@_fixed_titles
def fig_tracking_forces(tables: dict, limit: float, stem: Path, title: str) -> list[str]:
    """The applied leg forces on linear axes: each leg's own panel scaled to its forces, and the
    largest |tau_i| of each controller against the limit, drawn at ``limit`` [N]."""
    # the top row's last panel has its own time axis, the others' titles may rise above their offset text
    fig, axes = _subplots(2, 4, (17, 6.5), left=0.78, gaps=0.85, hgap=0.9, top=0.66, sharex=True)
    legs = [axes[r, c] for r in range(2) for c in range(3)]
    for name in _names(tables):
        t, style = tables[name], _style(name)
        for i, ax in enumerate(legs):
            _line(ax, t["t"], t[f"tau_{i + 1}"], lw=1.0, label=name, **style)
        top = np.max(np.abs(np.column_stack([t[f"tau_{i}"] for i in range(1, 7)])), axis=1)
        _line(axes[0, 3], t["t"], top, lw=1.0, label=name, **style)
    reach = max((np.nanmax(np.abs(tables[n][f"tau_{i}"])) for n in tables for i in range(1, 7)), default=0.0)
    near = not np.isfinite(reach) or reach >= limit / 2  # then the limit is drawn on each leg's scale too
    for i, ax in enumerate(legs):
        if near:
            ax.axhline(limit, **LIMIT_STYLE)
            ax.axhline(-limit, **LIMIT_STYLE)
            ax.set_ylim(-1.1 * limit, 1.1 * limit)
        # a title as wide as its panel goes above the y axis's offset text
        ax.set_title(f"leg {i + 1}" + ("" if near else f" (the limit +-{limit:.0e} N is off this scale)"),
                     pad=None if near else _ABOVE_OFFSET)
        ax.set_ylabel(f"tau_{i + 1} [N]")
    ax = axes[0, 3]
    ax.axhline(limit, **LIMIT_STYLE, label=f"limit {limit:.0e} N")
    ax.set_ylim(0.0, 1.1 * limit)
    if np.isfinite(reach) and 0.0 < reach < INSET_BELOW * limit:  # a flat band on the limit's scale: show it
        inset = ax.inset_axes([0.1, 0.22, 0.87, 0.55])
        for line in ax.get_lines()[:-1]:  # the controllers' lines, not the limit
            inset.plot(line.get_xdata(), line.get_ydata(), lw=0.8, color=line.get_color(), ls=line.get_linestyle())
        inset.set_ylim(0.0, 1.1 * reach)
        _inset_title(inset, f"detail, 0-{1.1 * reach:.3g} N ({reach / limit:.1%} of the limit at most)")
        inset.tick_params(labelsize=6, pad=1)
        inset.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
        inset.yaxis.get_offset_text().set_fontsize(6)
        inset.grid(True, alpha=0.3)
    ax.set_title("max_i |tau_i| against the limit")
    ax.set_ylabel("max_i |tau_i| [N]")
    for a in axes.flat[:8]:
        a.grid(True, alpha=0.3)
        a.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    handles, labels = ax.get_legend_handles_labels()
    axes[1, 3].axis("off")
    axes[1, 3].legend(handles, labels, loc="center", fontsize=9)
    for a in axes[1, :3]:
        a.set_xlabel("t [s]")
    axes[0, 3].set_xlabel("t [s]")
    axes[0, 3].xaxis.set_tick_params(labelbottom=True)
    _suptitle(fig, title)
    return _save(fig, stem)


@_fixed_titles
def fig_kick(tables: dict, reference_limit: float | None, reference_label: str, transient: float, stem: Path,
             title: str) -> list[str]:
    """A run that starts off its reference: the largest |e| of each unit group and the largest leg
    force over time, log scales; ``reference_limit`` [N] drawn for comparison, labelled
    ``reference_label`` (None: not drawn); the transient shaded."""
    fig, axes = _subplots(1, 3, (15, 4.2), left=0.72, gaps=0.78, sharex=True)
    for name in _names(tables):
        t, style = tables[name], _style(name)
        for k, (group, _) in enumerate(_GROUPS):
            _line(axes[k], t["t"], np.maximum(_group_max(t, group), _LOG_FLOOR), log=True, lw=1.0, label=name, **style)
        top = np.nanmax(np.abs(np.column_stack([t[f"tau_{i}"] for i in range(1, 7)])), axis=1)
        _line(axes[2], t["t"], np.maximum(top, 1e-3), log=True, lw=1.0, label=name, **style)
    if reference_limit is not None:
        axes[2].axhline(reference_limit, **LIMIT_STYLE, label=f"{reference_limit:.0e} N ({reference_label})")
    for k, (group, unit) in enumerate(_GROUPS):
        axes[k].set_title(f"max |e| over {', '.join(group)}")
        axes[k].set_ylabel(f"max |e| [{unit}] (log)")
    axes[2].set_title("max_i |tau_i|")
    axes[2].set_ylabel("max_i |tau_i| [N] (log)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
        _mark_transient(ax, transient)
    axes[2].legend(fontsize=8)
    _suptitle(fig, title)
    return _save(fig, stem)
