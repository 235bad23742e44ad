"""Does the quick subset of the tests exercise every module of src/stewart?

``make quick-coverage`` runs this: the quick subset (the marker expression ``make test-quick``
uses, passed with ``-m``) on two workers under coverage (pytest-cov), then a list of the modules in
which no statement inside a Python function ran. Importing a module runs its top level, so a module
that was only imported counts as not exercised; a module with no Python functions (constants, or
numba kernels only, whose bodies coverage cannot see) counts once it is imported. Exit status 1 if a
module is left out, else 0; the tests' own exit status is passed on when they fail.

Usage: .venv/bin/python tests/check_quick_coverage.py -m "not slow and not subprocess and not e2e"
"""

from __future__ import annotations

import argparse
import ast
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "stewart"
COMPILED = {"njit", "jit", "vectorize", "guvectorize", "cfunc", "generated_jit"}  # numba decorators
#: Modules that only ever run as a program of their own, which the quick subset does not start.
PROGRAMS = {"src/stewart/__main__.py": "python -m stewart (the subprocess tests run it)",
            "src/stewart/cli/__main__.py": "python -m stewart.cli (the same command)"}


def _is_compiled(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    for dec in fn.decorator_list:
        target = dec.func if isinstance(dec, ast.Call) else dec
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in COMPILED:
            return True
    return False


def body_lines(source: str) -> set[int]:
    """Line numbers of the statements inside the module's Python (not numba-compiled) functions."""
    lines: set[int] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _is_compiled(node):
            for stmt in node.body:
                lines.update(n.lineno for n in ast.walk(stmt) if isinstance(n, ast.stmt))
    return lines


def has_statements(source: str) -> bool:
    """Whether the module has a statement besides its docstring (one that only documents a package has
    nothing to run, and coverage.py lists no line of it)."""
    body = ast.parse(source).body
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant):
        body = body[1:]
    return bool(body)


def unexercised(report: dict) -> list[str]:
    """The modules under src/stewart that the coverage ``report`` (coverage.py's JSON) shows unexercised."""
    executed = {Path(name).resolve(): set(data["executed_lines"]) for name, data in report["files"].items()}
    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        ran = executed.get(path.resolve(), set())
        source = path.read_text(encoding="utf-8")
        inside = body_lines(source)
        name = path.relative_to(ROOT).as_posix()
        if name not in PROGRAMS and has_statements(source) and (not ran or (inside and not ran & inside)):
            missing.append(name)
    return missing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-m", dest="markers", required=True, help="the quick subset's marker expression")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "coverage.json"
        cmd = [sys.executable, "-m", "pytest", "-q", "-n", "2", "--dist", "loadfile", "-m", args.markers,
               "-p", "no:cacheprovider", "--cov=stewart", f"--cov-report=json:{out}", "--cov-report="]
        tests = subprocess.run(cmd, cwd=ROOT, check=False).returncode  # its failures are reported below
        if not out.exists():
            print("no coverage report was written", file=sys.stderr)
            return tests or 1
        missing = unexercised(json.loads(out.read_text()))
    if missing:
        print(f"{len(missing)} module(s) not exercised by the quick subset ({args.markers}):")
        print("\n".join(f"  {m}" for m in missing))
    else:
        print(f"every module under src/stewart is exercised by the quick subset ({args.markers})")
    return tests or (1 if missing else 0)


if __name__ == "__main__":
    sys.exit(main())
