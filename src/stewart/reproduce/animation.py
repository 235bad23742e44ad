"""The 3-D animations for report.html (:mod:`stewart.viz.animate`): the `paper` runs (TCAC and AC
side by side) and, when the reproduction has it, the `demo` tracking runs; report.md says where to
find them.

The fragment inlines plotly.js once and gives its ``<div>`` a fixed id, so that the same runs give
the same bytes (plotly's ids are random unless given).
"""

from __future__ import annotations

import numpy as np

from ..simulation import AXES, Scenario

__all__ = ["DIV_ID", "FPS", "animation_block", "DEMO_CONTROLLERS"]

#: The ``id`` of the animation's ``<div>`` in report.html.
DIV_ID = "paper-animation"
#: Frames per second of simulated time (4 s of `paper`: 101 frames).
FPS = 25.0
#: The controllers animated, in their panels' order: `paper`'s, and `demo`'s (the best-tracking
#: bounded law and the demo's own PID).
CONTROLLERS = ("TCAC", "AC")
DEMO_CONTROLLERS = ("TCAC-ff", "PID")


def _track(name: str, status: str, table):
    from ..viz.run_folder import RunTrack
    t = np.asarray(table["t"], dtype=float)
    q = np.column_stack([table[f"q_{a}"] for a in AXES])
    qd = np.column_stack([table[f"qd_{a}"] for a in AXES])
    tau = np.column_stack([table[f"tau_{i}"] for i in range(1, 7)])
    keep = np.isfinite(t) & np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(qd), axis=1) \
        & np.all(np.isfinite(tau), axis=1)  # a run that failed may end in a non-finite row
    return RunTrack(name, status, t[keep], q[keep], qd[keep], tau[keep])


def animation_block(tables: dict, statuses: dict, scenario: Scenario, controllers=CONTROLLERS, div_id: str = DIV_ID,
                    include_plotlyjs: bool = True) -> tuple:
    """The report's ``("html", fragment, markdown)`` block of a scenario's runs' animation.

    Parameters
    ----------
    tables : dict
        The scenario's tables by controller name (columns t, q_*, qd_*, tau_*).
    statuses : dict
        The run statuses by controller name.
    scenario : Scenario
        Its plant (the platform drawn) and force limit (the top of the legs' colour scale).
    controllers : sequence of str
        The runs drawn, side by side, in order (those the tables have).
    div_id : str
        The fixed id of the animation's ``<div>``.
    include_plotlyjs : bool
        Inline plotly.js in this fragment: True for the page's first animation only.
    """
    from ..viz.animate import animation_figure_dict, animation_html_fragment
    runs = [_track(name, statuses[name], tables[name]) for name in controllers if name in tables]
    # the figure dict, not a go.Figure: the same page, without plotly building and checking each
    # frame's traces one property at a time (seconds per report)
    fig = animation_figure_dict(scenario.plant, runs, scenario.force_limit, stroke=scenario.stroke, fps=FPS,
                                layout="side", title=f"{scenario.name}: {' and '.join(r.controller for r in runs)}")
    fragment = animation_html_fragment(fig, include_plotlyjs=include_plotlyjs, div_id=div_id)
    note = (f"The 3-D animation of the `{scenario.name}` runs (" + " and ".join(r.controller for r in runs)
            + ", side by side: legs coloured by |tau_i| against the limit, the reference pose as a grey ghost) is in "
            "report.html, under this heading; `stewart animate` draws it for any run folder.")
    return ("html", fragment, note)
