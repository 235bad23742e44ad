"""What a campaign found: a table per controller and per axis, and figures.

A run **succeeds** at a tolerance when its status is ``completed`` and, for a set point, its overall
settling time to that tolerance exists (every axis ends inside ``|e| < tol``, each in its own unit);
for a run on a reference (``on_reference``), which has no end pose to settle to, when every axis's
max |e| after the run's ``[task] transient`` stays below its tolerance (``tracking_<label> < 1``). The
tolerance is chosen by its label, the column name after ``settling_`` (``--tol 2%`` or ``2pct``,
``--tol 1e-3m_1e-3rad``, ``--tol scenario``); the default is the campaign's first tolerance. A
folder written by an older stewart, whose tolerances were single numbers, keeps its labels
(``--tol 1e-3``, or the number ``0.001``).

Figures (``DIR/figures/``, PNG):

* ``axis-<i>.png`` for each axis i: success rate (top) and settling time (bottom) against the
  axis, one column per controller, side by side with shared y axes. Grid axes: per value, the
  rate over every run at that value, and the median settling time with the runs as dots. Random
  axes: the rate in quantile bins of the drawn values, and every run's settling time as a dot.
  When every run tracks a reference, the bottom row is the worst axis's max |e| after the
  transient over its tolerance instead (below 1 inside);
* ``peak_force.png``: the distribution of peak |tau| per controller against the force limit
  (the peak over the limit when runs have different limits).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.markup import escape  # noqa: E402
from rich.table import Table  # noqa: E402

from ..errors import ValidationError  # noqa: E402
from .spec import SettlingTolerance, parse_tolerances  # noqa: E402
from .store import check_campaign_entries, read_manifest, read_runs  # noqa: E402

__all__ = ["summarize", "load_columns", "pick_tolerance"]

_BINS = 5


def load_columns(root: Path) -> tuple[dict, dict[str, list]]:
    """The manifest and the dataset of ``root`` as columns (name -> list, rows sorted by run_id)."""
    return read_manifest(root), read_runs(root).to_pydict()


def _f(values) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values])


def _fmt(x, unit="", digits=3) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{digits}g}{unit}"


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values if v is not None)


def _groups(axis: dict, values: list) -> list[tuple[str, float, np.ndarray]]:
    """(label, x position, row mask) per grid value or per quantile bin of a random axis."""
    vals = np.array(values, dtype=object)
    present = np.array([v is not None for v in values])
    if axis["kind"] == "grid" or not _numeric(values):
        uniq = []
        for v in values:
            if v is not None and repr(v) not in [repr(u) for u in uniq]:
                uniq.append(v)
        if _numeric(uniq):
            uniq.sort()
        return [(f"{u:g}" if _numeric([u]) else str(u), float(u) if _numeric([u]) else float(i),
                 present & np.array([repr(v) == repr(u) for v in vals]))
                for i, u in enumerate(uniq)]
    x = _f(values)
    edges = np.unique(np.nanquantile(x[present], np.linspace(0, 1, _BINS + 1)))
    out = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        m = present & (x >= lo) & ((x <= hi) if i == len(edges) - 2 else (x < hi))
        out.append((f"[{lo:.4g}, {hi:.4g}{']' if i == len(edges) - 2 else ')'}", 0.5 * (lo + hi), m))
    return out


def pick_tolerance(tols: tuple[SettlingTolerance, ...], text: str | None) -> SettlingTolerance:
    """The tolerance ``--tol`` names: its label (``2pct``, also ``2%``; ``1e-3m_1e-3rad``;
    ``scenario``; an older folder's ``1e-3`` or its number); None: the first."""
    if text is None:
        return tols[0]
    word = text.strip()
    word = word[:-1] + "pct" if word.endswith("%") else word
    for t in tols:
        if word == t.label or (t.kind == "percent" and word.endswith("pct") and _same_number(word[:-3], t.percent)) \
                or (t.kind == "number" and _same_number(word, t.number)):
            return t
    labels = ", ".join(t.label + (f" (or {t.value})" if t.kind == "percent" else "") for t in tols)
    raise ValidationError("--tol", text, f"the label of one of the campaign's tolerances: {labels}")


def _same_number(text: str, x: float) -> bool:
    try:
        return bool(np.isclose(float(text), x, rtol=1e-12, atol=0))
    except ValueError:
        return False


def summarize(root: Path, console: Console | None = None, tol: str | None = None, figures: bool = True) -> dict:
    """Print the summary tables of a campaign folder and write its figures.

    Parameters
    ----------
    root : Path
        A campaign output folder.
    console : rich.console.Console, optional
    tol : str, optional
        The label of the settling tolerance that defines success (:func:`pick_tolerance`); unset:
        the campaign's first.
    figures : bool
        Write ``root/figures/*.png``.

    Returns
    -------
    dict
        ``per_controller[name]`` with ``runs``, ``completed``, ``succeeded``, ``settling_median``
        [s] (over the set-point runs that settled), ``tracking_ratio_median`` and ``tracking_ratio_max``
        [1] (the runs on a reference: the worst axis's max |e| after the transient over its
        tolerance), ``rms_median_m`` [m] and ``rms_median_rad`` [rad] (their worst axis's RMS error
        after the transient, per unit group), ``peak_median`` and ``peak_max`` [N]; ``tol``: the
        label of the tolerance; ``figures``: the paths written.
    """
    console = console or Console(soft_wrap=True)
    check_campaign_entries(root, "--summary")  # nothing read or written through a link out of the folder
    man, cols = load_columns(root)
    tols = parse_tolerances(man["tolerances"], str(Path(root) / "campaign.json"), legacy=True)
    chosen = pick_tolerance(tols, tol)
    ctrl = np.array(cols["controller"])
    n = len(ctrl)
    status = np.array(cols["status"])
    # a folder of an older stewart has no on_reference column and no tracking columns: set points, as it judged them
    on_ref = np.array([bool(v) for v in cols.get("on_reference", [False] * n)], dtype=bool)
    settle = _f(cols[chosen.column])
    ratio = _f(cols.get(chosen.tracking_column, [None] * n))
    # a set point succeeds when it settles; a run on a reference when it stays inside the tolerance after the transient
    success = (status == "completed") & np.where(on_ref, ratio < 1.0, np.isfinite(settle))
    tracking = bool(n) and bool(on_ref.all())  # the figures and axis tables show the tracking error, not settling
    score = ratio if tracking else np.where(on_ref, np.nan, settle)
    rms = {g: _group_worst(cols, "rms", g) for g in ("m", "rad")}
    peak, limit = _f(cols["peak_abs_tau"]), _f(cols["force_limit"])
    names = [c for c in man["controllers"] if np.any(ctrl == c)]

    console.print(_tolerance_table(tols, chosen))
    judged = {(False, True): f"settled to {chosen.label}", (True, False): f"within {chosen.label} after the transient",
              (True, True): f"settled to {chosen.label} (set points) or within it after the transient (references)"}
    t = Table(title=f"{man['name']}: {n} runs of {man['runs']} (success = completed and "
              f"{judged[(bool(on_ref.any()), bool((~on_ref).any()) or not n)]}: {escape(chosen.meaning)})")
    columns = ["ctrl", "runs", "compl.", "success"]
    columns += ["t_s med", "t_s p90"] if (~on_ref).any() else []
    columns += ["peak med", "peak max", "at limit", "(39) q0 med"]
    for c in columns:
        t.add_column(c, justify="right", no_wrap=True)
    track = Table(title=f"tracking after the transient, to {chosen.label}")  # its own table: both fit 110 columns
    for c in ("ctrl", "e/tol med", "e/tol max", "rms med [m]", "rms med [deg]"):
        track.add_column(escape(c), justify="right", no_wrap=True)
    per = {}
    for c in names:
        m = ctrl == c
        s = settle[m & success & ~on_ref]
        r = ratio[m & on_ref]
        b39 = _f(np.array(cols["bound39_q0"], dtype=object)[m])
        per[c] = {"runs": int(m.sum()), "completed": int((status[m] == "completed").sum()),
                  "succeeded": int(success[m].sum()),
                  "settling_median": float(np.median(s)) if s.size else None,
                  "tracking_ratio_median": _median(r), "tracking_ratio_max": _nanmax(r),
                  "rms_median_m": _median(rms["m"][m & on_ref]), "rms_median_rad": _median(rms["rad"][m & on_ref]),
                  "peak_median": float(np.nanmedian(peak[m])) if np.isfinite(peak[m]).any() else None,
                  "peak_max": float(np.nanmax(peak[m])) if np.isfinite(peak[m]).any() else None}
        p = per[c]
        cells = [c, str(p["runs"]), str(p["completed"]), f"{p['succeeded'] / p['runs']:.0%}"]
        if (~on_ref).any():
            cells += [_fmt(p["settling_median"], " s"), _fmt(float(np.quantile(s, 0.9)) if s.size else None, " s")]
        if on_ref.any():
            track.add_row(c, _fmt(p["tracking_ratio_median"]), _fmt(p["tracking_ratio_max"]), _fmt(p["rms_median_m"]),
                          _fmt(None if p["rms_median_rad"] is None else float(np.degrees(p["rms_median_rad"]))))
        cells += [_fmt(p["peak_median"], " N"), _fmt(p["peak_max"], " N"),
                  str(int(np.sum(_f(np.array(cols["time_at_limit"], dtype=object)[m]) > 0))),
                  _fmt(float(np.nanmedian(b39)) if np.isfinite(b39).any() else None, " N")]
        t.add_row(*cells)
    console.print(t)
    if on_ref.any():
        console.print(track)
        console.print(f"e/tol: the worst axis's max |e| after the run's transient over its tolerance ({chosen.short}); "
                      "rms: the worst axis's RMS error after it, X, Y, Z in m and beta, gamma, delta in degrees "
                      "(the dataset keeps rad)", markup=False)
    for i, axis in enumerate(man["axes"]):
        at = Table(title=f"axis {i}: {axis['path']} ({axis['kind']})")
        at.add_column(axis["path"], justify="right")
        for c in names:
            at.add_column(f"{c} success", justify="right")
            at.add_column(f"{c} {'e/tol' if tracking else 't_s'} median", justify="right")
        for label, _, mask in _groups(axis, cols[axis["path"]]):
            cells = []
            for c in names:
                m = mask & (ctrl == c)
                s = score[m & success]
                cells += [f"{int(success[m].sum())}/{int(m.sum())}" if m.any() else "-",
                          _fmt(float(np.median(s)) if s.size else None, "" if tracking else " s")]
            at.add_row(label, *cells)
        console.print(at)
    written = []
    if figures:
        fig_dir = Path(root) / "figures"
        try:
            fig_dir.mkdir(exist_ok=True)
        except OSError as err:  # a read-only folder or a full disk: the tables above are still whole
            raise ValidationError("--summary", str(root), f"{fig_dir} could not be made ({err.strerror}); a folder "
                                  "stewart can write is needed for the figures (the tables above are complete)") from None
        for i, axis in enumerate(man["axes"]):
            written.append(_axis_figure(fig_dir / f"axis-{i}.png", axis, cols[axis["path"]], ctrl, names,
                                        success, score, chosen.short, tracking))
        written.append(_peak_figure(fig_dir / "peak_force.png", ctrl, names, peak, limit))
        console.print(f"wrote {len(written)} figures in {fig_dir}")
    return {"per_controller": per, "tol": chosen.label, "figures": [str(p) for p in written]}


def _group_worst(cols: dict, kind: str, unit: str) -> np.ndarray:
    """Per row, the worst axis's ``kind`` error of one unit group (``"m"``: X, Y, Z; ``"rad"``: the
    angles), NaN where a row has none (an older folder, a run that raised)."""
    from .execute import axis_columns
    names = [c for c in axis_columns(kind) if c.endswith(f"_{unit}")]
    n = len(cols["run_id"])
    stack = np.column_stack([_f(cols.get(c, [None] * n)) for c in names]) if n else np.empty((0, 3))
    out = np.full(n, np.nan)
    some = np.isfinite(stack).all(axis=1)
    out[some] = stack[some].max(axis=1)
    return out


def _median(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else None


def _nanmax(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else None


def _tolerance_table(tols, chosen) -> Table:
    """The campaign's settling columns, what each tolerance is, and its units."""
    units = {"axes": "m (X, Y, Z), rad (beta, gamma, delta)", "percent": "% of the maneuver",
             "scenario": "m, rad ([task] tolerance) or % of the maneuver", "number": "m and rad alike"}
    t = Table(title="settling tolerances (--tol LABEL)")
    for c in ("label", "column", "tolerance", "unit", "success"):
        t.add_column(c)
    for x in tols:
        t.add_row(x.label, x.column, escape(x.meaning), escape(units[x.kind]), "yes" if x == chosen else "")
    return t


#: Units of the campaign axes that a path's last key names (the scenario's keys and units).
_UNITS = {"m_top": "kg", "m_lower": "kg", "m_upper": "kg", "start": "s", "stop": "s", "duration": "s",
          "control_period": "s", "force_limit": "N", "force": "N", "value": "N", "noise_q": "m or rad",
          "noise_qdot": "m/s or rad/s", "bias_q": "m or rad", "bias_qdot": "m/s or rad/s", "stale_start": "s",
          "stale_periods": "periods", "seed": "1", "substeps": "1", "bandwidth": "Hz", "rate_limit": "N/s",
          "amplitude": "m or rad", "omega": "rad/s", "phase": "rad", "offset": "m or rad", "ramp": "s",
          "q0": "m or rad", "qd": "m or rad", "transient": "s", "tolerance": "m, rad",
          # the gains of (17): each L a force or torque, KP 1/m or 1/rad, KD s/m or s/rad
          "LP1": "N or N m", "LP2": "N or N m", "LP": "N or N m", "LD": "N or N m", "KP1": "1/m or 1/rad",
          "KP2": "1/m^alpha or 1/rad^alpha", "KP": "1/m or 1/rad", "KD": "s/m or s/rad", "alpha": "1",
          "epsilon": "1/s", "Kp": "N/m", "Ki": "N/(m s)", "Kd": "N s/m"}


def _axis_label(path: str) -> str:
    """The axis's path with its unit, when the last key has one; one element of a 6-vector whose
    unit is a (translation, rotation) pair (``task.tolerance.4``, ``task.q0.5``) gets its axis's."""
    keys = path.split(".")
    last = keys[-1].split("[")[0]
    unit = _UNITS.get(last)
    if unit is None and last.isdigit() and len(keys) > 1:
        pair = _UNITS.get(keys[-2], "").replace(" or ", ", ").split(", ")
        unit = pair[int(last) >= 3] if len(pair) == 2 and int(last) < 6 else None
    return f"{path} [{unit}]" if unit else path


def _axis_figure(path, axis, values, ctrl, names, success, settle, tol, tracking=False) -> Path:
    from matplotlib.ticker import MaxNLocator

    from .._internal.styles import controller_style
    groups = _groups(axis, values)
    numeric = _numeric(values)
    on_axis = np.array([v is not None for v in values])
    shown = [c for c in names if np.any(on_axis & (ctrl == c))]  # a controller this axis never ran: no panel
    fig, ax = plt.subplots(2, len(shown), figsize=(4.8 * len(shown), 6.8), sharex=True, sharey="row",
                           squeeze=False, constrained_layout=True)
    finite = settle[np.isfinite(settle)]
    never_y = (float(np.max(finite)) * 1.15 if finite.size else 1.0) or 1.0  # where never-settled runs are drawn
    for j, c in enumerate(shown):
        style = controller_style(c)
        rate = [(x, success[m & (ctrl == c)].mean(), int((m & (ctrl == c)).sum())) for _, x, m in groups
                if (m & (ctrl == c)).any()]
        if rate:
            xs, ys, ns = zip(*rate)
            ax[0, j].plot(xs, ys, "o", ls=style["ls"], color=style["color"])
            for x, y, n in rate:  # n per bin: a rate of 1/1 and one of 50/50 are not the same evidence
                ax[0, j].annotate(f"n={n}", (x, y), textcoords="offset points", xytext=(0, 6), ha="center", fontsize=7)
        ax[0, j].set_title(c)
        ax[0, j].set_ylim(-0.05, 1.15)
        never = 0
        for _, x, m in groups:
            base = m & (ctrl == c)
            mm = base & success
            xs_all = (_f(np.array(values, dtype=object)[base]) if numeric and axis["kind"] != "grid"
                      else np.full(base.sum(), x))
            miss = ~success[base]
            if miss.any():  # runs that never settle (or did not complete), drawn at the top, not dropped
                never += int(miss.sum())
                ax[1, j].plot(xs_all[miss], np.full(miss.sum(), never_y), "x", color="0.35", ms=5)
            if not mm.any():
                continue
            xs = _f(np.array(values, dtype=object)[mm]) if numeric and axis["kind"] != "grid" else np.full(mm.sum(), x)
            ax[1, j].plot(xs, settle[mm], ".", color="0.6", ms=4)
            if axis["kind"] == "grid" or not numeric:
                ax[1, j].plot([x], [np.median(settle[mm])], "o", color=style["color"])
        if never:
            ax[1, j].axhline(never_y, color="0.6", lw=0.6, ls=":")
            missed = "outside the tolerance" if tracking else "never settled"
            ax[1, j].annotate(f"{missed} or failed: {never}", (0.02, never_y), xycoords=("axes fraction", "data"),
                              xytext=(0, 4), textcoords="offset points", fontsize=7, color="0.35")
        ax[1, j].set_xlabel(_axis_label(axis["path"]))
        if not numeric:
            ax[1, j].set_xticks([x for _, x, _ in groups], [lab for lab, _, _ in groups], rotation=30, ha="right")
        else:
            ax[1, j].xaxis.set_major_locator(MaxNLocator(5))  # no overlapping tick labels
            ax[1, j].tick_params(axis="x", labelrotation=20)
    ax[0, 0].set_ylabel("success rate [1]")
    ax[1, 0].set_ylabel(f"worst axis's max |e| after the\ntransient / tolerance ({tol}) [1]" if tracking
                        else f"settling time [s]\nto {tol}")
    fig.suptitle(f"{axis['path']} ({axis['kind']})")
    _save(fig, path)
    return path


def _save(fig, path: Path) -> None:
    """Write a figure as a new file (atomically; never through a link, never over what is not a
    regular file: :func:`stewart.io.write_new_file`) and close it."""
    import io

    from ..io import write_new_file
    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=110, format="png")
    finally:
        plt.close(fig)
    write_new_file(Path(path), buf.getvalue(), force=True, option="--summary")


def _peak_figure(path, ctrl, names, peak, limit) -> Path:
    from matplotlib.ticker import MaxNLocator

    from .._internal.styles import LIMIT_STYLE, controller_style
    one_limit = np.unique(limit[np.isfinite(limit)]).size <= 1
    fig, ax = plt.subplots(1, len(names), figsize=(4.5 * len(names), 3.6), sharex=True, sharey=True,
                           squeeze=False, constrained_layout=True)
    ok = np.isfinite(peak)
    x = peak if one_limit else peak / limit
    lim = (limit[np.isfinite(limit)][0] if np.isfinite(limit).any() else None) if one_limit else 1.0
    hi = max(np.nanmax(x[ok]) if ok.any() else 1.0, lim or 0.0) * 1.05
    for j, c in enumerate(names):
        m = (ctrl == c) & ok
        ax[0, j].hist(x[m], bins=30, range=(0, hi), color=controller_style(c)["color"])
        if lim is not None:
            ax[0, j].axvline(lim, label="force limit", **LIMIT_STYLE)
            ax[0, j].legend(loc="best")  # clear of the bars, which may stand anywhere left of the limit
        ax[0, j].yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of runs
        ax[0, j].set_title(c)
        ax[0, j].set_xlabel("peak |tau| [N]" if one_limit else "peak |tau| / force limit")
    ax[0, 0].set_ylabel("runs [1]")
    _save(fig, path)
    return path
