"""Every Python code block of README.md and docs/*.md runs as printed, and every ``stewart COMMAND``
that a shell block shows is a command that exists.

The conventions, which the docs keep:

- The Python blocks of one page run in order, in one namespace, as a reader who pastes them into
  one session would run them: a later block may use the names an earlier block of the same page
  defined, never a name from another page.
- Each page runs in a new empty temporary folder as the current folder, so nothing is written into
  the checkout. A page that reads files its own shell lines tell the reader to make (a run folder,
  a reference table) gets them first from :data:`PAGE_FILES`, made the same way but short.
- A block that cannot run as it stands (it needs what only the reader has, an OpenGL renderer, or
  it is a module of the package with relative imports) is preceded by the line
  ``<!-- not run: REASON -->``. The test counts those (:data:`NOT_RUN`), so that adding one is a
  deliberate change, and requires a reason in each.
- A page whose blocks need an optional library (docs/data.md: pandas, xarray) is skipped where it is
  not installed (:data:`PAGE_NEEDS`).
- Shell blocks (``sh``, ``bash``, ``console``) are not run. Each line of them that starts a
  ``stewart`` command must name a subcommand (and a group's subcommand) that ``stewart --help``
  lists.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest
import typer.main
from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
NOT_RUN_MARK = re.compile(r"<!--\s*not run:\s*(?P<reason>.*?)\s*-->\s*$")
FENCE = re.compile(r"^```(?P<lang>[\w-]*)\n(?P<body>.*?)^```[ \t]*$", re.S | re.M)
SHELL = ("sh", "bash", "console", "shell")

#: How many Python blocks are marked not run, over all pages. A new marker changes this number.
NOT_RUN = 6


def _rel(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


def blocks(page: Path) -> list[tuple[int, str, str, str | None]]:
    """The fenced blocks of ``page``: (line of the fence, language, code, the not-run reason or None)."""
    text = page.read_text(encoding="utf-8")
    found = []
    for m in FENCE.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = NOT_RUN_MARK.search(before)
        found.append((line, m.group("lang"), m.group("body"), mark.group("reason") if mark else None))
    return found


def _stewart(*args: str) -> None:
    """One ``stewart`` command, in process, in the current folder; it must succeed."""
    from stewart.cli import app

    res = CliRunner().invoke(app, list(args))
    assert res.exit_code == 0, (args, res.output)


def _short_runs() -> None:
    """The run folders docs/data.md and docs/animate.md read, as `stewart run paper --out runs/...`
    makes them, 0.5 s long instead of 4 s (the impulse at 0.25 s)."""
    for out, fmt in (("runs/paper", "csv"), ("runs/p", "parquet"), ("runs/m", "mat")):
        _stewart("run", "paper", "--out", out, "--format", fmt, "--set", "task.duration=0.5", "--set", "disturbance.0.start=0.25")


def _track_table() -> None:
    """docs/trajectories.md's `track.parquet`: a table of the documented columns spanning 4 s."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = np.linspace(0.0, 4.0, 41)
    cols = {"t": t, **{a: 0.01 * np.sin(t + k) for k, a in enumerate(("X", "Y", "Z", "beta", "gamma", "delta"))}}
    pq.write_table(pa.table(cols), "track.parquet")


def _short_runs_and_campaign() -> None:
    """docs/data.md's folders: the run folders, and `runs/payload` as `stewart sweep payload` makes it,
    on two masses instead of seventeen and 0.2 s runs."""
    _short_runs()
    Path("payload.toml").write_text(
        'name = "payload"\nbase = "paper"\ncontrollers = ["TCAC", "AC"]\n'
        '[[axis]]\npath = "plant.actual.m_top"\nvalues = [1000.0, 1200.0]\n'
        '[[axis]]\npath = "task.duration"\nvalues = [0.2]\n'
        '[[axis]]\npath = "disturbance.0.start"\nvalues = [0.1]\n',
        encoding="utf-8",
    )
    _stewart("sweep", "payload.toml", "--out", "runs/payload", "--scheduler", "serial", "--no-progress")


#: The libraries a page's blocks import beyond stewart's own (the page says how to install them); a
#: page is skipped, naming them, where they are absent.
PAGE_NEEDS = {"docs/data.md": ("pandas", "xarray")}

#: Files a page reads that the reader makes first with a command or a file of their own.
PAGE_FILES = {
    "docs/data.md": _short_runs_and_campaign,
    "docs/animate.md": _short_runs,
    "docs/trajectories.md": _track_table,
}


@pytest.fixture
def registries():
    """Put back the controller and reference registries a page's blocks may extend (docs/control.md
    registers the type "smc"), so that no other test sees a type a doc block added."""
    from stewart.control import CONTROLLER_TYPES
    from stewart.trajectory.registry import REFERENCE_TYPES

    saved = [(reg, dict(reg)) for reg in (CONTROLLER_TYPES, REFERENCE_TYPES)]
    yield
    for reg, copy in saved:
        reg.clear()
        reg.update(copy)


def _python_pages() -> list[Path]:
    return [p for p in PAGES if any(lang == "python" and reason is None for _l, lang, _c, reason in blocks(p))]


@pytest.mark.parametrize("page", _python_pages(), ids=_rel)
def test_the_python_blocks_of_a_page_run(page, tmp_path, monkeypatch, registries):
    import matplotlib

    matplotlib.use("Agg")  # a block that draws must not need a display
    for module in PAGE_NEEDS.get(_rel(page), ()):
        pytest.importorskip(module, reason=f"{_rel(page)} needs {module} (stewart's extras)")
    monkeypatch.chdir(tmp_path)
    setup = PAGE_FILES.get(_rel(page))
    if setup is not None:
        setup()
    namespace: dict = {"__name__": "__doc_block__"}
    for line, lang, code, reason in blocks(page):
        if lang != "python" or reason is not None:
            continue
        try:
            exec(compile(code, f"{_rel(page)}:{line}", "exec"), namespace)  # noqa: S102 (the docs' own code)
        except Exception as err:  # noqa: BLE001 (any failure of a block is the finding)
            pytest.fail(f"{_rel(page)}, the block at line {line}: {type(err).__name__}: {err}")
    assert not any(tmp_path.glob("**/*.partial")), "a block left a partial output"


def test_the_blocks_not_run_are_counted_and_each_says_why():
    marked = [
        (_rel(p), line, reason) for p in PAGES for line, lang, _c, reason in blocks(p) if lang == "python" and reason is not None
    ]
    assert all(reason for _p, _l, reason in marked), marked
    assert len(marked) == NOT_RUN, f"{len(marked)} Python blocks are marked not run, NOT_RUN says {NOT_RUN}: {marked}"
    stray = [(_rel(p), line) for p in PAGES for line, lang, _c, reason in blocks(p) if reason is not None and lang != "python"]
    assert not stray, f"a not-run marker before a block that is not Python: {stray}"


def _commands() -> dict[str, set[str] | None]:
    """Each command of `stewart`, with its subcommands for a group (None for a plain command)."""
    from stewart.cli import app

    root = typer.main.get_command(app)
    return {name: (set(cmd.commands) if hasattr(cmd, "commands") else None) for name, cmd in root.commands.items()}


def _invocations(code: str) -> list[list[str]]:
    """The words after `stewart` (or `python -m stewart`) of each command line of a shell block."""
    found = []
    for raw in code.replace("\\\n", " ").splitlines():  # a line continued with a backslash is one command
        line = raw.strip().removeprefix("$ ")
        line = re.sub(r"^(\.venv/bin/)?python3? -m stewart(?=\s|$)", "stewart", line)
        if not re.match(r"^(\.venv/bin/)?stewart\b", line):
            continue
        words = shlex.split(line.split(" #", 1)[0], comments=False, posix=True)
        found.append([w for w in words[1:] if not w.startswith("-")] or ["--"])
    return found


def test_every_stewart_command_a_shell_block_names_exists():
    commands = _commands()
    named, unknown = 0, []
    for page in PAGES:
        for line, lang, code, _reason in blocks(page):
            if lang not in SHELL:
                continue
            for words in _invocations(code):
                if words == ["--"]:
                    continue  # `stewart --version`, `stewart --help`
                named += 1
                sub = commands.get(words[0], "missing")
                if sub == "missing" or (sub is not None and (len(words) < 2 or words[1] not in sub)):
                    unknown.append(f"{_rel(page)}:{line}: stewart {' '.join(words[:2])}")
    assert named > 20, f"only {named} stewart commands found in the shell blocks: the parser lost them"
    assert not unknown, unknown


def test_no_example_writes_a_user_output_into_results():
    """`results/` is `make reproduce`'s folder (`stewart reproduce --out results`): a run of the
    reader's put inside it makes the next `make reproduce` refuse to replace it. Only reproduce
    writes there in the examples."""
    into_results = re.compile(r"(--out|--summary)[ =]results(/|\b)|stewart animate results/")
    found = []
    for page in PAGES:
        for line, lang, code, _reason in blocks(page):
            for k, text in enumerate(code.splitlines()):
                if into_results.search(text) and not re.match(r"\s*(\$ )?stewart reproduce\b", text):
                    found.append(f"{_rel(page)}:{line + 1 + k}: {text.strip()}")
            if lang == "python" and re.search(r"[\"']results/", code):
                found.append(f"{_rel(page)}:{line}: a Python block reads results/")
    assert not found, found
