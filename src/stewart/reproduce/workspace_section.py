"""The report's Workspace section: where the `mathworks` platform can go, as three X-Y slices of
:mod:`stewart.certify.workspace` (level at home height, level 0.5 m above it, and tilted to
(0.5, 0.5, 1.2) rad at home height), with a 2.4-4.6 m stroke; the numbers are read off the slices.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..certify.workspace import WorkspaceSlice, workspace_figure, workspace_slice
from ..platform.presets import mathworks

__all__ = ["STROKE", "SLICES", "GRID_POINTS", "workspace_slices", "workspace_numbers", "fig_workspace",
           "workspace_section"]

#: The legs' end-stops of the section [m] (the preset has none).
STROKE = (2.4, 4.6)
#: (Z [m], (beta, gamma, delta) [rad]) of each slice.
SLICES = ((0.0, (0.0, 0.0, 0.0)), (0.5, (0.0, 0.0, 0.0)), (0.0, (0.5, 0.5, 1.2)))
#: Grid points per axis of each slice.
GRID_POINTS = 81
#: Half-width of the X-Y square [m] (the CLI's default).
SPAN = 2.0


def workspace_slices() -> list[WorkspaceSlice]:
    """The section's slices (:data:`SLICES`) of `mathworks` with :data:`STROKE`."""
    platform = dataclasses.replace(mathworks(), stroke=STROKE)
    return [workspace_slice(platform, z=z, tilt=tilt, x_range=(-SPAN, SPAN), y_range=(-SPAN, SPAN), n=GRID_POINTS)
            for z, tilt in SLICES]


def _finite_max(a: np.ndarray) -> float | None:
    finite = a[np.isfinite(a)]
    return float(finite.max()) if finite.size else None


def workspace_numbers(slices: list[WorkspaceSlice]) -> list[dict]:
    """Per slice: ``z`` [m], ``tilt`` [rad], ``reachable_fraction`` and ``stroke_fraction`` (the
    share of poses reachable, and the share whose legs are within the stroke) [1], ``max_cond`` (the largest
    finite cond_2(J) [1]), ``singular`` (whether the slice crosses det J = 0), ``max_holding`` [N]
    (the largest finite holding force), ``force_limit`` [N] and ``holding_over_limit`` [1]."""
    out = []
    for sl in slices:
        top = _finite_max(sl.holding)
        out.append({"z": sl.z, "tilt": sl.tilt.tolist(), "reachable_fraction": sl.reachable_fraction,
                    "stroke_fraction": float(np.mean(sl.legs_ok)),
                    "max_cond": _finite_max(sl.cond),
                    "singular": bool(np.any(sl.det_sign > 0) and np.any(sl.det_sign < 0)),
                    "max_holding": top, "force_limit": sl.force_limit,
                    "holding_over_limit": None if top is None else top / sl.force_limit})
    return out


def fig_workspace(slices: list[WorkspaceSlice], stem: Path, title: str) -> list[str]:
    """The slices' maps as ``stem``.png (no Software tag: the same bytes each time); its name."""
    path = Path(stem).with_suffix(".png")
    workspace_figure(slices, path, title=title)
    return [path.name]


def _slice_name(s: dict) -> str:
    if any(s["tilt"]):
        return f"Tilted to ({', '.join(f'{v:g}' for v in s['tilt'])}) rad at Z = {s['z']:g} m"
    return f"Level at Z = {s['z']:g} m"


def _share(ratio: float) -> str:
    return f"{ratio:.2%} of" if ratio < 1 else f"{ratio:.3g} times"


def _slice_sentence(s: dict) -> str:
    cond = "cond_2(J) is nowhere finite" if s["max_cond"] is None else f"the largest finite cond_2(J) is {s['max_cond']:.3g}"
    force = ("no holding force is finite" if s["max_holding"] is None else
             f"the largest finite holding force {s['max_holding']:.3g} N, {_share(s['holding_over_limit'])} the "
             f"{s['force_limit']:.0e} N limit")
    return (f"{_slice_name(s)}, {s['reachable_fraction']:.1%} of the square is reachable (the stroke alone allows "
            f"{s['stroke_fraction']:.1%}); {cond} and {force}; "
            + ("the slice crosses the singular locus det J = 0." if s["singular"] else "det J keeps its sign."))


def workspace_section(numbers: list[dict], figure: str) -> list[tuple]:
    """The report's blocks: one paragraph and the figure."""
    side = 2 * SPAN
    return [("h2", "Workspace"),
            ("p", f"Where `mathworks` can go with legs of {STROKE[0]:g}-{STROKE[1]:g} m stroke, on a {side:g} m x {side:g} m "
                  f"X-Y square around home ({GRID_POINTS} x {GRID_POINTS} poses per slice, "
                  "`stewart.certify.workspace`, docs/workspace.md). A pose is reachable when its legs are within the "
                  "stroke, cond_2(J) < 1e6 and every leg force that holds the platform still there (J^-T G) is within "
                  "the limit. " + " ".join(_slice_sentence(s) for s in numbers) + " These are static maps at the "
                  "grid's poses: the forces a motion adds on top of holding still are the controller's, and "
                  "`stewart certify` bounds them over a box."),
            ("img", figure, "Workspace of `mathworks`: per slice (row), cond_2(J) (log), the holding force against the "
                            "limit, and the reachable set; the singular locus det J = 0 in red.")]
