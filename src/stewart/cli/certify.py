"""``stewart certify``: prove that the motion stays in a region and the force under the limit (the
certified envelope, :func:`stewart.certify.envelope.certify_scenario`), or the force over a given
box of poses (``--box``, :func:`stewart.certify.box.certify_box`); exit 3 when a link fails."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape

from .._internal.console import fail, out_console
from ..errors import StewartError
from .common import pose_list, scenario_arg, sets_option

__all__ = ["certify"]


def _numbers(values) -> str:
    """``values`` as ``[a, b, ...]`` to 4 significant digits, escaped: rich would read "[inf, inf, ...]"
    or "[nan, ...]" as a style tag and drop it."""
    return escape("[" + ", ".join(f"{x:.4g}" for x in values) + "]")


def certify(
    scenario: Path = scenario_arg(),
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
    windows: int = typer.Option(
        64, "--windows", help="Along a reference: the most windows of time the path is cut into (more: tighter "
        "constants over a long or fast path, at a cost in proportion)."
    ),
    workers: int = typer.Option(
        1, "--workers", help="Along a reference: processes that prove the windows' constants (the same certificate "
        "for any number; 1: in this process)."
    ),
    as_json: bool = typer.Option(
        False, "--json", help="Print the certificates as JSON (a number that is not finite, or not computed, is null)."
    ),
    save: Path | None = typer.Option(
        None,
        "--save",
        metavar="FILE",
        help="Also write the certificate document (JSON, schema stewart.certificate/1, docs/schemas.md) to FILE: "
        "a new file; see --force.",
    ),
    force: bool = typer.Option(False, "--force", help="Let --save replace an existing regular file (never an input)."),
    sets: list[str] | None = sets_option(),
) -> None:
    """Prove that the motion stays in a region and the force under the limit (exit 0), or say which link fails (exit 3).

    Without --box: the certified envelope (Theorem 1's sublevel set, docs/certify.md). With --box: the
    force over that box of poses, whatever the motion does."""
    from ..certify.box import certify_box, scenario_box
    from ..certify.envelope import certify_scenario
    from ..errors import ValidationError
    from ..report.overrides import load_with_overrides

    try:
        if not 0 < rel_gap <= 10:
            raise ValidationError("--rel-gap", rel_gap, "a number in (0, 10]")
        for key, value in (("--max-leaves", max_leaves), ("--mass-leaves", mass_leaves), ("--windows", windows)):
            if not 1 <= value <= 1_000_000:
                raise ValidationError(key, value, "a whole number from 1 to 1000000")
        from .._internal.executor import MAX_WORKERS

        if not 1 <= workers <= MAX_WORKERS:
            raise ValidationError("--workers", workers, f"a whole number from 1 to {MAX_WORKERS}")
        sc = load_with_overrides(scenario, sets or ())
        if save is not None:  # refused before any proof: a bad target costs nothing and writes nothing
            from ..io.safe import check_new_file

            check_new_file(save, force, option="--save", inputs=sc.input_files)
        from ..control.registry import family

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
                certify_scenario(sc, name, rel_gap=rel_gap, max_leaves=max_leaves, mass_leaves=mass_leaves,
                                 max_windows=windows, workers=workers) for name in names
            ]
        else:
            lower, upper = scenario_box(sc, pose_list(box[0], "--box LOWER"), pose_list(box[1], "--box UPPER"))
            verdicts, mass = certify_box(sc, names, lower, upper, rel_gap=rel_gap, max_leaves=max_leaves)
        if save is not None:
            found = envelopes if box is None else (lower, upper, verdicts, mass)
            _save(save, force, scenario, sets or (), sc, found, rel_gap=rel_gap, max_leaves=max_leaves,
                  mass_leaves=mass_leaves)
    except StewartError as err:
        fail(err)
    out = out_console()
    if as_json:
        import json

        from ..io.output import json_ready

        doc = (
            {"scenario": sc.name, "envelopes": [e.to_dict() for e in envelopes]}
            if box is None
            else _box_document(sc, lower, upper, verdicts, mass)
        )
        typer.echo(json.dumps(json_ready(doc), indent=2, allow_nan=False))
    elif box is None:
        _print_envelopes(out, sc, envelopes)
    else:
        _print_box(out, sc, lower, upper, verdicts, mass)
    if save is not None and not as_json:
        out.print(f"wrote {escape(str(save))}")
    if not all(e.certified for e in (envelopes if box is None else verdicts)):
        raise typer.Exit(code=3)


def _save(path, force, scenario_file, sets, sc, found, *, rel_gap, max_leaves, mass_leaves) -> None:
    """Write the certificate document (:mod:`stewart.certify.record`) of this run to ``path``: ``found``
    is the list of envelopes, or ``(lower, upper, verdicts, mass)`` of ``--box``."""
    import inspect

    from ..certify.box import certify_box
    from ..certify.record import box_certificate, certificate_record, envelope_certificate, write_certificate

    budget = {"rel_gap": rel_gap, "max_leaves": max_leaves}
    if isinstance(found, list):
        certs = [envelope_certificate(e, sc, mass_leaves=mass_leaves, **budget) for e in found]
    else:
        lower, upper, verdicts, mass = found
        # --mass-leaves is the envelope's: --box proves M with certify_box's own budget
        mass_budget = inspect.signature(certify_box).parameters["mass_leaves"].default
        certs = [box_certificate(v, sc, lower, upper, mass, mass_leaves=mass_budget, **budget) for v in verdicts]
    record = certificate_record(sc, certs, file=scenario_file, overrides=sets)
    write_certificate(path, record, force=force, inputs=sc.input_files, option="--save")


def _box_document(sc, lower, upper, verdicts, mass) -> dict:
    """The ``--box --json`` document: each controller's force certificate over the box, and M's
    eigenvalue bounds there (``m_low`` null when not proven > 0)."""
    return {
        "scenario": sc.name,
        "box": {"lower": lower, "upper": upper},
        "claim": "the force the law commands at every pose of the box; not a claim about the motion",
        "controllers": [
            {
                "controller": v.controller,
                "certified": v.certified,
                "verdict": v.verdict(),
                "upper": v.certificate.upper,
                "upper_rowwise": v.certificate.upper_rowwise,
                "upper39": v.certificate.upper39,
                "found": v.certificate.lower,
            }
            for v in verdicts
        ],
        "m_bar": mass.m_bar,
        "m_low": mass.m_low if mass.m_low > 0 else None,
    }


def _print_box(out, sc, lower, upper, verdicts, mass) -> None:
    """The ``--box`` certificates as text: per controller the proven force bound, the row-wise and (39) bounds, the
    largest value found and the verdict; then M's eigenvalue bounds over the box."""
    import numpy as np

    out.print(f"[bold]{escape(sc.name)}[/]: box {_numbers(lower)} .. {_numbers(upper)} \\[m, rad]; limit {sc.force_limit:.6g} N")
    out.print("  proven over every pose of the box (outward-rounded ball arithmetic); 'found' is a pose's value")
    for v in verdicts:
        c = v.certificate
        out.print(f"[bold]{escape(v.controller)}[/]: |tau_i| <= {_numbers(c.upper)} N (row-wise bound "
                  f"{float(np.max(c.upper_rowwise)):.6g} N, (39) <= {c.upper39:.6g} N)")
        out.print(
            f"  found {float(np.max(c.lower)):.6g} N at q = {_numbers(c.witness)}; gap {c.gap:.4f}, "
            f"{c.leaves} leaves, {c.seconds:.2f} s"
        )
        colour = "green" if v.certified else "red"
        out.print(f"  [{colour}]{escape(v.verdict())}[/]")
    low = f"m_low >= {mass.m_low:.6g}" if mass.m_low > 0 else "m_low not proven > 0"
    high = f"m_bar <= {mass.m_bar:.6g}" if np.isfinite(mass.m_bar) else "m_bar not proven finite"
    out.print(f"eig(M) over the box: {high} (found {mass.m_bar_sampled:.6g}), {low} (found {mass.m_low_sampled:.6g})")
    out.print("This certifies the box, not the motion: without --box, `certify` proves the region the motion stays in.")


def _print_envelopes(out, sc, envelopes) -> None:
    """The certified envelope of each controller: its links, constants and verdict."""
    import numpy as np

    kind = escape(str(sc.reference_description.get("type")))
    target = f"q_d(t) the {kind} reference" if sc.tracking else f"q_d = {_numbers(sc.qd)}"
    out.print(f"[bold]{escape(sc.name)}[/]: {target}, q0 = {_numbers(sc.q0)} \\[m, rad]; limit {sc.force_limit:.6g} N")
    for e in envelopes:
        if e.iterations == 0:  # refused before any region: by the assumptions, or a start no tube holds
            why = ("the scenario breaks the chain's assumptions" if e.links and e.links[0].name == "assumptions"
                   else f"{e.links[0].name} fails at the start" if e.links else "no link")
            out.print(f"[bold]{escape(e.controller)}[/]: nothing proven ({escape(why)})")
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
            # along a reference R is the tube's boxes around the path: q_d(t) +- w over each window of time
            where = (
                f"R = q_d(t) +- {_numbers(e.path.windows[0].region[1] - e.path.windows[0].bounds.upper[0])} over "
                f"{len(e.path.windows)} window(s) of [0, {e.duration:g}] s"
                if e.path is not None
                else f"R = q_d +- {_numbers(e.region[1] - e.qd)}"
            )
            out.print(
                f"[bold]{escape(e.controller)}[/]: region {where} after {e.iterations} "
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
        if np.isfinite(e.largest_period):
            # the search's own resolution: the next period it tried did not close (inf: none it tried failed)
            step = (
                f"resolution {e.period_resolution:.2g} relative: {e.largest_period * (1 + e.period_resolution):.9g} s "
                "does not close"
                if np.isfinite(e.period_resolution)
                else "every larger period tried closes too"
            )
            out.print(
                f"  largest control period for which the chain closes: {e.largest_period:.6g} s "
                f"(with this tube's proven constants; {step})"
            )
        elif e.sampled is not None:
            from ..certify.sampled import PERIOD_STEP_DOWN, PERIOD_STEPS

            lowest = e.control_period * PERIOD_STEP_DOWN ** -PERIOD_STEPS[0]
            out.print(f"  largest control period for which the chain closes: none found (down to {lowest:.3g} s)")
        colour = "green" if e.certified else "red"
        out.print(f"  [{colour}]{escape(e.verdict)}[/]")
