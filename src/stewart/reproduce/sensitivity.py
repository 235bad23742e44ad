"""How much of C1 ("TCAC converges faster than AC") survives a change of gains.

A grid over the adaptation gain Gamma, the projection's epsilon (both set in TCAC and in AC) and a
scale on the proportional amplitudes (TCAC's LP1 and LP2, AC's LP); every other gain, the plant,
the poses and the duration are the scenario's own. Each point is run on the calm scenario (no
disturbance, analytic plant) and judged by :func:`stewart.reproduce.verdicts.verdict_c1` on the
overall settling times, measured as :func:`stewart.reproduce.evidence.run_numbers` measures them.

The runs keep only ``t`` and the six errors (all that the settling times depend on), in
``runs/sensitivity/<point>/<controller>.csv``; the numbers are read back from there.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..analysis import settling_time
from ..control.registry import CONTROLLER_TYPES, lookup
from ..errors import ValidationError
from ..simulation import AXES, Scenario, build_controller
from . import verdicts as V
from .document import number_text, settle_text
from .evidence import PAPER_CONTROLLERS, TOLERANCES
from .pool import RunJob
from .runs import read_csv_table

__all__ = [
    "COLUMNS",
    "DEFAULT_GRID",
    "FOLDER",
    "SCALED_GAINS",
    "Grid",
    "GridPoint",
    "grid_jobs",
    "grid_points",
    "overall_settling",
    "own_point",
    "sensitivity_numbers",
    "sensitivity_section",
    "summary_sentence",
    "with_gains",
]

#: Where the grid's runs go, under ``runs/``.
FOLDER = "sensitivity"
#: The columns a grid run keeps: what the settling times are measured from.
COLUMNS = ("t", *(f"e_{a}" for a in AXES))


class _ScaledGains(Mapping):
    """Controller type -> the proportional amplitudes the LP scale multiplies: each type's declared
    ``scaled_gains`` (a KeyError for a type that declares none)."""

    def __getitem__(self, type_: str) -> tuple[str, ...]:
        try:
            scaled = lookup(type_).scaled_gains
        except ValidationError:
            scaled = ()
        if not scaled:
            raise KeyError(type_)
        return scaled

    def __iter__(self) -> Iterator[str]:
        return iter([k for k, v in CONTROLLER_TYPES.items() if v.scaled_gains])

    def __len__(self) -> int:
        return len(list(iter(self)))


#: The proportional amplitudes the LP scale multiplies, per controller type.
SCALED_GAINS = _ScaledGains()
#: What a verdict is shown as, in this order (the figure's colours and the report's counts).
VERDICTS = (V.HOLDS, V.FAILS, V.UNDECIDED)


def _axis(name: str, values) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        out = ()
    if not out or not all(math.isfinite(v) and v > 0 for v in out) or len(set(out)) != len(out):
        raise ValidationError(f"sensitivity.{name}", values, "a non-empty sequence of distinct positive finite numbers")
    return out


@dataclass(frozen=True)
class Grid:
    """The gain grid: ``gamma`` and ``epsilon`` replace the scenario's Gamma and epsilon in TCAC and
    AC; ``lp_scale`` multiplies TCAC's LP1 and LP2 and AC's LP. Each axis in increasing order."""

    gamma: tuple[float, ...] = (0.5, 5.0, 50.0)
    epsilon: tuple[float, ...] = (0.1, 10.0, 500.0)
    lp_scale: tuple[float, ...] = (0.5, 1.0, 2.0)

    def __post_init__(self):
        for name in ("gamma", "epsilon", "lp_scale"):
            object.__setattr__(self, name, tuple(sorted(_axis(name, getattr(self, name)))))

    @property
    def size(self) -> int:
        return len(self.gamma) * len(self.epsilon) * len(self.lp_scale)


#: The grid of the report: 27 points around the gains of `paper` (Gamma = 5, epsilon = 500, scale 1).
DEFAULT_GRID = Grid()


@dataclass(frozen=True)
class GridPoint:
    key: str  #: folder name under ``runs/sensitivity``
    gamma: float
    epsilon: float
    lp_scale: float
    scenario: Scenario = field(repr=False)


def _scaled(value, scale: float):
    """A gain (a number or a per-axis list) times ``scale``."""
    return [scale * float(x) for x in value] if isinstance(value, (list, tuple, np.ndarray)) else scale * float(value)


def with_gains(calm: Scenario, gamma: float, epsilon: float, lp_scale: float) -> Scenario:
    """``calm`` with TCAC and AC only, Gamma and epsilon set and the LP amplitudes scaled; every other
    gain, the plant, the poses and the duration unchanged, on the analytic plant.

    The new gains are checked as a scenario file's would be (a ValidationError names the gain)."""
    specs = []
    for name in PAPER_CONTROLLERS:
        spec = calm.controller(name)
        scaled = {k: _scaled(spec.params[k], lp_scale) for k in SCALED_GAINS[spec.type]}
        new = replace(spec, params={**spec.params, "Gamma": float(gamma), "epsilon": float(epsilon), **scaled})
        try:
            build_controller(new)
        except ValidationError as err:
            raise ValidationError(f"sensitivity.{name}.{err.field}", err.value, err.allowed, calm.source) from None
        specs.append(new)
    return replace(calm, controllers=tuple(specs), disturbances=(), engine="analytic")


def _key(gamma: float, epsilon: float, lp_scale: float) -> str:
    return f"Gamma{gamma:g}_eps{epsilon:g}_LP{lp_scale:g}"


def grid_points(calm: Scenario, grid: Grid = DEFAULT_GRID) -> tuple[GridPoint, ...]:
    """Every point of ``grid`` on ``calm``: LP scale slowest, then Gamma, then epsilon."""
    return tuple(GridPoint(_key(g, e, s), g, e, s, with_gains(calm, g, e, s))
                 for s in grid.lp_scale for g in grid.gamma for e in grid.epsilon)


def own_point(calm: Scenario, grid: Grid = DEFAULT_GRID) -> str | None:
    """The key of the point with the scenario's own gains, or None if the grid does not hold it
    (TCAC and AC with different or per-axis Gamma or epsilon, values off the grid, no scale 1)."""
    own = [(calm.controller(n).params["Gamma"], calm.controller(n).params["epsilon"]) for n in PAPER_CONTROLLERS]
    if not all(isinstance(x, (int, float)) for pair in own for x in pair) or len(set(own)) != 1:
        return None  # per axis, or not the same in both controllers
    gamma, epsilon = (float(x) for x in own[0])
    if gamma in grid.gamma and epsilon in grid.epsilon and 1.0 in grid.lp_scale:
        return _key(gamma, epsilon, 1.0)
    return None


def grid_jobs(points: tuple[GridPoint, ...]) -> list[RunJob]:
    """The runs of the grid, TCAC and AC at each point, each keeping :data:`COLUMNS` only."""
    return [RunJob(f"{FOLDER}/{p.key}", p.scenario, spec.name, COLUMNS) for p in points for spec in p.scenario.controllers]


def overall_settling(table) -> dict:
    """Overall settling time [s] per tolerance label of :data:`TOLERANCES` (None: never settles),
    as :func:`stewart.analysis.run_metrics` has it: the latest of the six axes' settling times."""
    out = {}
    for tol in TOLERANCES:
        per_axis = [settling_time(table["t"], table[f"e_{a}"], tol) for a in AXES]
        out[f"{tol:g}"] = None if any(v is None for v in per_axis) else float(max(per_axis))
    return out


def sensitivity_numbers(runs_dir: Path, calm: Scenario, grid: Grid = DEFAULT_GRID) -> dict:
    """C1 at every point of ``grid`` on ``calm``, from the tables and statuses in ``runs_dir/sensitivity``.

    Returns
    -------
    dict
        ``axes`` (Gamma, epsilon, lp_scale), ``scaled_gains`` (controller -> its LP gains at scale 1),
        ``duration`` [s], ``own_point`` (key or None), ``rule`` of C1, ``points`` (one entry per
        point: its gains, the statuses, the settling times [s] per tolerance and the verdict with
        its reason), ``counts`` (verdict -> number of points) and ``total``.
    """
    own = own_point(calm, grid)
    rows, rule = [], None
    for p in grid_points(calm, grid):
        folder = runs_dir / FOLDER / p.key
        status = {k: v["status"] for k, v in json.loads((folder / "status.json").read_text(encoding="utf-8")).items()}
        settle = {k: overall_settling(read_csv_table(folder / f"{k}.csv")) for k in PAPER_CONTROLLERS}
        v = V.verdict_c1(settle["TCAC"], settle["AC"], all(status[k] == "completed" for k in PAPER_CONTROLLERS))
        rule = v["rule"]
        rows.append({"key": p.key, "Gamma": p.gamma, "epsilon": p.epsilon, "lp_scale": p.lp_scale, "own": p.key == own,
                     "status": status, "settling": settle, "verdict": v["verdict"], "why": v["why"]})
    scaled = {n: {k: calm.controller(n).params[k] for k in SCALED_GAINS[calm.controller(n).type]} for n in PAPER_CONTROLLERS}
    return {"axes": {"Gamma": list(grid.gamma), "epsilon": list(grid.epsilon), "lp_scale": list(grid.lp_scale)},
            "scaled_gains": scaled, "duration": calm.duration, "own_point": own,
            "tolerances": [f"{t:g}" for t in TOLERANCES], "rule": rule,
            "points": rows, "counts": {v: sum(r["verdict"] == v for r in rows) for v in VERDICTS}, "total": len(rows)}


def summary_sentence(numbers: dict) -> str:
    """One sentence with the counts of ``numbers`` (from :func:`sensitivity_numbers`)."""
    c, n = numbers["counts"], numbers["total"]
    text = (f"C1 holds at {c[V.HOLDS]} of the {n} grid points, fails at {c[V.FAILS]} and undecided at "
            f"{c[V.UNDECIDED]}")
    own = [r for r in numbers["points"] if r["own"]]
    if own:
        text += (f"; at the scenario's own gains (Gamma = {own[0]['Gamma']:g}, epsilon = {own[0]['epsilon']:g}, "
                 f"LP scale 1) it {own[0]['verdict']}")
    return text + "."


def sensitivity_section(sens: dict, figure: str) -> list[tuple]:
    """C1 over the gain grid: what the grid is, the counts, the figure and one row per point."""
    ax = sens["axes"]
    lp = "; ".join(
        f"{name}'s {', '.join(f'{k} = {_gain(v)}' for k, v in gains.items())}" for name, gains in sens["scaled_gains"].items()
    )
    own = sens["own_point"]
    rows = [
        [
            number_text(r["lp_scale"], "g"),
            number_text(r["Gamma"], "g"),
            number_text(r["epsilon"], "g"),
            f"**{r['verdict']}**" + (" (the scenario's own gains)" if r["own"] else ""),
            *(f"{settle_text(r['settling']['TCAC'][k])} / {settle_text(r['settling']['AC'][k])}" for k in sens["tolerances"]),
            r["why"]
            if all(s == "completed" for s in r["status"].values())
            else r["why"] + ": " + ", ".join(f"{k} {s}" for k, s in r["status"].items()),
        ]
        for r in sens["points"]
    ]
    by_scale = "; ".join(
        f"LP scale {s:g}: "
        + ", ".join(f"{sum(r['verdict'] == v and r['lp_scale'] == s for r in sens['points'])} {v}" for v in VERDICTS)
        for s in ax["lp_scale"]
    )
    return [
        ("h2", "Sensitivity of C1 to the gains"),
        (
            "p",
            f"C1 judged again, by the same rule, on `paper` without the disturbance ({number_text(sens['duration'], 'g')} s, "
            f"analytic plant) over a grid of {sens['total']} gain points: Gamma in "
            f"{{{', '.join(f'{x:g}' for x in ax['Gamma'])}}} "
            f"and epsilon in {{{', '.join(f'{x:g}' for x in ax['epsilon'])}}}, set in both TCAC and AC, and an LP scale in "
            f"{{{', '.join(f'{x:g}' for x in ax['lp_scale'])}}} multiplying {lp}. Every other gain is the scenario's own. "
            + (
                "The scenario's own gains are outlined in black."
                if own
                else "The scenario's own gains are not a point of this grid."
            ),
        ),
        ("p", f"{summary_sentence(sens)} By LP scale: {by_scale}."),
        (
            "img",
            figure,
            (
                "C1 over the gain grid, one panel per LP scale: each cell is coloured by the verdict and shows "
                "TCAC's and AC's overall settling times at each tolerance (never: not settled by the end)."
            ),
        ),
        ("table", ["LP scale", "Gamma", "epsilon", "C1", *(f"settle {k} TCAC / AC" for k in sens["tolerances"]), "why"], rows),
    ]


def _gain(v) -> str:
    return ", ".join(f"{x:g}" for x in v) if isinstance(v, list) else f"{v:g}"
