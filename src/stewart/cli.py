"""The `stewart` command line: a thin layer over the Python API."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from .analysis import plant_summary
from .errors import StewartError
from .platform import Platform

app = typer.Typer(help="Bounded-input control of Stewart platforms.", no_args_is_help=True,
                  add_completion=False)
_err = Console(stderr=True, soft_wrap=True)


@app.callback()
def _root() -> None:
    """Bounded-input control of Stewart platforms: model, control, simulate, reproduce."""


def _fail(err: Exception) -> None:
    _err.print(f"[bold red]error:[/] {err}")
    raise typer.Exit(code=2)


def _platform(spec: str) -> Platform:
    """A preset name, or a path to a platform TOML file."""
    from .platform_io import load_platform
    from .presets import PRESETS, by_name
    if spec in PRESETS or not (spec.endswith(".toml") or Path(spec).exists()):
        return by_name(spec)
    return load_platform(spec)


@app.command()
def model(platform: str = typer.Argument(..., help="Preset name (mathworks, liu-6-3) or a platform TOML file."),
          save: Path | None = typer.Option(None, help="Also write the platform as TOML to this path.")) -> None:
    """Print a platform: points, home leg lengths, holding forces, cond(J), M's eigenvalues, weights."""
    try:
        plat = _platform(platform)
        s = plant_summary(plat)
    except StewartError as err:
        _fail(err)
    out = Console(soft_wrap=True)
    out.print(f"[bold]Platform[/] {s.name}: home height {s.home_height:.4f} m, "
              f"force limit {s.force_limit:.4g} N")
    t = Table(title="Legs at home")
    for col in ("leg", "base b_i [m]", "top r_i [m] (platform frame)", "L0 [m]", "holding force [N]"):
        t.add_column(col, justify="right")
    fmt = lambda v: "(" + ", ".join(f"{x:+.4f}" for x in v) + ")"  # noqa: E731
    for i in range(6):
        t.add_row(str(i + 1), fmt(s.base_points[i]), fmt(s.top_points[i]),
                  f"{s.home_leg_lengths[i]:.4f}", f"{s.holding_forces[i]:.2f}")
    out.print(t)
    out.print(f"cond(J) at home: {s.cond_J:.4f}   (smallest singular value {s.sigma_min_J:.4f})")
    out.print("eig(M) at home: " + ", ".join(f"{e:.3f}" for e in s.mass_eigenvalues))
    out.print(f"total weight: {s.total_weight:.2f} N   supported by the actuators (sum tau_i u_iz): "
              f"{s.supported_weight:.2f} N")
    spread = np.ptp(s.holding_forces) / np.max(np.abs(s.holding_forces))
    out.print(f"holding forces: spread {spread:.2e} (relative), "
              f"{np.max(np.abs(s.holding_forces)) / s.force_limit:.2%} of the limit")
    if save is not None:
        from .platform_io import save_platform
        save_platform(plat, save)
        out.print(f"wrote {save}")


def main() -> None:
    app()
