"""``stewart check``: before simulating, the path's singularities, the a-priori force bounds,
Theorem 1's conditions and the advice on what to change (:func:`stewart.report.checks.check_scenario`),
printed as text or as JSON."""

from __future__ import annotations

import re
from pathlib import Path

import typer
from rich.markup import escape

from .._internal.console import fail, out_console
from ..errors import StewartError
from .common import scenario_arg, sets_option

__all__ = ["check"]


def check(
    scenario: Path = scenario_arg(),
    samples: int = typer.Option(2000, help="Samples for the sampled maxima (m_bar, xi_chi, box bounds)."),
    seed: int = typer.Option(0, help="Seed of those samples."),
    as_json: bool = typer.Option(False, "--json", help="Print the whole report, advice list included, as JSON."),
    strict: bool = typer.Option(
        False,
        "--strict",
        help="Exit 3 when any check fails (a singular crossing, a force bound above the limit, a violated condition): a CI gate.",
    ),
    sets: list[str] | None = sets_option(),
) -> None:
    """Before simulating: the path's singularities, the a-priori force bounds, Theorem 1's conditions,
    and for whatever fails, which gain to change and to what."""
    from ..errors import ValidationError
    from ..report.checks import check_scenario, failed_checks, report_json
    from ..report.overrides import load_with_overrides

    try:
        if samples < 1 or samples > 10_000_000:
            raise ValidationError("--samples", samples, "a whole number from 1 to 10000000")
        if not 0 <= seed < 2**63:
            raise ValidationError("--seed", seed, "a whole number from 0 to 2**63 - 1")
        sc = load_with_overrides(scenario, sets or ())
        rep = check_scenario(sc, samples=samples, seed=seed)
    except StewartError as err:
        fail(err)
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
    ref = rep.get("reference_path")  # along a reference: the approach q0 -> q_d(0), then q_d(t)
    out.print(f"[bold]{escape(rep['scenario'])}[/]: straight path q0 -> " + ("q_d(0)" if ref else "q_d"))
    if p["crosses_singularity"]:
        for s, q in zip(p["crossings_s"], p["crossings_q"]):
            out.print(f"  [red]crosses a singularity[/] (det J = 0) at s = {s:.4f}, q = {_vector(q)}")
    else:
        out.print(f"  no singular crossing; worst cond_2(J) = {p['worst_cond']:.4g} at s = {p['worst_s']:.3f}")
    if ref:
        out.print(f"the reference q_d(t), {ref['samples']} samples over [0, duration]")
        for t, q in zip(ref["crossings_t"], ref["crossings_q"]):
            out.print(f"  [red]crosses a singularity[/] (det J = 0) at t = {t:.4g} s, q = {_vector(q)}")
        if not ref["crosses_singularity"]:
            out.print(f"  no singular crossing; worst cond_2(J) = {ref['worst_cond']:.4g} at t = {ref['worst_t']:.4g} s")
        scope = rep.get("theorem1_scope", {})
        for text in scope.get("not_covered", [])[:1]:  # Theorem 1 is not evaluated: say why, once
            out.print(f"  [yellow]{escape(text)}[/]", highlight=False)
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
        if b.get("feedforward"):
            out.print(f"  with the feedforward: {escape(_once(b['feedforward'], seen))}", highlight=False)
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
