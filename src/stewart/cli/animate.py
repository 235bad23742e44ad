"""``stewart animate``: a run folder as a 3-D animation in one self-contained HTML file (``--out``),
and/or one run as an MP4 rendered offscreen by MuJoCo (``--video``, :mod:`stewart.mujoco_plant.video`)."""

from __future__ import annotations

from pathlib import Path

import typer

from .._internal.console import fail, out_console
from ..errors import StewartError, ValidationError
from .common import FORCE_FILE_HELP

__all__ = ["animate"]


def animate(
    run_dir: Path = typer.Argument(..., help="A `stewart run` output folder."),
    out: Path | None = typer.Option(None, "--out", help="The HTML file to write (a new file; see --force)."),
    video: Path | None = typer.Option(
        None,
        "--video",
        help="Also or instead: an MP4 of one run, rendered offscreen by MuJoCo (EGL or OSMesa; needs stewart[video]).",
    ),
    controller: list[str] | None = typer.Option(None, "--controller", help="A run to show (repeat for two); default: every run."),
    layout: str = typer.Option("side", "--layout", help="side (one panel per run) or overlay (one panel)."),
    fps: float = typer.Option(25.0, "--fps", help="Frames per second of simulated time."),
    scenario: Path | None = typer.Option(
        None,
        "--scenario",
        help="The scenario file the run was made from, if summary.json's is gone or was given relative to another folder.",
    ),
    force: bool = typer.Option(False, "--force", help=FORCE_FILE_HELP),
) -> None:
    """Animate a run in 3-D: legs coloured by force, the reference pose as a ghost; one HTML file
    (--out), or an MP4 of one run (--video)."""
    console = out_console()
    try:
        if out is None and video is None:
            raise ValidationError("--out", None, "an .html file to write (or --video FILE.mp4)")
        _check_options(out, video, force, layout, fps)  # the cheap checks first, before reading the run
        from ..viz.run_folder import load_run_folder

        folder = load_run_folder(run_dir, tuple(controller or ()), scenario)
        for path, option in ((out, "--out"), (video, "--video")):
            _check_outside(path, folder.path, option)
        if video is not None:  # first: the slow part, and the one that may find no renderer
            if len(folder.runs) != 1:
                raise ValidationError(
                    "--controller", [r.controller for r in folder.runs], "exactly one run for --video (name it with --controller)"
                )
            from ..mujoco_plant.video import render_run

            res = render_run(folder.runs[0], folder.platform, video, fps=fps, force=force)
            console.print(
                f"wrote {video} ({res.frames} frames, {res.width}x{res.height}, MUJOCO_GL={res.backend})",
                markup=False,
                highlight=False,
            )
        if out is not None:
            size, frames = _write_html(folder, out, layout, fps, force)
            console.print(f"wrote {out} ({size / 1e6:.1f} MB, {frames} frames)", markup=False, highlight=False)
    except StewartError as err:
        fail(err)


def _write_html(folder, out: Path, layout: str, fps: float, force: bool) -> tuple[int, int]:
    """Build the animation of ``folder``'s runs and write it; return (bytes, frames)."""
    from ..viz.animate import animation_figure, animation_html, write_animation

    names = ", ".join(r.controller for r in folder.runs)
    title = f"{folder.scenario.name}: {names}; legs coloured by |tau| / force limit ({folder.force_limit:.6g} N)"
    fig = animation_figure(
        folder.platform,
        folder.runs,
        folder.force_limit,
        folder.stroke,
        fps=fps,
        duration=folder.duration,
        layout=layout,
        title=title,
    )
    size = write_animation(animation_html(fig, title=f"stewart animate: {folder.scenario.name}"), out, force)
    return size, len(fig.frames)


def _check_options(out: Path | None, video: Path | None, force: bool, layout: str, fps: float) -> None:
    """Refuse a bad option before any work: --out not an .html file or --video not an .mp4 file, or
    an existing file without --force, or anything that is not a regular file; a layout or frame
    rate outside the allowed."""
    import math

    from ..io import check_new_file
    from ..viz.poses import LAYOUTS

    for path, option, suffixes in ((out, "--out", (".html", ".htm")), (video, "--video", (".mp4",))):
        if path is None:
            continue
        if Path(path).suffix.lower() not in suffixes:
            raise ValidationError(option, str(path), f"a {suffixes[0]} file")
        check_new_file(Path(path), force, option=option)
    if out is not None and video is not None and Path(out).resolve() == Path(video).resolve():
        raise ValidationError("--video", str(video), "another path than --out")
    if layout not in LAYOUTS:
        raise ValidationError("--layout", layout, f"one of {', '.join(LAYOUTS)}")
    if not (math.isfinite(fps) and fps > 0):
        raise ValidationError("--fps", fps, "a number of frames per second of simulated time, > 0")


def _check_outside(out: Path | None, run_dir: Path, option: str = "--out") -> None:
    """Refuse an output inside the run folder: a file added to a stewart output makes `stewart run`
    refuse to replace that folder later."""
    if out is not None and Path(run_dir).resolve() in Path(out).resolve().parents:
        raise ValidationError(
            option,
            str(out),
            f"a path outside the run folder {run_dir} (a file added to a "
            "stewart output makes `stewart run` refuse to replace it)",
        )
