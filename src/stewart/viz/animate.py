"""The platform in motion as a plotly figure, and that figure as a self-contained HTML file.

What one panel shows (docs/animate.md):

* the base: a grey plate through the base joints (fixed);
* the six legs, from each base joint to its top joint, coloured by ``|tau_i| / force_limit`` on the
  fixed scale :data:`FORCE_COLORSCALE` (0: no load, 1: at the limit), shown by a colour bar;
* with a stroke ``(L_min, L_max)``: a diamond at the middle of each leg coloured by where the leg
  length sits in its stroke, on :data:`STROKE_COLORSCALE` (0: L_min, 0.5: mid-stroke, 1: L_max),
  with a second colour bar (a second colour channel, so the leg's own colour stays the force);
* the top plate through the top joints at the pose q, in the controller's colour (the one it has in
  every figure, :func:`stewart._internal.styles.controller_color`);
* a translucent grey "ghost" of the top plate and legs at the reference pose q_d.

Frames are taken at a fixed rate of simulated time (``fps``), each showing the table row closest
in time; coordinates are rounded to :data:`COORD_DECIMALS` decimals of a metre and colours to
:data:`FRACTION_DECIMALS`, which keeps the file small. Play, pause and a time slider drive them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from plotly.subplots import make_subplots

from ..errors import ValidationError
from ..kinematics import leg_lengths
from ..platform import Platform
from .poses import (
    LAYOUTS,
    force_fraction,
    frame_times,
    nearest_rows,
    polygon_order,
    stroke_fraction,
    top_vertices,
)
from .run_folder import RunTrack

__all__ = ["FORCE_COLORSCALE", "STROKE_COLORSCALE", "MAX_RUNS", "LAYOUTS", "DIV_ID", "COORD_DECIMALS",
           "FRACTION_DECIMALS", "animation_figure", "animation_figure_dict", "plate_color", "animation_html",
           "animation_html_fragment", "write_animation"]

#: |tau| / force limit -> leg colour: dark grey (no load), amber (half the limit), red (at the limit).
FORCE_COLORSCALE = ((0.0, "rgb(77, 77, 77)"), (0.5, "rgb(245, 158, 11)"), (1.0, "rgb(215, 25, 28)"))
#: Position in the stroke -> marker colour: blue at L_min, white at mid-stroke, green at L_max.
STROKE_COLORSCALE = ((0.0, "rgb(33, 102, 172)"), (0.5, "rgb(247, 247, 247)"), (1.0, "rgb(26, 152, 80)"))
#: Most runs one figure shows.
MAX_RUNS = 4
#: The id of the figure's <div> in the HTML (the headless-browser check finds the graph by it).
DIV_ID = "stewart-animation"
#: Decimals of a metre kept in the coordinates (0.1 mm).
COORD_DECIMALS = 4
#: Decimals kept in the force and stroke fractions.
FRACTION_DECIMALS = 3

_GHOST = "rgba(80, 80, 80, 0.55)"
_BASE = "rgb(110, 110, 110)"
_CONFIG = {"displaylogo": False, "responsive": True}


def animation_figure(platform: Platform, runs: Sequence[RunTrack], force_limit: float,
                     stroke: tuple[float, float] | None = None, fps: float = 25.0, duration: float | None = None,
                     layout: str = "side", title: str | None = None) -> go.Figure:
    """A 3-D animation of the platform under one or more runs, as a plotly Figure.

    The figure of :func:`animation_figure_dict` with the same arguments, checked by plotly
    (an invalid property raises) and wrapped as a ``go.Figure`` to restyle or show.
    """
    return go.Figure(animation_figure_dict(platform, runs, force_limit, stroke, fps, duration, layout, title))


def animation_figure_dict(platform: Platform, runs: Sequence[RunTrack], force_limit: float,
                          stroke: tuple[float, float] | None = None, fps: float = 25.0,
                          duration: float | None = None, layout: str = "side", title: str | None = None) -> dict:
    """A 3-D animation of the platform under one or more runs, as plotly's figure dict.

    The layout and the first frame's traces are checked by plotly; the frames (a few thousand
    traces, which a ``go.Figure`` would build and check one property at a time, some 20 times
    slower) are plain dicts of the same keys. :func:`animation_html` and
    :func:`animation_html_fragment` write it as they write the Figure, to the same page.

    Parameters
    ----------
    platform : Platform
        The platform the runs moved (its base and top joints).
    runs : sequence of RunTrack
        One to :data:`MAX_RUNS` runs of the same task.
    force_limit : float [N]
        The force at which a leg shows the top of the colour scale.
    stroke : (float, float) or None [m]
        ``(L_min, L_max)``: draw each leg's place in its stroke; None: no stroke markers.
    fps : float [1/s]
        Frames per second of simulated time; frames at ``k / fps`` for k = 0 .. floor(duration fps).
    duration : float or None [s]
        Length of the animation; default: the longest run.
    layout : {"side", "overlay"}
        One panel per run, side by side, or all runs in one panel (one ghost, the first run's).
    title : str, optional
        Figure title.

    Returns
    -------
    dict
        ``{"data", "layout", "frames"}``, as ``go.Figure.to_dict`` gives them. Static traces (the
        base) first, then per run the legs, the stroke markers (with a stroke), the top plate and
        its fill, and the ghost and its fill; ``frames`` update all but the base. The play and
        pause buttons and the slider play the frames at ``fps``, so one second of simulated time
        lasts one second.

    Raises
    ------
    ValidationError
        For a layout, force limit, run count or frame rate outside what is allowed.
    """
    if layout not in LAYOUTS:
        raise ValidationError("--layout", layout, f"one of {', '.join(LAYOUTS)}")
    if not (isinstance(force_limit, (int, float)) and np.isfinite(force_limit) and force_limit > 0):
        raise ValidationError("force_limit", force_limit, "a force > 0 [N]")
    if not 1 <= len(runs) <= MAX_RUNS:
        raise ValidationError("--controller", [r.controller for r in runs],
                              f"1 to {MAX_RUNS} runs (choose them with --controller)")
    duration = max(r.end_time for r in runs) if duration is None else float(duration)
    times = frame_times(duration, fps)
    order = polygon_order(platform.top_points)
    panels = len(runs) if layout == "side" else 1
    fig = _canvas(runs, panels)
    sampled = [_sample(platform, run, times) for run in runs]

    for p in range(panels):
        fig.add_traces(_base_traces(platform, p), rows=1, cols=p + 1)
    dynamic = []  # (trace builder per frame index) in trace order
    for k, (run, s) in enumerate(zip(runs, sampled)):
        col = (k if layout == "side" else 0) + 1
        first = k == 0
        builders = [lambda i, s=s, run=run, first=first: _legs(platform, s, i, force_limit, run.controller, first)]
        if stroke is not None:
            builders.append(lambda i, s=s, run=run, first=first: _stroke_markers(platform, s, i, stroke,
                                                                                  run.controller, first))
        color = plate_color(run)
        builders += [lambda i, s=s, run=run, color=color: _plate(s["top"][i], order, color,
                                                                 f"{run.controller}: top plate", i == 0),
                     lambda i, s=s, color=color: _plate_fill(s["top"][i], order, color, 0.35, i == 0)]
        if layout == "side" or first:
            builders += [lambda i, s=s, first=first: _ghost(platform, s["ghost"][i], order, first, i == 0),
                         lambda i, s=s: _plate_fill(s["ghost"][i], order, _GHOST, 0.15, i == 0)]
        start = len(fig.data)
        fig.add_traces([b(0) for b in builders], rows=1, cols=col)
        dynamic += [(start + j, b) for j, b in enumerate(builders)]

    indices = [i for i, _ in dynamic]
    names = [_frame_name(i) for i in range(len(times))]
    fig.update_layout(**_controls(times, names, fps))
    _fix_scenes(fig, platform, sampled, panels)
    # the controls under the panels, the legend under the controls, the colour bars on the right
    fig.update_layout(title=title, margin=dict(l=10, r=10, t=80 if title else 50, b=150),
                      legend=dict(orientation="h", x=0, y=-0.17, yanchor="top"), height=800,
                      paper_bgcolor="white")
    figure = fig.to_dict()
    figure["frames"] = [dict(data=[b(i) for _, b in dynamic], name=names[i], traces=indices) for i in range(len(times))]
    return figure


def plate_color(run: RunTrack) -> str:
    """The run's top-plate colour, ``"rgb(r, g, b)"``: its controller's colour in every figure."""
    from matplotlib.colors import to_rgb

    from .._internal.styles import controller_color
    from ..control import registry  # noqa: F401  (each controller type declares its colour there)
    r, g, b = (round(255 * c) for c in to_rgb(controller_color(run.controller, run.kind)))
    return f"rgb({r}, {g}, {b})"


def _canvas(runs: Sequence[RunTrack], panels: int) -> go.Figure:
    if panels == 1:
        titles = [" / ".join(_panel_title(r) for r in runs)]
    else:
        titles = [_panel_title(r) for r in runs]
    return make_subplots(rows=1, cols=panels, specs=[[{"type": "scene"}] * panels], subplot_titles=titles,
                         horizontal_spacing=0.02)


def _panel_title(run: RunTrack) -> str:
    if run.status == "completed":
        return run.controller
    return f"{run.controller} ({run.status} at t = {run.end_time:.3g} s)"


def _sample(platform: Platform, run: RunTrack, times: np.ndarray) -> dict:
    """The run at the frame times: its rows, poses, top and ghost vertices (n, 6, 3), forces."""
    rows = nearest_rows(run.t, times)
    q, qd = run.q[rows], run.qd[rows]
    return {"rows": rows, "t": run.t[rows], "q": q, "top": top_vertices(platform, q),
            "ghost": top_vertices(platform, qd), "tau": run.tau[rows],
            "L": np.stack([leg_lengths(platform, qk) for qk in q])}


def _trace(kind: str, **props) -> dict:
    """A trace as plotly's figure dict has it (``go.Scatter3d(...).to_plotly_json()``): properties
    sorted by name at every level and the type last, so that the page has the bytes a Figure writes."""
    return {**_by_name(props), "type": kind}


def _by_name(props: dict) -> dict:
    return {k: _by_name(v) if isinstance(v, dict) else v for k, v in sorted(props.items())}


def _r(x) -> list:
    """Coordinates rounded to 0.1 mm, as plain lists (short decimals in the JSON)."""
    return np.round(np.asarray(x, dtype=float), COORD_DECIMALS).tolist()


def _segments(starts: np.ndarray, ends: np.ndarray) -> tuple[list, list, list]:
    """x, y, z of the segments ``starts[i] -> ends[i]`` (each (6, 3)), separated by gaps (None)."""
    xyz = [[], [], []]
    for a, b in zip(_r(starts), _r(ends)):
        for d in range(3):
            xyz[d] += [a[d], b[d], None]
    return tuple(xyz)


def _closed(points: np.ndarray, order: np.ndarray) -> tuple[list, list, list]:
    ring = np.asarray(points)[np.append(order, order[0])]
    return tuple(_r(ring[:, d]) for d in range(3))


def _base_traces(platform: Platform, panel: int) -> list:
    order = polygon_order(platform.base_points)
    x, y, z = _closed(platform.base_points, order)
    return [_trace("scatter3d", x=x, y=y, z=z, mode="lines+markers", line=dict(color=_BASE, width=4),
                   marker=dict(size=3, color=_BASE), name="base", legendgroup="base",
                   showlegend=panel == 0, hoverinfo="skip"),
            _plate_fill(platform.base_points, order, _BASE, 0.25)]


def _legs(platform: Platform, s: dict, i: int, force_limit: float, name: str, colorbar: bool) -> dict:
    frac = np.round(force_fraction(s["tau"][i], force_limit), FRACTION_DECIMALS)
    x, y, z = _segments(platform.base_points, s["top"][i])
    color = np.repeat(frac, 3).tolist()  # both ends of a leg, and its gap, carry the leg's value
    # numbers for the hover label, whose template is set once: shorter than six strings a frame
    data = [[j + 1, round(float(s["tau"][i][j]), 1), float(frac[j]), round(float(s["L"][i][j]), COORD_DECIMALS)]
            for j in range(6)]
    line = dict(color=color, cmin=0.0, cmax=1.0, width=7)
    trace = dict(x=x, y=y, z=z, customdata=[d for d in data for _ in range(3)], line=line)
    if i == 0:  # the colour scale, its bar and the labels are set once; frames change the numbers
        line.update(colorscale=[list(c) for c in FORCE_COLORSCALE], showscale=colorbar)
        if colorbar:
            line["colorbar"] = dict(title=dict(text="|tau| / force limit", side="right"), x=1.0, len=0.75,
                                    thickness=14)
        trace.update(mode="lines", name=f"{name}: legs (colour: |tau| / limit)", legendgroup=name,
                     hovertemplate=f"{name} leg %{{customdata[0]}}<br>tau = %{{customdata[1]:.4g}} N "
                                   "(%{customdata[2]:.1%} of the limit)<br>L = %{customdata[3]:.4f} m<extra></extra>")
    return _trace("scatter3d", **trace)


def _stroke_markers(platform: Platform, s: dict, i: int, stroke: tuple[float, float], name: str,
                    colorbar: bool) -> dict:
    frac = np.round(stroke_fraction(s["L"][i], stroke), FRACTION_DECIMALS).tolist()
    mid = (platform.base_points + s["top"][i]) / 2
    marker = dict(color=frac)
    trace = dict(x=_r(mid[:, 0]), y=_r(mid[:, 1]), z=_r(mid[:, 2]), marker=marker,
                 customdata=[[j + 1, round(float(s["L"][i][j]), COORD_DECIMALS)] for j in range(6)])
    if i == 0:
        marker.update(colorscale=[list(c) for c in STROKE_COLORSCALE], showscale=colorbar, cmin=0.0, cmax=1.0,
                      size=6, symbol="diamond", line=dict(color="rgb(40, 40, 40)", width=1))
        if colorbar:
            marker["colorbar"] = dict(title=dict(text=f"stroke: 0 = L_min ({stroke[0]:g} m), 1 = L_max "
                                                      f"({stroke[1]:g} m)", side="right"),
                                      x=1.09, len=0.75, thickness=14)
        trace.update(mode="markers", name=f"{name}: stroke used", legendgroup=name,
                     hovertemplate=f"{name} leg %{{customdata[0]}}: L = %{{customdata[1]:.4f}} m, "
                                   "%{marker.color:.1%} of the stroke<extra></extra>")
    return _trace("scatter3d", **trace)


def _plate(points: np.ndarray, order: np.ndarray, color: str, name: str, full: bool) -> dict:
    x, y, z = _closed(points, order)
    if not full:
        return _trace("scatter3d", x=x, y=y, z=z)
    return _trace("scatter3d", x=x, y=y, z=z, mode="lines+markers", line=dict(color=color, width=6),
                  marker=dict(size=3, color=color), name=name, hoverinfo="skip")


def _plate_fill(points: np.ndarray, order: np.ndarray, color: str, opacity: float, full: bool = True) -> dict:
    """A flat plate through the points: a fan of triangles about their centroid."""
    ring = np.asarray(points)[order]
    v = np.vstack([ring.mean(axis=0), ring])
    if not full:
        return _trace("mesh3d", x=_r(v[:, 0]), y=_r(v[:, 1]), z=_r(v[:, 2]))
    k = np.arange(1, 7)
    return _trace("mesh3d", x=_r(v[:, 0]), y=_r(v[:, 1]), z=_r(v[:, 2]), i=[0] * 6, j=k.tolist(),
                  k=(k % 6 + 1).tolist(), color=color, opacity=opacity, flatshading=True, hoverinfo="skip",
                  showlegend=False)


def _ghost(platform: Platform, top: np.ndarray, order: np.ndarray, legend: bool, full: bool) -> dict:
    """The top plate and legs at q_d, in one trace (the ring, then the legs, separated by gaps)."""
    ring = _closed(top, order)
    legs = _segments(platform.base_points, top)
    x, y, z = ([*ring[d], None, *legs[d]] for d in range(3))
    if not full:
        return _trace("scatter3d", x=x, y=y, z=z)
    return _trace("scatter3d", x=x, y=y, z=z, mode="lines", line=dict(color=_GHOST, width=4, dash="dash"),
                  name="reference pose q_d (ghost)", legendgroup="ghost", showlegend=legend, hoverinfo="skip")


def _frame_name(i: int) -> str:
    return str(i)


def _controls(times: np.ndarray, names: list[str], fps: float) -> dict:
    """The play and pause buttons and the time slider."""
    decimals = max(2, int(np.ceil(np.log10(2 * fps))))
    step_ms = 1000.0 / fps  # one second of simulated time per second
    play = dict(label="Play", method="animate",
                args=[None, dict(frame=dict(duration=step_ms, redraw=True), transition=dict(duration=0),
                                 fromcurrent=True, mode="immediate")])
    pause = dict(label="Pause", method="animate",
                 args=[[None], dict(frame=dict(duration=0, redraw=False), transition=dict(duration=0),
                                    mode="immediate")])
    steps = [dict(label=f"{t:.{decimals}f}", method="animate",
                  args=[[n], dict(frame=dict(duration=0, redraw=True), transition=dict(duration=0), mode="immediate")])
             for t, n in zip(times, names)]
    return dict(
        updatemenus=[dict(type="buttons", direction="left", buttons=[play, pause], x=0.0, y=0.0, xanchor="left",
                          yanchor="top", pad=dict(t=10, r=10), showactive=False)],
        sliders=[dict(active=0, steps=steps, x=0.16, len=0.82, y=0.0, yanchor="top", pad=dict(t=10),
                      currentvalue=dict(prefix="t = ", suffix=" s", visible=True), transition=dict(duration=0))])


def _fix_scenes(fig: go.Figure, platform: Platform, sampled: list[dict], panels: int) -> None:
    """The same fixed axes in every panel, over everything any frame shows, with equal scales (a
    range that followed each frame would make the platform jump)."""
    pts = np.vstack([platform.base_points, *(s["top"].reshape(-1, 3) for s in sampled),
                     *(s["ghost"].reshape(-1, 3) for s in sampled)])
    low, high = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * float(np.max(high - low))
    low, high = low - pad, high + pad
    span = high - low
    ratio = span / span.max()
    for p in range(panels):
        key = "scene" if p == 0 else f"scene{p + 1}"
        fig.layout[key].update(
            xaxis=dict(range=[round(low[0], 3), round(high[0], 3)], autorange=False, title="X [m]"),
            yaxis=dict(range=[round(low[1], 3), round(high[1], 3)], autorange=False, title="Y [m]"),
            zaxis=dict(range=[round(low[2], 3), round(high[2], 3)], autorange=False, title="Z [m]"),
            aspectmode="manual", aspectratio=dict(x=ratio[0], y=ratio[1], z=ratio[2]),
            camera=dict(eye=dict(x=1.6, y=-1.6, z=0.9)))


def animation_html(fig: go.Figure | dict, title: str = "stewart animate") -> str:
    """The figure (:func:`animation_figure` or :func:`animation_figure_dict`) as one self-contained
    HTML page: plotly.js inlined, no MathJax, no request to any server (no geo traces, so no
    topojson either)."""
    import html
    page = pio.to_html(fig, include_plotlyjs=True, full_html=True, include_mathjax=False, auto_play=False,
                       div_id=DIV_ID, config=_CONFIG, validate=False)
    return page.replace("<head>", f"<head><title>{html.escape(title)}</title>", 1)


def animation_html_fragment(fig: go.Figure | dict, include_plotlyjs: bool = False, div_id: str = DIV_ID) -> str:
    """The figure as a ``<div>`` and its ``<script>``, to embed in a page.

    Parameters
    ----------
    fig : plotly.graph_objects.Figure or dict
        From :func:`animation_figure`, or its figure dict from :func:`animation_figure_dict`.
    include_plotlyjs : bool
        Inline plotly.js (about 4.8 MB) in the fragment. A page that embeds several animations
        inlines it once: True for the first fragment, False for the others. False alone needs the
        page to load plotly.js itself, before the fragment.
    div_id : str
        The ``id`` of the ``<div>``: unique within the page.
    """
    return pio.to_html(fig, include_plotlyjs=bool(include_plotlyjs), full_html=False, include_mathjax=False,
                       auto_play=False, div_id=div_id, config=_CONFIG, validate=False)


def write_animation(html: str, out: Path, force: bool = False) -> int:
    """Write the page to ``out`` through the data-safety layer; return its size [bytes].

    A new file, or with ``force`` the replacement of a regular file; never anything else
    (:func:`stewart.io.safe.write_new_file`).
    """
    from ..io import write_new_file
    data = html.encode("utf-8")
    write_new_file(Path(out), data, force=force, option="--out")
    return len(data)
