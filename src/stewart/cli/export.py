"""``stewart export``: a scenario's controller as a C99 library (:func:`stewart.deploy.export_controller`)."""

from __future__ import annotations

from pathlib import Path

import typer

from .._internal.console import fail, out_console
from ..errors import StewartError
from .common import FORCE_FOLDER_HELP, OUT_FOLDER_HELP, scenario_arg, sets_option

__all__ = ["export"]


def export(
    scenario: Path = scenario_arg(),
    controller: str = typer.Option(..., "--controller", metavar="NAME", help="The scenario's controller to export."),
    out: Path = typer.Option(..., "--out", help=OUT_FOLDER_HELP),
    force: bool = typer.Option(False, "--force", help=FORCE_FOLDER_HELP),
    certificate: Path | None = typer.Option(None, "--certificate", help="A certificate of this scenario (stewart "
                                            "certify --save) whose invariants the library carries as a runtime monitor."),
    monitor_action: str = typer.Option("report", "--monitor-action", metavar="report|hold",
                                       help="When a step leaves the certified set: report it, or also hold the reference."),
    sampled_reference: bool = typer.Option(False, "--sampled-reference", help="Carry the reference as sampled for the "
                                           "run (one row per control period, with its feedforward precomputed) even "
                                           "where it could be evaluated on board: a faster step, a larger library."),
    sets: list[str] | None = sets_option(),
) -> None:
    """Write the controller as a self-contained C99 library: the law the simulator runs, its platform, gains and
    reference, a struct API (init, step, reset, status), a replay program and a Makefile."""
    from ..certify.record import read_certificate
    from ..deploy import export_controller, monitor_from_certificate
    from ..errors import ValidationError
    from ..io import atomic_output_dir
    from ..report.overrides import load_with_overrides

    try:
        if monitor_action not in ("report", "hold"):
            raise ValidationError("--monitor-action", monitor_action, "report or hold")
        sc = load_with_overrides(scenario, tuple(sets or ()))
        monitor = None
        if certificate is not None:
            monitor = monitor_from_certificate(read_certificate(certificate), sc, controller, scenario, tuple(sets or ()))
        inputs = (scenario, *sc.input_files, *([certificate] if certificate is not None else []))
        with atomic_output_dir(out, force, inputs, kind="export") as tmp:
            result = export_controller(sc, controller, tmp, monitor, monitor_action,
                                       sampled_reference=sampled_reference)
    except StewartError as err:
        fail(err)
    rows = result.reference
    if certificate is not None:
        rows += f", the certificate's invariants as a monitor ({monitor_action})"
    out_console().print(f"wrote {out}: {controller} ({result.kind.lower()} law, {rows}); build it with `make -C {out}`",
                        markup=False, highlight=False)
