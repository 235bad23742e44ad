"""The import direction of docs/architecture.md, checked statically over src/stewart.

Each module belongs to one layer; a module may import from its own layer and the layers below, never
from a layer above. Every import counts, wherever it sits: at module level, under an ``if`` or a
``try``, and inside a function or a method. An import inside a function runs on first call (that is
how the CLI starts fast), but the function depends on what it imports all the same. The one exception
is an import under ``if TYPE_CHECKING:``, which never runs and only serves the annotations.

Relative imports are resolved against the importing module's package. ``from pkg import mod`` counts
as an import of the module ``pkg.mod`` (Python loads ``pkg`` for any import of its modules, so the
package is not a dependency of its own); ``from pkg import name`` counts as an import of ``pkg``. A
package's lazily imported public names (its ``_WHERE`` map) count as imports of the package.

The table below is the one the document draws (a test compares the two); a new module must be given
a layer here and on its layer's line of the diagram in docs/architecture.md before this test passes.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
DOC = ROOT / "docs" / "architecture.md"

#: Bottom to top. Keys are module or package names under ``stewart``; a package entry covers every
#: module under it, unless a longer entry names the module. The command
#: line is the one package ``cli``, a module per command (see :func:`test_each_command_is_a_module_of_the_cli_package`).
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("foundation", ("errors", "_internal", "io", "_jit")),
    ("platform", ("platform", "presets")),
    ("kinematics", ("kinematics",)),
    ("dynamics", ("dynamics", "fast", "mujoco_plant")),
    ("control", ("control", "trajectory")),
    ("simulation", ("simulation",)),
    ("analysis", ("analysis", "")),  # "": the package itself, whose lazy public names reach up to linearize
    ("certify", ("certify",)),
    ("report", ("report", "viz", "campaign", "design", "reproduce", "deploy", "cueing")),
    ("cli", ("cli", "__main__")),
]
RANK = {name: i for i, (name, _) in enumerate(LAYERS)}


def key_of(module: str) -> str | None:
    """The longest entry of :data:`LAYERS` that covers ``stewart.<...>``, or None."""
    parts = module.split(".")[1:]
    for n in range(len(parts), 0 if parts else -1, -1):  # "" names the package alone
        key = ".".join(parts[:n])
        if any(key in keys for _, keys in LAYERS):
            return key
    return None


def layer_of(module: str) -> str | None:
    """The layer of ``stewart.<...>`` by the longest matching entry of :data:`LAYERS`, or None."""
    key = key_of(module)
    return None if key is None else next(layer for layer, keys in LAYERS if key in keys)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(dotted: str) -> bool:
    """Whether ``stewart.<...>`` is a module or a package under :data:`SRC`."""
    path = SRC / Path(*dotted.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"
            or isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_statements(tree: ast.Module):
    """Every import statement of the module, at any depth (functions, methods, classes, if/try/with),
    except those under ``if TYPE_CHECKING:`` (its ``else`` branch runs, and counts)."""
    todo: list[ast.AST] = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, ast.If) and _is_type_checking(node.test):
            todo += node.orelse
        else:
            todo += ast.iter_child_nodes(node)


def _lazy_targets(tree: ast.Module, package: str) -> list[tuple[str, int]]:
    """The submodules a package's lazily imported names come from: the module strings of its
    module-level ``_WHERE`` map (``name -> submodule``, written with ``dict.fromkeys`` or as a dict)
    and of its ``_MODULES`` tuple (public submodules), each with its line."""
    found = []
    for node in tree.body:
        names = [t.id for t in getattr(node, "targets", [getattr(node, "target", None)]) if isinstance(t, ast.Name)]
        if not ({"_WHERE", "_MODULES"} & set(names)) or node.value is None:
            continue
        for sub in ast.walk(node.value):
            if "_MODULES" in names and isinstance(sub, ast.Constant):
                strings = [sub]
            elif isinstance(sub, ast.Call) and getattr(sub.func, "attr", None) == "fromkeys" and len(sub.args) == 2:
                strings = [sub.args[1]]
            elif isinstance(sub, ast.Dict):
                strings = [v for k, v in zip(sub.keys, sub.values) if k is not None]
            else:
                continue
            found += [(f"{package}.{s.value.lstrip('.')}", s.lineno) for s in strings
                      if isinstance(s, ast.Constant) and isinstance(s.value, str)]
    return found


def imports_of(path: Path) -> dict[str, int]:
    """The stewart modules that ``path`` imports (see the module docstring for what counts), each
    with the line of its first import."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    found: list[tuple[str, int]] = []
    for node in _import_statements(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
            continue
        if node.level:
            base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        for a in node.names:  # `from . import presets` imports the module stewart.presets
            found.append((f"{target}.{a.name}" if _is_module(f"{target}.{a.name}") else target, node.lineno))
    if path.name == "__init__.py":
        found += _lazy_targets(tree, name)
    lines: dict[str, int] = {}
    for module, line in sorted(found, key=lambda f: f[1]):
        if (module == "stewart" or module.startswith("stewart.")) and module != name:
            lines.setdefault(module, line)
    return lines


def where(path: Path, line: int) -> str:
    return f"{path.relative_to(SRC.parent)}:{line}"


MODULES = sorted(module_name(p) for p in (SRC / "stewart").rglob("*.py"))


def test_every_module_has_a_layer():
    missing = [f"{m} ({where(p, 1)})" for p in sorted((SRC / "stewart").rglob("*.py")) if layer_of(m := module_name(p)) is None]
    assert not missing, ("these modules have no layer: give each an entry in LAYERS (tests/test_architecture.py) and "
                         "write it on its layer's line of the diagram in docs/architecture.md:\n" + "\n".join(missing))


#: The command whose module cannot have its name: a submodule is an attribute of its package, and one
#: called ``list`` would hide the builtin from ``stewart/cli/__init__.py``.
COMMAND_MODULE = {"list": "list_shipped"}


def test_each_command_is_a_module_of_the_cli_package():
    # the command line is one package with a module named for each command (`sweep` in
    # stewart/cli/sweep.py, not in campaign/; a group's subcommands in the group's module), and no
    # module elsewhere is a piece of it
    import typer

    from stewart.cli import app

    def homes(group, path):
        for name, cmd in group.commands.items():
            yield " ".join(path + [name]), cmd.callback.__module__, path[0] if path else name
            yield from homes(cmd, path + [name]) if hasattr(cmd, "commands") else ()

    apart = [f"`stewart {name}` is defined in {module}, not in stewart.cli.{COMMAND_MODULE.get(top, top)}"
             for name, module, top in homes(typer.main.get_command(app), [])
             if module != f"stewart.cli.{COMMAND_MODULE.get(top, top)}"]
    strays = [m for m in MODULES if (m.rpartition(".")[2] == "cli" or m.endswith("_cli")) and m != "stewart.cli"]
    assert not apart and not strays, "\n".join(apart + [f"{m}: a command line module outside stewart.cli" for m in strays])


def upward_imports() -> list[str]:
    """Every import under src/stewart that points up the layers, as ``file:line: what breaks which rule``."""
    upward = []
    for path in sorted((SRC / "stewart").rglob("*.py")):
        mod = module_name(path)
        here = layer_of(mod)
        for dep, line in imports_of(path).items():
            there = layer_of(dep)
            if here and there and RANK[there] > RANK[here]:
                upward.append(f"{where(path, line)}: {mod} (layer {here}) imports {dep} (layer {there}, above it)")
    return upward


def test_imports_point_down_the_layers():
    upward = upward_imports()
    assert not upward, ("imports against the layer order (a module imports its own layer and those below; "
                        "docs/architecture.md):\n" + "\n".join(upward))


def jit_kernel_imports() -> list[str]:
    """The imports of other stewart modules by the kernels, the modules under ``stewart._jit``."""
    outside = []
    for path in sorted((SRC / "stewart" / "_jit").rglob("*.py")):
        mod = module_name(path)
        outside += [f"{where(path, line)}: {mod} imports {dep}" for dep, line in imports_of(path).items()
                    if not dep.startswith("stewart._jit")]
    return outside


def test_the_jit_kernels_import_no_other_stewart_module():
    # numba caches a kernel by its file: a kernel that reached into the Python layers would tie the
    # cache (and the compile time) to them
    outside = jit_kernel_imports()
    assert not outside, ("the kernels under stewart._jit import nothing else from stewart (a module that drives "
                         "them, like the warm-up, lives in the layer it belongs to):\n" + "\n".join(outside))


@pytest.mark.parametrize("module, layer", [
    ("stewart.errors", "foundation"), ("stewart._jit.kernels", "foundation"), ("stewart.simulation.warmup", "simulation"),
    ("stewart.kinematics.legs", "kinematics"), ("stewart.cli.sweep", "cli"), ("stewart.cli.platform", "cli"),
    ("stewart.campaign.batches", "report"), ("stewart.campaign.cli", "report"), ("stewart.cli", "cli"),
    ("stewart", "analysis"), ("stewart.analysis.bounds", "analysis"),
    ("stewart.certify.workspace", "certify"), ("stewart.certify.envelope", "certify"), ("stewart.nowhere", None),
])
def test_layer_of_reads_the_table(module, layer):
    assert layer_of(module) == layer


def test_every_import_is_seen_wherever_it_sits(tmp_path, monkeypatch):
    # the check must be able to fail: imports inside functions and methods and under the `else` of
    # TYPE_CHECKING count, relative ones resolved; `from .. import fast` is the module stewart.fast,
    # `from .. import __version__` the package; the TYPE_CHECKING branch alone is exempt
    root = tmp_path / "src" / "stewart" / "kinematics"
    root.mkdir(parents=True)
    (root.parent / "fast.py").write_text("")
    (root / "bad.py").write_text(
        "import numpy\nfrom typing import TYPE_CHECKING\ntry:\n    from ..simulation import simulate\n"
        "except ImportError:\n    pass\nif TYPE_CHECKING:\n    from ..report import Hidden\nelse:\n"
        "    from ..campaign import spec\n\ndef f():\n    from ..cli import main\n\n"
        "class C:\n    def m(self):\n        import stewart.design.api\n        from .. import fast\n"
        "        from .. import __version__\n")
    monkeypatch.setitem(globals(), "SRC", tmp_path / "src")
    assert imports_of(root / "bad.py") == {"stewart.simulation": 4, "stewart.campaign": 10, "stewart.cli": 13,
                                           "stewart.design.api": 17, "stewart.fast": 18, "stewart": 19}
    says = "src/stewart/kinematics/bad.py:{}: stewart.kinematics.bad (layer kinematics) imports {} (layer {}, above it)"
    assert upward_imports() == [says.format(*row) for row in [
        (4, "stewart.simulation", "simulation"), (10, "stewart.campaign", "report"), (13, "stewart.cli", "cli"),
        (17, "stewart.design.api", "report"), (18, "stewart.fast", "dynamics"), (19, "stewart", "analysis")]]


def test_a_kernel_that_imports_the_model_in_a_function_is_caught(tmp_path, monkeypatch):
    jit = tmp_path / "src" / "stewart" / "_jit"
    jit.mkdir(parents=True)
    (jit / "kernels.py").write_text("from .sampling import x\n\ndef f():\n    from .. import presets\n")
    (jit.parent / "presets.py").write_text("")
    monkeypatch.setitem(globals(), "SRC", tmp_path / "src")
    assert jit_kernel_imports() == ["src/stewart/_jit/kernels.py:4: stewart._jit.kernels imports stewart.presets"]


def test_a_lazy_public_name_counts_as_an_import_of_its_package(tmp_path, monkeypatch):
    # `stewart.linearize` loads stewart.analysis.linearize on first use: the package depends on it
    pkg = tmp_path / "src" / "stewart" / "control"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(
        "from .._internal.lazy import lazy_names\n_WHERE = {**dict.fromkeys(('a', 'b'), 'gains'), 'c': '.registry'}\n"
        "_MODULES = ('laws',)\nOTHER = {'d': 'not_a_module'}\n")
    monkeypatch.setitem(globals(), "SRC", tmp_path / "src")
    assert imports_of(pkg / "__init__.py") == {"stewart._internal.lazy": 1, "stewart.control.gains": 2,
                                               "stewart.control.registry": 2, "stewart.control.laws": 3}


def diagram_layers(text: str) -> list[tuple[str, tuple[str, ...]]]:
    """The layers drawn in the first code block under "## Layers", bottom to top, in the form of
    :data:`LAYERS`: each line is ``layer  key, key, ... (a remark)``, and ``stewart`` names the package
    itself (the key "")."""
    block = text.split("\n## Layers\n", 1)[1].split("```", 2)[1]
    drawn = []
    for line in block.splitlines()[1:]:
        words = line.split("(", 1)[0].replace(",", " ").split()
        if words and words != ["|"]:
            drawn.append((words[0], tuple("" if w == "stewart" else w for w in words[1:])))
    return drawn[::-1]


def test_the_document_draws_the_layers_of_the_table():
    drawn = diagram_layers(DOC.read_text(encoding="utf-8"))
    assert [layer for layer, _ in drawn] == [layer for layer, _ in LAYERS], (
        f"the layers of the diagram in docs/architecture.md, bottom to top, are {[layer for layer, _ in drawn]}; "
        f"LAYERS in tests/test_architecture.py has {[layer for layer, _ in LAYERS]}")
    apart = []
    for (layer, keys), (_, on_the_line) in zip(LAYERS, drawn):
        apart += [f"`{k or 'stewart'}` is in layer {layer} of LAYERS but not on that line of the diagram" for k in keys
                  if k not in on_the_line]
        apart += [f"`{k or 'stewart'}` is on the diagram's {layer} line but not in that layer of LAYERS"
                  for k in on_the_line if k not in keys]
    assert not apart, "docs/architecture.md and LAYERS disagree:\n" + "\n".join(apart)


def test_the_public_functions_are_annotated():
    # `make typecheck` checks the public API against its annotations: a public function without them
    # would pass unchecked
    import inspect

    import stewart

    bare = []
    for name in stewart.__all__:
        obj = getattr(stewart, name)
        if inspect.isfunction(obj):
            sig = inspect.signature(obj)
            bare += [f"{name}({p})" for p, v in sig.parameters.items() if v.annotation is inspect.Parameter.empty]
            if sig.return_annotation is inspect.Signature.empty:
                bare.append(f"{name} -> ?")
    assert not bare, f"public functions without annotations: {bare}"


#: Heavy or optional libraries, each imported by one part of the package only (at any depth, inside
#: functions too), so that the rest loads without them and a user who never certifies never pays for
#: python-flint.
CONFINED = {"mujoco": ("mujoco_plant",), "flint": ("certify",), "optuna": ("design",),
            "control": ("analysis.linearize",)}


@pytest.mark.slow
def test_heavy_libraries_stay_in_their_package():
    strays = []
    for path in sorted((SRC / "stewart").rglob("*.py")):
        mod = module_name(path)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            for lib in {n.split(".")[0] for n in names} & CONFINED.keys():
                if not any(mod == f"stewart.{p}" or mod.startswith(f"stewart.{p}.") for p in CONFINED[lib]):
                    strays.append(f"{mod} imports {lib}")
    assert not strays, strays


def test_the_quick_coverage_check_tells_imported_from_exercised(tmp_path, monkeypatch):
    # tests/check_quick_coverage.py (make quick-coverage): a module whose function bodies never ran
    # is reported, one whose function ran is not, and numba kernels need only the import
    import check_quick_coverage as qc

    pkg = tmp_path / "src" / "stewart"
    pkg.mkdir(parents=True)
    (pkg / "used.py").write_text("X = 1\n\ndef f():\n    return X\n")
    (pkg / "imported.py").write_text("X = 1\n\ndef f():\n    return X\n")
    (pkg / "kernels.py").write_text("from numba import njit\n\n@njit\ndef k(x):\n    return x\n")
    (pkg / "absent.py").write_text("X = 1\n")
    (pkg / "documented.py").write_text('"""A package\'s docstring and nothing else: nothing to run."""\n')
    (pkg / "absent_documented.py").write_text('"""A docstring, then a statement that never ran."""\nX = 1\n')
    monkeypatch.setattr(qc, "ROOT", tmp_path)
    monkeypatch.setattr(qc, "PACKAGE", pkg)
    report = {"files": {str(pkg / "used.py"): {"executed_lines": [1, 3, 4]},
                        str(pkg / "imported.py"): {"executed_lines": [1, 3]},
                        str(pkg / "kernels.py"): {"executed_lines": [1, 3]}}}
    assert qc.unexercised(report) == ["src/stewart/absent.py", "src/stewart/absent_documented.py",
                                      "src/stewart/imported.py"]
