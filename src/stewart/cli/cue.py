"""``stewart cue``: a vehicle log cued into a platform motion by the classical washout or the MPC, checked against the
platform's limits (:mod:`stewart.cueing`)."""

from __future__ import annotations

from pathlib import Path

import typer

from .._internal.console import fail, out_console
from ..errors import StewartError
from .common import FORCE_FOLDER_HELP, OUT_FOLDER_HELP

__all__ = ["cue"]

_LOGS = ("car-lap", "aircraft-takeoff")
#: The shipped washout parameters (``--params NAME``): the files of ``stewart/cueing/params``.
_PARAMS = ("gentle",)


def _shipped_or_path(spec: str, names: tuple, folder: str, suffix: str) -> Path:
    """An existing path wins; else the shipped file ``stewart/cueing/FOLDER/NAME.SUFFIX`` of a name in ``names``."""
    path = Path(spec)
    if path.exists() or spec not in names:
        return path
    from importlib.resources import files

    return Path(str(files("stewart") / "cueing" / folder / f"{spec}.{suffix}"))


def _log_path(vehicle: str) -> Path:
    """A vehicle log's path, or a shipped log's name."""
    return _shipped_or_path(vehicle, _LOGS, "logs", "csv")


def _params_path(spec: str | None) -> Path | None:
    """A parameter file's path, or a shipped set's name (``gentle``)."""
    if spec is None:
        return None
    path = _shipped_or_path(spec, _PARAMS, "params", "toml")
    if not path.is_file():
        from ..errors import ValidationError

        raise ValidationError("--params", spec, f"an existing TOML file, or a shipped set: {', '.join(_PARAMS)}")
    return path


def _platform(spec: str):
    """A preset, a platform TOML file, or a shipped scenario's platform by name (``simulator``)."""
    import os

    from .._internal.shipped import shipped_dir
    from ..platform.presets import PRESETS
    from ..platform.toml_file import load_platform, platform_from_spec

    shipped = shipped_dir("scenario") / "platforms" / f"{spec}.toml"
    if spec not in PRESETS and not os.path.exists(spec) and not spec.endswith(".toml") and shipped.is_file():
        return load_platform(shipped), shipped
    plat = platform_from_spec(spec)
    return plat, (Path(spec) if spec not in PRESETS else None)


def _write_scenario(folder: Path, out: Path, base: dict, base_path: Path, log_file: Path, duration: float,
                    reference: str) -> str:
    import tomli_w

    from ..cueing.scenario import cued_scenario_dict

    data = cued_scenario_dict(base, base_path, out, log_file.name, duration, reference)
    text = (f"# written by `stewart cue` from the scenario {base_path.name} and the vehicle log {log_file.name}: its\n"
            "# plant, controllers and sensor, with the cued motion (reference.*) as the task, from home at rest\n")
    (folder / "scenario.toml").write_text(text + tomli_w.dumps(data))
    return "scenario.toml"


def cue(
    vehicle: str = typer.Argument(..., help="A vehicle log (.csv or .parquet: time, f_x, f_y, f_z, omega_x, omega_y, "
                                  "omega_z) or a shipped one: car-lap, aircraft-takeoff."),
    platform: str | None = typer.Option(None, "--platform", metavar="P", help="A preset (mathworks, liu-6-3), a "
                                        "platform TOML file, or a shipped scenario's platform (simulator)."),
    scenario: str | None = typer.Option(None, "--scenario", metavar="S", help="Instead of --platform: a scenario whose "
                                        "plant, controllers and sensor run the cue; DIR/scenario.toml is written, which "
                                        "`stewart run` and `stewart certify` read."),
    out: Path = typer.Option(..., "--out", help=OUT_FOLDER_HELP),
    params: str | None = typer.Option(None, "--params", metavar="FILE", help="The washout's parameters (TOML; defaults "
                                      "in docs/cueing.md), or a shipped set by name: gentle (smaller, smoother cues "
                                      "that the `cueing` scenario certifies)."),
    method: str = typer.Option("classical", "--method", metavar="classical|mpc", help="The classical washout, or "
                               "model-predictive cueing with the legs' stroke and speed as constraints ([mpc] in "
                               "--params)."),
    fmt: str = typer.Option("csv", "--format", metavar="csv|parquet", help="Table format of DIR/reference and DIR/cue."),
    max_cond: float = typer.Option(100.0, "--max-cond", help="Singularity margin: cond_2(J) above this is a violation."),
    governor: bool = typer.Option(True, "--governor/--no-governor", help="Where the cued motion leaves a limit, "
                                  "scale it towards home until it does not (on by default)."),
    force: bool = typer.Option(False, "--force", help=FORCE_FOLDER_HELP),
) -> None:
    """Cue a vehicle's specific force and angular rate into a platform motion (the classical washout or the MPC), check it against
    the stroke, leg speed, singularity margin and force limit, and write the reference table `stewart run` reads,
    the signals, a summary and a figure. Exits 3 when the motion leaves a limit (the files are written)."""
    from ..cueing import cue_log, load_washout_params, read_vehicle_log, write_cue
    from ..cueing.output import REFERENCE_FILE
    from ..errors import ValidationError
    from ..io import atomic_output_dir

    try:
        if method not in ("classical", "mpc"):
            raise ValidationError("--method", method, "classical or mpc")
        if fmt not in ("csv", "parquet"):
            raise ValidationError("--format", fmt, "csv or parquet")
        if not (max_cond > 1.0):
            raise ValidationError("--max-cond", max_cond, "a number above 1 (cond_2(J) >= 1 always)")
        if (platform is None) == (scenario is None):
            raise ValidationError("--platform", platform, "exactly one of --platform and --scenario")
        log_file = _log_path(vehicle)
        log = read_vehicle_log(log_file)
        params = _params_path(params)
        washout = load_washout_params(params)
        if scenario is not None:
            from ..cueing.scenario import load_base, scenario_platform

            base_path, base, sc = load_base(scenario)
            plat, inputs = scenario_platform(sc), [base_path, *sc.input_files]
        else:
            plat, plat_file = _platform(platform)
            inputs = [] if plat_file is None else [plat_file]
        run = cue_log(log, washout, plat, max_cond, governor, method)
        inputs += [log_file, *([params] if params is not None else [])]
        with atomic_output_dir(out, force, inputs, kind="cue") as tmp:
            extra = {}
            if scenario is not None:  # written first, so that the summary lists it
                reference = f"{REFERENCE_FILE}.{fmt}"
                extra["scenario"] = _write_scenario(tmp, out, base, base_path, log_file, log.duration, reference)
            title = f"{log_file.name} cued on {plat.name}" + (" by MPC" if method == "mpc" else "")
            files = write_cue(run, tmp, fmt, log_file, params, title=title, extra_files=extra)
            files += list(extra.values())
    except StewartError as err:
        fail(err)
    con = out_console()
    con.print(f"wrote {out}: {', '.join(files)}", markup=False, highlight=False)
    summary = run.summary
    gov = summary["governor"]
    final = gov["check"] if gov["acted"] else summary[method]["check"]
    if method == "mpc":
        opt = summary["mpc"]["optimisation"]
        con.print(f"MPC: {opt['updates']} updates at {1 / opt['update_period_s']:g} Hz over {opt['horizon_steps']} steps, "
                  f"median solve {opt['solve_time_median_s'] * 1e3:.3g} ms (worst {opt['solve_time_max_s'] * 1e3:.3g} ms), "
                  f"{opt['unsolved']} unsolved", markup=False, highlight=False)
    perceived = (gov if gov["acted"] else summary[method])["perceived"]["specific_force"]
    con.print("perceived specific force against the vehicle's: correlation " + ", ".join(
        f"{a} {v['correlation']:.3f}" if v["correlation"] is not None else f"{a} -" for a, v in perceived.items())
        + "; RMSE " + ", ".join(f"{a} {v['rmse']:.3g}" for a, v in perceived.items()) + " m/s^2",
        markup=False, highlight=False)
    if gov["acted"]:
        which = "classical" if method == "classical" else "MPC"
        con.print(f"the {which} motion leaves a limit: governed (scale down to {gov['min_scale']:.3f}, "
                  f"{gov['share_of_time_scaled']:.1%} of the time, {gov['rounds']} rounds of tightening)",
                  markup=False, highlight=False)
    lo, hi = final["leg_length_range_m"]
    con.print(f"legs {lo:.4f} to {hi:.4f} m" + (f" (stroke {final['stroke'][0]:g} to {final['stroke'][1]:g} m)"
              if final["stroke"] else "") + f", peak leg speed {final['peak_leg_speed_m_s']:.3g} m/s, cond_2(J) up "
              f"to {final['peak_cond']:.3g}, force of exact tracking up to {final['peak_force_N']:.4g} N (limit "
              f"{final['force_limit_N']:.4g} N); sampled estimates", markup=False, highlight=False)
    bad = {k: v for k, v in final["violations"].items() if v is not None}
    for name, v in bad.items():
        con.print(f"leaves the {name.replace('_', ' ')} limit from t = {v['first_time']:.3f} s (worst {v['worst']:.4g} "
                  f"{v['what']}, limit {v['limit']})", markup=False, highlight=False)
    if bad:
        raise typer.Exit(code=3)
