"""The reproduction's figures tell the truth: one style per controller (that of stewart._internal.styles),
forces on linear axes with the limit drawn (and an inset when they stay far below it), errors never
mixing m and rad, units on every axis, and status labels inside the figure."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from matplotlib.colors import to_rgba

from stewart._internal.styles import LIMIT_STYLE, controller_style
from stewart.reproduce import figures as F
from stewart.reproduce import workspace_section as W

matplotlib.use("Agg")

AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
LIMIT = 5e5


def _table(seed: int, n: int = 200, force_scale: float = 2e4) -> dict:
    """A run's columns, drawn at random (seeded): what the figures read."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    tab = {"t": t, "q_delta": rng.normal(size=n), "cond_J": 10 + rng.random(n) * 100}
    for a in AXES:
        tab[f"e_{a}"] = np.exp(-5 * t) * rng.normal(size=n)
    for i in range(1, 7):
        tab[f"tau_{i}"] = force_scale * rng.normal(size=n)
    for k in (1, 2, 3):
        tab[f"phi_hat_{k}"] = 100.0 * k + rng.normal(size=n)
    return tab


NAMES = ("TCAC", "AC", "AC-ff", "PD")


@pytest.fixture
def tables():
    return {name: _table(i) for i, name in enumerate(NAMES)}


def _keeper(figs: list):
    """A stand-in for the figures' ``_save``: each figure laid out and kept open in ``figs``."""
    def keep(fig, stem):
        fig.draw_without_rendering()
        figs.append(fig)
        return []
    return keep


def _close(figs: list) -> None:
    import matplotlib.pyplot as plt
    for f in figs:
        plt.close(f)


@pytest.fixture
def drawn(monkeypatch):
    """The figures the functions would save, kept open (laid out) instead of written."""
    figs = []
    monkeypatch.setattr(F, "_save", _keeper(figs))
    yield figs
    _close(figs)


@pytest.fixture(scope="module")
def all_drawn(tmp_path_factory):
    """Every figure of :func:`_all_figures` on the :func:`tables` runs, drawn once for the tests
    that only read them (drawing them is some 6 s of CPU)."""
    figs = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(F, "_save", _keeper(figs))
        _all_figures({name: _table(i) for i, name in enumerate(NAMES)}, tmp_path_factory.mktemp("figures") / "f")
    yield figs
    _close(figs)


def _all_figures(tables, stem):
    F.fig_errors(tables, stem, "errors", mark=0.5)
    F.fig_forces(tables, LIMIT, stem, "forces")
    F.fig_estimates(tables, [0, 0, 0], [500, 500, 500], [100, 200, 300], stem, "estimates")
    F.fig_literal(tables, {n: "diverged" if n == "TCAC" else "completed" for n in tables}, 1.0, stem, "literal")
    F.fig_long(tables, [100, 200, 300], stem, "long")
    F.fig_tracking_errors(tables, 0.1, stem, "tracking errors")
    F.fig_tracking_forces(tables, LIMIT, stem, "tracking forces")
    F.fig_kick(tables, LIMIT, "paper's", 0.1, stem, "kick")


def _main_axes(fig):
    """The figure's panels that show data (not the insets, the colour bars nor switched-off ones)."""
    return [ax for ax in fig.axes if ax.axison and ax.get_label() != "<colorbar>" and ax.get_lines()]


@pytest.mark.slow
def test_every_controller_line_has_its_one_style(all_drawn):
    seen = set()
    for fig in all_drawn:
        for ax in fig.axes:
            for line in ax.get_lines():
                name = line.get_label()
                if name in NAMES:
                    style = controller_style(name)
                    assert to_rgba(line.get_color()) == to_rgba(style["color"]), (fig._suptitle.get_text(), name)
                    assert line.get_linestyle() == matplotlib.lines.Line2D([], [], ls=style["ls"]).get_linestyle()
                    seen.add(name)
    assert seen == set(NAMES)


@pytest.mark.slow
def test_force_figures_are_linear_with_the_limit_drawn_and_an_inset_when_far_below(tables, drawn, tmp_path):
    F.fig_forces(tables, LIMIT, tmp_path / "far", "far below")  # peaks about 1.2e5 N or less: an inset
    near = {n: _table(i, force_scale=2e5) for i, n in enumerate(NAMES)}  # peaks near the limit: none
    F.fig_forces(near, LIMIT, tmp_path / "near", "near")
    far_fig, near_fig = drawn
    for fig, want_inset in ((far_fig, True), (near_fig, False)):
        panels = [ax for ax in fig.axes if ax.get_title().startswith("leg ")]
        assert len(panels) == 6
        for i, ax in enumerate(panels):
            assert ax.get_yscale() == "linear"
            limits = [line for line in ax.get_lines() if to_rgba(line.get_color()) == to_rgba(LIMIT_STYLE["color"])]
            assert sorted(round(line.get_ydata()[0]) for line in limits) == [-LIMIT, LIMIT]
            lo, hi = ax.get_ylim()
            assert lo <= -LIMIT and hi >= LIMIT
            insets = [c for c in ax.child_axes]
            peak = max(np.max(np.abs(t[f"tau_{i + 1}"])) for t in (tables if want_inset else near).values())
            assert bool(insets) == (peak < F.INSET_BELOW * LIMIT) == want_inset
            if insets:
                assert insets[0].get_ylim()[1] == pytest.approx(1.1 * peak)


@pytest.mark.slow
def test_no_panel_mixes_metres_and_radians_and_every_axis_has_a_unit(all_drawn):
    assert len(all_drawn) == 8
    for fig in all_drawn:
        assert any(ax.get_xlabel() == "t [s]" for ax in fig.axes)  # a shared time axis is labelled once
        for ax in _main_axes(fig):
            ylabel, title = ax.get_ylabel(), ax.get_title()
            assert "[" in ylabel and "]" in ylabel, (fig._suptitle.get_text(), title, ylabel)
            assert ax.get_xlabel() in ("", "t [s]"), title
            if "max |e" in title or "max |e" in ylabel:
                units = {u for u in ("[m]", "[rad]") if u in ylabel}
                assert len(units) == 1, (fig._suptitle.get_text(), title, ylabel)
                group = AXES[:3] if units == {"[m]"} else AXES[3:]
                assert title.endswith(", ".join(group)), title


def test_the_status_label_of_a_stopped_run_lies_inside_its_panel(tables, drawn, tmp_path):
    statuses = {n: "completed" for n in tables} | {"TCAC": "diverged", "AC": "diverged"}
    F.fig_literal(tables, statuses, 1.0, tmp_path / "lit", "literal")
    fig, = drawn
    renderer = fig.canvas.get_renderer()
    labels = [(ax, c) for ax in fig.axes for c in ax.texts if "diverged" in c.get_text()]
    assert {c.get_text() for _, c in labels} == {"TCAC: diverged", "AC: diverged"}
    for ax, label in labels:
        box, frame = label.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1, label.get_text()


def test_the_workspace_numbers_are_those_of_the_slices():
    slices = W.workspace_slices()
    numbers = W.workspace_numbers(slices)
    assert [(s["z"], tuple(s["tilt"])) for s in numbers] == [(z, tuple(t)) for z, t in W.SLICES]
    for sl, s in zip(slices, numbers):
        assert sl.stroke == W.STROKE and sl.cond.shape == (W.GRID_POINTS, W.GRID_POINTS)
        assert s["reachable_fraction"] == pytest.approx(np.mean(sl.reachable))
        assert s["max_cond"] == pytest.approx(np.max(sl.cond[np.isfinite(sl.cond)]))
        assert s["max_holding"] == pytest.approx(np.max(sl.holding[np.isfinite(sl.holding)]))
        assert s["holding_over_limit"] == pytest.approx(s["max_holding"] / sl.force_limit)
    level, tilted = numbers[0], numbers[2]
    assert not level["singular"] and tilted["singular"]
    assert level["holding_over_limit"] < 1 < tilted["holding_over_limit"]
    text = W.workspace_section(numbers, "fig_workspace.png")[1][1]
    for s in numbers:
        assert f"{s['reachable_fraction']:.1%} of the square is reachable" in text
        assert f"{s['max_cond']:.3g}" in text and f"{s['max_holding']:.3g} N" in text


@pytest.mark.slow
def test_the_tracking_force_panel_against_the_limit_gets_an_inset_when_far_below(tables, drawn, tmp_path):
    F.fig_tracking_forces(tables, LIMIT, tmp_path / "far", "far below")
    F.fig_tracking_forces(tables, 1.1 * max(np.max(np.abs(t[f"tau_{i}"])) for t in tables.values() for i in range(1, 7)),
                          tmp_path / "near", "near")
    for fig, want in zip(drawn, (True, False)):
        panel, = [ax for ax in fig.axes if ax.get_title() == "max_i |tau_i| against the limit"]
        assert panel.get_yscale() == "linear" and bool(panel.child_axes) == want


def _thin_by_definition(y: np.ndarray, buckets: int) -> np.ndarray:
    """The indices a thinned line keeps, straight from the definition: per bucket (the samples
    between ``floor(k n / buckets)`` and the next such bound), the first index of its smallest and
    of its largest finite value, its first index if it has none; and the last sample."""
    n = len(y)
    keep = {n - 1}
    for k in range(buckets):
        a, b = int(k * n / buckets), int((k + 1) * n / buckets)
        finite = [i for i in range(a, b) if np.isfinite(y[i])]
        if not finite:
            keep.add(a)
            continue
        keep.add(min(finite, key=lambda i: (y[i], i)))
        keep.add(min(finite, key=lambda i: (-y[i], i)))
    return np.array(sorted(keep))


@pytest.mark.parametrize("case", range(12))
def test_a_thinned_line_keeps_every_buckets_extremes(case):
    """Long lines are drawn thinned to each bucket's min and max (ties, NaN, +-inf and all-NaN
    buckets included); the kept samples are exactly those of the definition, in order."""
    rng = np.random.default_rng(case)
    n, buckets = int(rng.integers(500, 5000)), int(rng.integers(5, 200))
    y = np.round(rng.normal(size=n), int(rng.integers(0, 3)))  # rounded: ties within a bucket
    bad = rng.random(n) < (0.0, 0.02, 0.6)[case % 3]
    y[bad] = rng.choice([np.nan, np.inf, -np.inf], int(bad.sum()))
    if case % 4 == 0:
        y[n // 4 : n // 2] = np.nan  # whole buckets without a finite value
    t = np.linspace(0.0, 1.0, n)
    tt, yy = F._thin(t, y, buckets)
    idx = _thin_by_definition(y, buckets)
    assert np.array_equal(tt, t[idx]) and np.array_equal(yy, y[idx], equal_nan=True)
    short = y[: 2 * buckets]  # a line this short is drawn whole
    assert F._thin(t[: 2 * buckets], short, buckets)[1] is short


def _texts(fig):
    """(what, window extent, its axes) of every visible text the figure shows: suptitle, titles, axis labels,
    offset texts, tick labels, legends and annotations (laid out: all_drawn's figures are drawn)."""
    renderer = fig.canvas.get_renderer()
    items = [("suptitle", fig._suptitle.get_window_extent(renderer), None)] if fig._suptitle is not None else []
    for ax in fig.axes:
        if not (ax.get_visible() and ax.axison):
            continue
        for title in (ax.title, ax._left_title, ax._right_title):
            if title.get_text():
                items.append((f"title {title.get_text()!r}", title.get_window_extent(renderer), ax))
        for axis in (ax.xaxis, ax.yaxis):
            texts = [axis.label, axis.offsetText] + [lab for tick in axis._update_ticks() for lab in (tick.label1, tick.label2)]
            items += [(f"{axis.axis_name} text {t.get_text()!r} of {ax.get_title()!r}", t.get_window_extent(renderer), ax)
                      for t in texts if t.get_visible() and t.get_text()]
        if ax.get_legend() is not None:
            items.append((f"legend of {ax.get_title()!r}", ax.get_legend().get_window_extent(renderer), ax))
        items += [(f"text {t.get_text()[:20]!r}", matplotlib.text.Text.get_window_extent(t, renderer), ax) for t in ax.texts]
    return items


@pytest.mark.slow
def test_every_text_of_every_figure_is_inside_it_and_overlaps_no_other(all_drawn):
    """The figures are laid out with fixed margins (not matplotlib's constrained layout, which measured every text
    on every draw): on these runs no title, label, tick label, offset text, legend or note is cut by the figure's
    edge, lies on another text (a legend over its own axes' lines is fine) or on a panel it does not belong to."""
    def overlap(p, q):
        return min(p.x1, q.x1) - max(p.x0, q.x0) > 1.0 and min(p.y1, q.y1) - max(p.y0, q.y0) > 1.0

    problems = []
    for fig in all_drawn:
        name, (W, H) = fig._suptitle.get_text(), (fig.bbox.width, fig.bbox.height)
        items = _texts(fig)
        problems += [f"{name}: {what} cut by the edge" for what, bb, _ in items
                     if bb.x0 < -0.5 or bb.y0 < -0.5 or bb.x1 > W + 0.5 or bb.y1 > H + 0.5]
        problems += [f"{name}: {a} on {b}" for i, (a, pa, axa) in enumerate(items) for b, pb, axb in items[i + 1:]
                     if overlap(pa, pb) and not ("legend" in a + b and axa is axb)]
        panels = [ax for ax in fig.axes if ax.get_visible() and ax.axison]
        problems += [f"{name}: {what} on the panel {p.get_title()!r}" for what, bb, ax in items for p in panels
                     if ax is not None and p is not ax and p not in ax.child_axes and ax not in p.child_axes
                     and overlap(bb, p.get_window_extent())]
    assert not problems, problems
