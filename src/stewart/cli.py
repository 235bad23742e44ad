"""The `stewart` command line: a thin layer over the Python API."""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.markup import escape

from .console import error_console, out_console, wide_console
from .console import fail as _fail
from .errors import StewartError
from .executor import SCHEDULER_HELP

# Only typer, rich and light modules at the top: each command imports what it uses in its body,
# so that `stewart --help` and a bad argument answer at once (numpy, numba, scipy load for work).
if TYPE_CHECKING:
    from .platform import Platform

app = typer.Typer(
    help="Bounded-input control of Stewart platforms.",
    no_args_is_help=True,
    rich_markup_mode=None,
    add_completion=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"stewart {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """Bounded-input control of Stewart platforms: model, control, simulate, reproduce."""


SET_HELP = (
    "KEY.PATH=VALUE: override a scenario field before it is validated, by the dotted paths campaigns use "
    "(e.g. controller.TCAC.LP1=2e5, task.duration=0.5); VALUE is TOML. Repeatable."
)


def _platform(spec: str) -> Platform:
    """A preset name, or a path to a platform TOML file."""
    from .platform_io import platform_from_spec
    return platform_from_spec(spec)


from .mujoco_plant.cli import model  # noqa: E402

app.command()(model)
from .shipped import scenario_argument  # noqa: E402  (a path or a shipped name, resolved at parse time)
from .shipped_cli import list_shipped  # noqa: E402

app.command("list")(list_shipped)


@app.command()
def run(
    scenario: Path = typer.Argument(..., help="Scenario TOML file or shipped name (stewart list).", parser=scenario_argument),
    out: Path = typer.Option(..., "--out", help="Output folder: new, empty, or an earlier stewart output (written atomically)."),
    fmt: str = typer.Option(
        "csv",
        "--format",
        metavar="csv|parquet|mat",
        help="Table format of DIR/<controller>.csv|parquet|mat: csv, parquet or mat.",
    ),
    controller: list[str] | None = typer.Option(None, "--controller", metavar="NAME", help="Run only these (repeatable)."),
    no_disturbance: bool = typer.Option(False, "--no-disturbance", help="Drop the scenario's disturbances."),
    integrator: str | None = typer.Option(None, help="Override: rk4 or dop853."),
    plant: str | None = typer.Option(None, "--plant", help="Override the plant: analytic or mujoco."),
    force: bool = typer.Option(
        False,
        "--force",
        help="Replace a non-empty --out folder that is not a stewart output (never a file, nor a folder holding an input).",
    ),
    sets: list[str] | None = typer.Option(None, "--set", metavar="KEY.PATH=VALUE", help=SET_HELP),
    figure: bool = typer.Option(
        False, "--figure/--no-figure", help="Also draw DIR/runs.png (matplotlib: about 1.3 s more)."
    ),
) -> None:
    """Simulate a scenario: DIR/<controller>.csv and DIR/summary.json (and DIR/runs.png with --figure)."""
    from .runner import RunOptions, run_scenario

    try:
        opts = RunOptions(
            fmt=fmt,
            controllers=tuple(controller or ()),
            no_disturbance=no_disturbance,
            integrator=integrator,
            plant=plant,
            force=force,
            sets=tuple(sets or ()),
            figure=figure,
        )
        summary = run_scenario(scenario, out, opts, console=wide_console())
    except StewartError as err:
        _fail(err)
    if any(r["status"] != "completed" for r in summary["runs"].values()):
        raise typer.Exit(code=1)


@app.command()
def check(
    scenario: Path = typer.Argument(..., help="Scenario TOML file or shipped name (stewart list).", parser=scenario_argument),
    samples: int = typer.Option(2000, help="Samples for the sampled maxima (m_bar, xi_chi, box bounds)."),
    seed: int = typer.Option(0, help="Seed of those samples."),
    as_json: bool = typer.Option(False, "--json", help="Print the whole report, advice list included, as JSON."),
    strict: bool = typer.Option(
        False,
        "--strict",
        help="Exit 3 when any check fails (a singular crossing, a force bound above the limit, a violated condition): a CI gate.",
    ),
    sets: list[str] | None = typer.Option(None, "--set", metavar="KEY.PATH=VALUE", help=SET_HELP),
) -> None:
    """Before simulating: the path's singularities, the a-priori force bounds, Theorem 1's conditions,
    and for whatever fails, which gain to change and to what."""
    from .checks import check_scenario, failed_checks, report_json
    from .errors import ValidationError
    from .overrides import load_with_overrides

    try:
        if samples < 1 or samples > 10_000_000:
            raise ValidationError("--samples", samples, "a whole number from 1 to 10000000")
        if not 0 <= seed < 2**63:
            raise ValidationError("--seed", seed, "a whole number from 0 to 2**63 - 1")
        sc = load_with_overrides(scenario, sets or ())
        rep = check_scenario(sc, samples=samples, seed=seed)
    except StewartError as err:
        _fail(err)
    failed = failed_checks(rep)
    if as_json:
        typer.echo(report_json(rep))
    else:
        _print_check(out_console(), rep)
        if strict and failed:
            out_console().print(f"[red]--strict: {len(failed)} check(s) failed[/]: " + escape("; ".join(failed)))
    if strict and failed:
        raise typer.Exit(code=3)


_LONG_NOTE = re.compile(r"\([^()]{40,}\)")  # a parenthesised note on how a number was estimated


def _once(text: str, seen: set[str]) -> str:
    """``text`` with every long parenthesised note already printed replaced by "(as above)"."""

    def short(match: re.Match) -> str:
        if match.group(0) in seen:
            return "(as above)"
        seen.add(match.group(0))
        return match.group(0)

    return _LONG_NOTE.sub(short, text)


def _vector(q) -> str:
    return "[" + ", ".join(f"{x:.4f}" for x in q) + "]"


def _print_check(out, rep: dict) -> None:
    """The check report as text: each estimation note printed once, and a bound over a region that
    holds a singular pose (det J = 0 on the path, or an infinite bound) said to be unbounded."""
    import numpy as np

    p = rep["path"]
    out.print(f"[bold]{escape(rep['scenario'])}[/]: straight path q0 -> q_d")
    if p["crosses_singularity"]:
        for s, q in zip(p["crossings_s"], p["crossings_q"]):
            out.print(f"  [red]crosses a singularity[/] (det J = 0) at s = {s:.4f}, q = {_vector(q)}")
    else:
        out.print(f"  no singular crossing; worst cond_2(J) = {p['worst_cond']:.4g} at s = {p['worst_s']:.3f}")
    # the path lies in the region box: a crossing makes the bounds along it and over the box unbounded
    singular_q = p["crossings_q"][0] if p["crosses_singularity"] else None
    limit = rep["force_limit"]
    seen: set[str] = set()

    box_singular_q = rep.get("region", {}).get("singular_q") or singular_q

    def unbounded(*values: float, at=None) -> str | None:
        if at is None and all(np.isfinite(values)):
            return None
        where = f" at q = {_vector(at)}" if at is not None else ""
        return f"[red]unbounded[/] (singular pose{where})"

    flag = lambda v: "[red]exceeds[/]" if v > limit else "[green]within[/]"  # noqa: E731
    for name, c in rep["controllers"].items():
        out.print(f"[bold]{escape(name)}[/] ({c['type']})")
        if "bounds" not in c:
            out.print("  not of the bounded family (17): no a-priori bound, no Theorem 1")
            continue
        b, bx = c["bounds"], c["bounds"]["box"]
        out.print(
            f"  commanded force at t = 0: max |tau| = {c['tau_at_t0_max']:.4g} N, {flag(c['tau_at_t0_max'])} the limit "
            f"{limit:.4g} N"
        )
        out.print(f"  bound (39) at q0 {b['at_q0_bound39']:.4g} N, row-wise {b['at_q0_rowwise_max']:.4g} N")
        path_text = unbounded(b["path_bound39_max"], b["path_rowwise_max"], at=singular_q)
        out.print(
            "  along the path: (39) and row-wise " + path_text
            if path_text
            else f"  along the path: (39) {b['path_bound39_max']:.4g} N {flag(b['path_bound39_max'])}, "
            f"row-wise {b['path_rowwise_max']:.4g} N {flag(b['path_rowwise_max'])} the limit"
        )
        box_text = unbounded(bx["bound39_max"], bx["rowwise_max"], at=box_singular_q)
        out.print(
            "  over the region box: (39) and row-wise " + box_text
            if box_text
            else f"  over the region box: (39) {bx['bound39_max']:.4g} N, row-wise {bx['rowwise_max']:.4g} N "
            + _once("(sampled: a lower estimate of the box maximum)", seen)
        )
        if c.get("theorem1"):
            out.print(
                "  Theorem 1 "
                + _once(
                    "(decided rigorously: 'satisfied' = proven with the rigorous constants, "
                    "'violated' = a sampled witness, 'undecided' otherwise)",
                    seen,
                )
            )
            scope = rep.get("theorem1_scope")
            if scope and "theorem1_scope" not in seen:  # what 'satisfied' is about, once per report
                seen.add("theorem1_scope")
                out.print(f"  Theorem 1 is about {escape(scope['covers'])}", highlight=False)
                for text in scope["not_covered"]:
                    out.print(f"    [yellow]not covered[/]: {escape(text)}", highlight=False)
        for cond in c.get("theorem1", []):
            colour = {"satisfied": "green", "violated": "red"}.get(cond["status"], "yellow")
            out.print(f"  {cond['name']}: [{colour}]{cond['status']}[/]  lhs = {cond['lhs']:.4g}, rhs = {cond['rhs']:.4g}")
            n = cond["numbers"]
            sides = [
                f"{k}: sampled {n[k]:.6g}, proven " + ("not finite" if n[k + "_proven"] is None else f"{n[k + '_proven']:.6g}")
                for k in ("m_bar", "xi_chi")
                if k + "_proven" in n and k in n
            ]
            if sides:
                out.print("      " + "; ".join(sides))
            out.print(f"      {escape(_once(cond['how'], seen))}", highlight=False)
        advice = [a for a in rep["advice"] if a["controller"] == name]
        if advice:  # after the failing checks: what to change (stewart.analysis.advice)
            out.print("  [bold]advice[/] (one change at a time, all else equal; each re-checked before it is given):")
            for a in advice:
                out.print(f"    - {escape(a['text'])}", highlight=False)


def _pose_list(text: str, what: str, count: int = 6) -> list[float]:
    import numpy as np

    from .errors import ValidationError

    try:
        values = [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        example = "'0.2,0.1,0.5,0.1,0.4,0.9' [m, rad]" if count == 6 else "'0,0,0.5' [rad]"
        raise ValidationError(what, text, f"{count} finite numbers, e.g. {example}")
    return values


@app.command()
def certify(
    scenario: Path = typer.Argument(..., help="Scenario TOML file or shipped name (stewart list).", parser=scenario_argument),
    controller: list[str] | None = typer.Option(
        None, "--controller", metavar="NAME", help="Certify only these (repeatable); default: every tcac, ac and tpd controller."
    ),
    box: tuple[str, str] | None = typer.Option(
        None,
        "--box",
        metavar="LOWER UPPER",
        help="Six numbers each, "
        "e.g. --box '0.2,0.1,0.5,0.1,0.4,0.9' '0.4,0.3,0.7,0.3,0.6,1.1': "
        "certify the force over this box of poses only; default: the "
        "certified envelope of the motion.",
    ),
    rel_gap: float = typer.Option(0.05, "--rel-gap", help="Stop refining when proven / found <= 1 + this."),
    max_leaves: int = typer.Option(512, "--max-leaves", help="Sub-boxes at most, per force certificate."),
    mass_leaves: int = typer.Option(
        60, "--mass-leaves", help="Sub-boxes at most for M's eigenvalue bounds, per region (envelope only)."
    ),
    as_json: bool = typer.Option(
        False, "--json", help="Print the certificates as JSON (a number that is not finite, or not computed, is null)."
    ),
    sets: list[str] | None = typer.Option(None, "--set", metavar="KEY.PATH=VALUE", help=SET_HELP),
) -> None:
    """Prove that the motion stays in a region and the force under the limit (exit 0), or say which link fails (exit 3).

    Without --box: the certified envelope (Theorem 1's sublevel set, docs/certify.md). With --box: the
    force over that box of poses, whatever the motion does."""
    from .certify.box import certify_box, scenario_box
    from .certify.envelope import certify_scenario
    from .errors import ValidationError
    from .overrides import load_with_overrides

    try:
        if not 0 < rel_gap <= 10:
            raise ValidationError("--rel-gap", rel_gap, "a number in (0, 10]")
        for key, value in (("--max-leaves", max_leaves), ("--mass-leaves", mass_leaves)):
            if not 1 <= value <= 1_000_000:
                raise ValidationError(key, value, "a whole number from 1 to 1000000")
        sc = load_with_overrides(scenario, sets or ())
        from .control.registry import family

        certifiable = family("certifiable")
        bounded = [c.name for c in sc.controllers if c.type in certifiable]
        names = list(controller or bounded)
        if not names:
            raise ValidationError(
                "controller",
                [c.name for c in sc.controllers],
                f"at least one controller of a certifiable type of the bounded family ({', '.join(certifiable)}) to certify",
                sc.source,
            )
        if box is None:
            envelopes = [
                certify_scenario(sc, name, rel_gap=rel_gap, max_leaves=max_leaves, mass_leaves=mass_leaves) for name in names
            ]
        else:
            lower, upper = scenario_box(sc, _pose_list(box[0], "--box LOWER"), _pose_list(box[1], "--box UPPER"))
            verdicts, mass = certify_box(sc, names, lower, upper, rel_gap=rel_gap, max_leaves=max_leaves)
    except StewartError as err:
        _fail(err)
    out = out_console()
    if as_json:
        import json

        from .io.output import json_ready

        if box is None:
            doc = {"scenario": sc.name, "envelopes": [e.to_dict() for e in envelopes]}
        else:
            doc = {
                "scenario": sc.name,
                "box": {"lower": lower, "upper": upper},
                "claim": "the force the law commands at every pose of the box; not a claim about the motion",
                "controllers": [
                    {"controller": v.controller, "certified": v.certified, "verdict": v.verdict(),
                     "upper": v.certificate.upper, "upper39": v.certificate.upper39, "found": v.certificate.lower}
                    for v in verdicts
                ],
                "m_bar": mass.m_bar, "m_low": mass.m_low if mass.m_low > 0 else None,
            }
        typer.echo(json.dumps(json_ready(doc), indent=2, allow_nan=False))
        if not all(e.certified for e in (envelopes if box is None else verdicts)):
            raise typer.Exit(code=3)
        return
    if box is None:
        _print_envelopes(out, sc, envelopes)
        if not all(e.certified for e in envelopes):
            raise typer.Exit(code=3)
        return
    import numpy as np

    # escaped: rich would read "[inf, inf, ...]" or "[nan, ...]" as a style tag and drop it
    fmt = lambda v: escape("[" + ", ".join(f"{x:.4g}" for x in v) + "]")  # noqa: E731
    out.print(f"[bold]{escape(sc.name)}[/]: box {fmt(lower)} .. {fmt(upper)} \\[m, rad]; limit {sc.force_limit:.6g} N")
    out.print("  proven over every pose of the box (outward-rounded ball arithmetic); 'found' is a pose's value")
    for v in verdicts:
        c = v.certificate
        out.print(f"[bold]{escape(v.controller)}[/]: row-wise |tau_i| <= {fmt(c.upper)} N, (39) <= {c.upper39:.6g} N")
        out.print(
            f"  found {float(np.max(c.lower)):.6g} N at q = {fmt(c.witness)}; gap {c.gap:.4f}, "
            f"{c.leaves} leaves, {c.seconds:.2f} s"
        )
        colour = "green" if v.certified else "red"
        out.print(f"  [{colour}]{escape(v.verdict())}[/]")
    low = f"m_low >= {mass.m_low:.6g}" if mass.m_low > 0 else "m_low not proven > 0"
    high = f"m_bar <= {mass.m_bar:.6g}" if np.isfinite(mass.m_bar) else "m_bar not proven finite"
    out.print(
        f"eig(M) over the box: {high} (found {mass.m_bar_sampled:.6g}), {low} (found {mass.m_low_sampled:.6g})"
    )
    out.print("This certifies the box, not the motion: without --box, `certify` proves the region the motion stays in.")
    if not all(v.certified for v in verdicts):
        raise typer.Exit(code=3)


def _print_envelopes(out, sc, envelopes) -> None:
    """The certified envelope of each controller: its links, constants and verdict."""
    import numpy as np

    # escaped: rich would read "[inf, inf, ...]" or "[nan, ...]" as a style tag and drop it
    fmt = lambda v: escape("[" + ", ".join(f"{x:.4g}" for x in v) + "]")  # noqa: E731
    out.print(f"[bold]{escape(sc.name)}[/]: q_d = {fmt(sc.qd)}, q0 = {fmt(sc.q0)} \\[m, rad]; limit {sc.force_limit:.6g} N")
    for e in envelopes:
        if e.iterations == 0:  # refused by the assumptions link: no region, nothing proven
            out.print(f"[bold]{escape(e.controller)}[/]: nothing proven (the scenario breaks the chain's assumptions)")
        else:
            # a constant is printed as proven only when it was (a failed proof is inf, one not tried NaN)
            mass = (
                f"proven m_bar <= {e.m_bar:.6g}, m_low >= {e.m_low:.6g}"
                if np.isfinite(e.m_bar) and e.m_low > 0
                else "m_bar, m_low not proven (M's enclosure over R is not finite or not positive definite)"
            )
            xi = (
                "xi_chi not computed"
                if np.isnan(e.xi_chi)
                else (f"proven xi_chi <= {e.xi_chi:.6g}" if np.isfinite(e.xi_chi) else "xi_chi not proven finite")
            )
            out.print(
                f"[bold]{escape(e.controller)}[/]: region R = q_d +- {fmt(e.region[1] - e.qd)} after {e.iterations} "
                f"iteration(s), {e.seconds:.1f} s; {mass}, {xi}"
            )
        for link in e.links:
            mark = "[green]holds[/]" if link.holds else "[red]fails[/]"
            out.print(f"  {escape(link.name)}: {mark}: {escape(link.text)}")
        if e.theorem1:
            out.print(
                "  Theorem 1 over R (reported, not used by the chain): "
                + "; ".join(f"{escape(c['name'])} {escape(c['status'])}" for c in e.theorem1)
            )
        colour = "green" if e.certified else "red"
        out.print(f"  [{colour}]{escape(e.verdict)}[/]")


@app.command()
def design(
    scenario: Path = typer.Argument(..., help="Scenario TOML file or shipped name (stewart list).", parser=scenario_argument),
    controller: str = typer.Option(..., "--controller", help="The controller to tune (type tcac or ac)."),
    out: Path = typer.Option(..., "--out", help="Output folder: new, empty, or an earlier stewart output (written atomically)."),
    trials: int = typer.Option(200, "--trials", help="Finished trials wanted in all (a resumed study's count)."),
    draws: int = typer.Option(2, "--draws", help="Seeded payload draws besides the nominal plant."),
    seed: int = typer.Option(0, "--seed", help="Seed of the payload draws and the samplers."),
    storage: str | None = typer.Option(
        None, "--storage", help="Optuna RDB URL (default: sqlite:///OUT.optuna.db, beside --out); rerun with it to resume."
    ),
    study_name: str | None = typer.Option(None, "--study-name", help="Default: SCENARIO-CONTROLLER."),
    workers: int | None = typer.Option(None, "--workers", help="Worker processes (default: CPUs; 1: in this process)."),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    dask: str | None = typer.Option(None, "--dask", help="Older name of --scheduler, kept as an alias."),
    tls_ca_file: Path | None = typer.Option(None, "--tls-ca-file", help="tls://: PEM file of the CA that signed "
                                            "the scheduler's certificate."),
    tls_cert: Path | None = typer.Option(None, "--tls-cert", help="tls://: PEM file of this client's certificate."),
    tls_key: Path | None = typer.Option(None, "--tls-key", help="tls://: PEM file of this client's private key."),
    connect_timeout: float = typer.Option(5.0, "--connect-timeout", help="Seconds a tcp:// or tls:// scheduler has to answer."),
    box: tuple[str, str] | None = typer.Option(
        None,
        "--box",
        help="LOWER UPPER, six numbers each [m, rad]: the region the envelope is proven over (default: its own choice).",
    ),
    force: bool = typer.Option(
        False,
        "--force",
        help="Replace a non-empty --out folder that is not a stewart output (never a file, nor a folder holding an input).",
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar."),
    sets: list[str] | None = typer.Option(None, "--set", metavar="KEY.PATH=VALUE", help=SET_HELP),
) -> None:
    """Tune a controller's gains under the certified envelope (Optuna): designed TOML, trials.csv, pareto.png."""
    from .design import DesignOptions
    from .design import design as run_design
    from .design.cli import progress_bar

    console = wide_console()
    try:
        region = None if box is None else (_pose_list(box[0], "--box LOWER"), _pose_list(box[1], "--box UPPER"))
        opts = DesignOptions(
            controller=controller,
            trials=trials,
            draws=draws,
            seed=seed,
            storage=storage,
            study_name=study_name,
            workers=workers,
            scheduler=scheduler,
            dask=dask,
            tls=(tls_ca_file, tls_cert, tls_key),
            connect_timeout=connect_timeout,
            box=region,
            force=force,
            sets=tuple(sets or ()),
        )
        with progress_bar(console, progress) as bar:
            res = run_design(scenario, out, opts, progress=bar)
    except StewartError as err:
        _fail(err)
    console.print(
        f"{res.study_name}: {res.trials} trials ({res.new_trials} new) in {res.seconds:.1f} s; study in {res.storage}",
        markup=False,
    )
    console.print(res.verdict, markup=False)
    console.print(f"wrote {out}/" + ", ".join(res.files), markup=False)
    if res.exit_code:
        raise typer.Exit(code=res.exit_code)


@app.command()
def reproduce(
    out: Path = typer.Option(
        Path("results"), "--out", help="Output folder: new, empty, or an earlier stewart output (written atomically)."
    ),
    force: bool = typer.Option(
        False,
        "--force",
        help="Replace a non-empty --out folder that is not a stewart output (never a file, nor one holding an input).",
    ),
    scenarios: Path | None = typer.Option(
        None,
        help="Folder with paper.toml, paper-literal.toml and "
        "(optional) certified.toml, demo.toml and "
        "demo-literal.toml (default: the shipped ones, "
        "stewart list).",
    ),
    mujoco: bool = typer.Option(True, "--mujoco/--no-mujoco", help="Also run `paper` and `certified` on the MuJoCo plant."),
    workers: int | None = typer.Option(None, "--workers", help="Worker processes (default: CPUs; 1: in this process)."),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="processes[:N] (default) or serial: the runs write their tables on this machine."
    ),
) -> None:
    """Reproduce the paper: all runs, Figs. 2-6 analogues, report.md and report.html with verdicts."""
    from .executor import LOCAL_KINDS, parse_scheduler

    try:  # before the heavy imports below, so that a mistyped option answers at once
        pool = parse_scheduler(scheduler, workers, allowed=LOCAL_KINDS)
    except StewartError as err:
        _fail(err)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from .reproduce import reproduce as run_reproduction
    from .reproduce.runs import SCENARIO_DIR, reproduction_inputs

    console = wide_console()
    try:
        from .io import check_output_target

        folder = scenarios or SCENARIO_DIR
        check_output_target(out, force, reproduction_inputs(folder))  # at once, not after compiling
        with Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=console
        ) as bar:
            task = bar.add_task("compiling kernels (first run only) and running", total=None)

            def progress(desc, advance, total=None):
                if total is not None:
                    bar.update(task, total=total)
                bar.update(task, advance=advance, description=desc)

            numbers = run_reproduction(out, folder, ("mujoco",) if mujoco else (), progress, force=force, workers=pool.workers)
    except StewartError as err:
        _fail(err)
    from rich.table import Table

    t = Table(title="Verdicts (details in report.md)")
    columns = ("paper-literal", "paper", "certified")
    for col in ("claim", *columns):
        t.add_column(col)
    for c, text in numbers["claims"].items():
        t.add_row(
            f"{c} {text}",
            *(numbers["evidence"].get(b, {}).get("verdicts", {}).get(c, {}).get("verdict", "absent") for b in columns),
        )
    console.print(t)
    console.print(f"wrote {out}/report.md, {out}/report.html, figures and runs/")


@app.command()
def workspace(
    platform: str = typer.Argument(..., help="Preset name (mathworks, liu-6-3) or a platform TOML file."),
    out: Path = typer.Option(..., "--out", help="Figure file to write (.png or .svg; a new file)."),
    z: list[float] | None = typer.Option(None, "--z", help="Slice height Z from home [m] (repeatable; default 0)."),
    tilt: list[str] | None = typer.Option(
        None, "--tilt", help="Slice orientation 'beta,gamma,delta' [rad] (repeatable, paired with --z in order; default 0,0,0)."
    ),
    span: float = typer.Option(2.0, "--span", help="Half-width of the X-Y square [m]."),
    n: int = typer.Option(121, "--n", help="Grid points per axis."),
    payload: float = typer.Option(0.0, "--payload", help="Mass added to the top plate [kg]."),
    stroke: tuple[float, float] | None = typer.Option(
        None, "--stroke", help="L_MIN L_MAX [m]: leg end-stops (default: the platform's, if any)."
    ),
    scenario: Path | None = typer.Option(
        None, "--scenario", help="With --controller: a scenario whose bounded-family controller's force is certified per cell."
    ),
    controller: str | None = typer.Option(
        None, "--controller", help="The controller (tcac, ac or tpd) of --scenario whose force bound is proven over each cell."
    ),
    cells: int = typer.Option(16, "--cells", help="Cells per axis of the certified map."),
    force: bool = typer.Option(False, "--force", help="Let --out replace an existing regular file."),
) -> None:
    """Workspace and singularity maps in X-Y slices: cond_2(J), the holding force, the reachable set, and
    (with --scenario and --controller) a proven bound of the law's force over each cell."""
    from dataclasses import replace

    from .analysis.workspace import workspace_figure, workspace_slice
    from .errors import ValidationError
    from .io import check_new_file, write_new_file

    try:
        plat = _platform(platform)
        if stroke is not None:
            plat = replace(plat, stroke=tuple(stroke))
        if out.suffix.lower() not in (".png", ".svg"):
            raise ValidationError("--out", str(out), "a .png or .svg file name")
        check_new_file(out, force, "--out")
        heights, tilts = list(z or [0.0]), [_pose_list(t, "--tilt", 3) for t in (tilt or ["0,0,0"])]
        count = max(len(heights), len(tilts))
        heights += [heights[-1]] * (count - len(heights))
        tilts += [tilts[-1]] * (count - len(tilts))
        gains = _certified_gains(scenario, controller, plat)
        slices = [
            workspace_slice(plat, z=h, tilt=t, x_range=(-span, span), y_range=(-span, span), n=n, payload=payload)
            for h, t in zip(heights, tilts)
        ]
        maps = None
        if gains is not None:
            from .analysis.workspace import certified_force_map

            maps = [
                certified_force_map(
                    plat, gains, controller, z=h, tilt=t, x_range=(-span, span), y_range=(-span, span), cells=cells
                )
                for h, t in zip(heights, tilts)
            ]
        import io as _io

        buf = _io.BytesIO()
        workspace_figure(slices, buf, title=plat.name, fmt=out.suffix.lower()[1:], certified=maps)
        write_new_file(out, buf.getvalue(), force, "--out")
    except StewartError as err:
        _fail(err)
    import numpy as np

    con = out_console()
    for sl in slices:
        con.print(
            f"Z = {sl.z:g} m, tilt {sl.tilt.tolist()} rad: reachable {sl.reachable_fraction:.1%}, "
            f"cond_2(J) up to {np.nanmax(np.where(np.isfinite(sl.cond), sl.cond, np.nan)):.3g}, "
            f"holding force up to {np.nanmax(np.where(np.isfinite(sl.holding), sl.holding, np.nan)):.4g} N"
            + (", crosses the singular locus" if np.any(sl.det_sign > 0) and np.any(sl.det_sign < 0) else "")
        )
    for m in maps or ():
        con.print(
            f"{escape(m.controller)}: the commanded force proven under {m.force_limit:.4g} N at every pose of "
            f"{m.certified_fraction:.1%} of the cells, whatever q' and the estimates (outward-rounded interval bounds "
            "over each whole cell; a property of the law at each pose, so of the sampled loop's commands too, not a "
            "claim about where a motion goes or what a lagging actuator delivers)"
        )
    con.print(f"wrote {escape(str(out))}")


def _certified_gains(scenario: Path | None, controller: str | None, plat):
    """The bound gains of --scenario's --controller (both or neither), or None; refused when the
    map could not bound that law's force over ``plat``'s slices."""
    from .errors import ValidationError

    if (scenario is None) != (controller is None):
        raise ValidationError("--controller", controller, "both --scenario and --controller, or neither")
    if scenario is None:
        return None
    import numpy as np

    from .certify.box import box_gains
    from .simulation import load_scenario

    sc = load_scenario(scenario)
    gains = box_gains(sc, controller)
    # the law computes J^-T with its model: a map over another platform's poses would bound another law
    if not (np.array_equal(sc.model.base_points, plat.base_points) and np.array_equal(sc.model.top_points, plat.top_points)):
        raise ValidationError(
            "--scenario", str(scenario), f"a scenario whose controllers' model has the geometry of the mapped platform "
            f"{plat.name!r} (its model is {sc.model.name!r})", sc.source,
        )
    return gains


from .platform_cli import platform_app  # noqa: E402

app.add_typer(platform_app, name="platform")
from .campaign.cli import sweep  # noqa: E402

app.command()(sweep)

from .viz.cli import animate  # noqa: E402

app.command()(animate)


def _check_environment() -> None:
    """Refuse, before any work and in one line, what the environment holds that a library would turn
    into a traceback later; and draw figures with Agg, whatever MPLBACKEND says.

    - the current folder deleted (numba's import and every relative path need it);
    - NUMBA_NUM_THREADS that is not a whole number >= 1 (numba raises at import for 0 or less and
      ignores text with a warning; stewart refuses both alike).

    The command line writes its figures to files only, so a display backend in MPLBACKEND (or a
    misspelt one, which matplotlib refuses at import) has nothing to do with it.
    """
    import os

    from .errors import ValidationError

    try:
        os.getcwd()
    except OSError as err:
        _fail(ValidationError("current folder", "<deleted>", f"it cannot be read ({err.strerror}); run stewart from "
                              "a folder that exists", "environment"))
    threads = os.environ.get("NUMBA_NUM_THREADS")
    if threads is not None:
        try:
            ok = int(threads) >= 1
        except ValueError:
            ok = False
        if not ok:
            _fail(ValidationError("NUMBA_NUM_THREADS", threads, "numba's thread count: a whole number >= 1 is "
                                  "needed, or leave it unset", "environment"))
    os.environ["MPLBACKEND"] = "Agg"


def _write_failed(err: OSError) -> bool:
    """Whether ``err`` is a write that failed on a full disk or a dead device (ENOSPC, EIO) and that no
    writer of stewart's turned into an error naming its file: stdout on /dev/full, above all. If
    so, stdout is pointed at /dev/null, so that Python's own flush at exit fails no second time."""
    import errno
    import os
    import sys

    if err.errno not in (errno.ENOSPC, errno.EIO) or err.filename is not None:
        return False
    if sys.stdout is not None:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return True


def main() -> None:
    """Entry point. SIGTERM unwinds like Ctrl-C (temporary outputs are removed) and exits 143."""
    import sys

    from ._proc import EXIT_SIGTERM, Terminated, terminate_as_interrupt, termination_seen

    terminate_as_interrupt()
    try:
        _check_environment()
    except typer.Exit as stop:  # refused: the one error line is printed
        sys.exit(stop.exit_code)
    try:
        app()
    except Terminated:
        sys.exit(EXIT_SIGTERM)
    except OSError as err:
        if not _write_failed(err):
            raise
        error_console.print(f"error: stdout or an output file: a write failed ({err.strerror or err}); what it "
                            "held is lost", markup=False, highlight=False)
        sys.exit(2)
    except BaseException:
        # SIGTERM landed inside a library that turned it into an error of its own (numba's cache
        # writer raises RuntimeError when interrupted mid-compile): still a terminated command
        if termination_seen():
            sys.exit(EXIT_SIGTERM)
        raise


if __name__ == "__main__":
    main()
