"""The C core: stewart's control laws in C99 (``stewart/_c``), the one implementation the compiled loop runs
and ``stewart export`` ships.

The library is built once per source by the system's C compiler (``$CC``, else ``cc``) into a cache keyed
on the sources, the layout header, the flags and the compiler, and loaded into the process's symbol table
(llvmlite), where numba's compiled loop finds ``stewart_law_step`` by name. Calling by name, not by address,
is what keeps the loop in numba's on-disk cache: a function pointer baked into machine code would not be
valid in the next process, and numba refuses to cache code that holds one.

Where the cache lives: ``$STEWART_CACHE_DIR`` if set, else ``_c/__pycache__`` beside the sources when it can
be written, else ``~/.cache/stewart``. A library is written under a temporary name and renamed into place,
so processes that build at once (a test run's workers) never load a half-written file.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

from . import layouts
from . import packed_model as pm

__all__ = ["C_DIR", "SOURCES", "CFLAGS", "layout_header", "library_path", "load", "cdll", "write_sources", "compiler",
           "call_rows", "CCoreBuildError"]

#: The C sources, in the package.
C_DIR = Path(__file__).resolve().parents[1] / "_c"
SOURCES = ("stewart_law.c", "stewart_reference.c", "stewart_law.h")
#: Contraction into fused multiply-adds off, and no fast-math: the same IEEE operations in the same order as the
#: numba plant kernels (which numba compiles without either), so the two agree bit for bit on one machine, and an
#: exported build on another machine (an ARM board, whose compilers contract by default) rounds as this one does.
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math")

#: The packed model's layout, as C names (stewart._jit.packed_model).
_MODEL_FIELDS = ("BASE", "TOP", "HOME_HEIGHT", "M_TOP", "I_TOP", "M_LOWER", "L_LOWER", "IT_LOWER", "M_UPPER", "L_UPPER",
                 "IT_UPPER", "GRAVITY", "K_LEG", "IT_SUM", "COM", "MODEL_SIZE")
#: Each kind's prefix for its parameters' offsets in C.
_PREFIX = {layouts.KIND_BOUNDED: "B", layouts.KIND_PID: "P", layouts.KIND_LINEAR_PD: "D"}


class CCoreBuildError(RuntimeError):
    """The C core could not be built: no C compiler, or it failed (its output is in the message)."""


def layout_header() -> str:
    """``stewart_layout.h``: the packed model's, the laws' and the reference rows' layouts as C constants, written
    from their Python definitions (:mod:`stewart._jit.layouts`, :mod:`stewart._jit.packed_model`)."""
    lines = ["/* stewart_layout.h: written by stewart._jit.c_core.layout_header from the Python layouts; do not edit. */",
             "#ifndef STEWART_LAYOUT_H", "#define STEWART_LAYOUT_H", "", "/* the packed model */"]
    lines += [f"#define STEWART_{name} {getattr(pm, name)}" for name in _MODEL_FIELDS]
    lines += ["", "/* the laws' kinds, parameters and state */"]
    for kind, cname in layouts.KINDS.items():
        layout = layouts.LAYOUTS[kind]
        lines.append(f"#define STEWART_KIND_{cname} {kind}")
        lines.append(f"#define STEWART_{cname}_PARAMS {sum(size for _, size in layout)}")
        lines.append(f"#define STEWART_{cname}_STATE {layouts.STATE_SIZES[kind]}")
        for field, at in layouts.layout_offsets(layout).items():
            lines.append(f"#define STEWART_{_PREFIX[kind]}_{field.upper()} {at}")
    lines += ["", "/* the reference rows of one sample, each 6 long */"]
    lines += [f"#define STEWART_REF_{name.upper().replace('L_D', 'LD')} {i}" for i, name in enumerate(layouts.REF_ROWS)]
    lines += [f"#define STEWART_REF_SIZE {6 * len(layouts.REF_ROWS)}", "", "/* leg-length sensing's forward kinematics */",
              f"#define STEWART_FK_TOL {layouts.FK_TOL!r}", f"#define STEWART_FK_MAX_ITER {layouts.FK_MAX_ITER}", "",
              "/* the MathWorks demo's motion */"]
    lines += [f"#define STEWART_DEMO_{field.upper()} {at}" for field, at in layouts.layout_offsets(layouts.DEMO_LAYOUT).items()]
    lines += [f"#define STEWART_DEMO_SIZE {sum(size for _, size in layouts.DEMO_LAYOUT)}", "", "#endif", ""]
    return "\n".join(lines)


def write_sources(folder: Path) -> list[Path]:
    """Copy the C sources and write ``stewart_layout.h`` into ``folder``; the paths written."""
    folder = Path(folder)
    out = []
    for name in SOURCES:
        shutil.copyfile(C_DIR / name, folder / name)
        out.append(folder / name)
    (folder / "stewart_layout.h").write_text(layout_header())
    out.append(folder / "stewart_layout.h")
    return out


def compiler() -> list[str]:
    """The C compiler's command: ``$CC``, else the one that built Python if it is on PATH, else ``cc``."""
    for candidate in (os.environ.get("CC"), sysconfig.get_config_var("CC"), "cc", "gcc"):
        if candidate:
            words = shlex.split(candidate)
            if words and shutil.which(words[0]):
                return words
    raise CCoreBuildError("no C compiler found (set CC, or install gcc or clang): stewart builds its control laws "
                          "from C once, at first use")


def _key(cc: list[str]) -> str:
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((C_DIR / name).read_bytes())
    h.update(layout_header().encode())
    h.update(" ".join((*cc, *CFLAGS)).encode())
    try:
        h.update(subprocess.run([*cc, "--version"], capture_output=True, timeout=30).stdout)
    except (OSError, subprocess.SubprocessError):
        pass
    return h.hexdigest()[:20]


def _cache_dirs() -> list[Path]:
    if os.environ.get("STEWART_CACHE_DIR"):
        return [Path(os.environ["STEWART_CACHE_DIR"]).expanduser()]
    home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "stewart"
    return [C_DIR / "__pycache__", home]


def _build(target: Path, cc: list[str]) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="stewart-c-") as tmp:
        write_sources(Path(tmp))
        built = Path(tmp) / target.name
        cmd = [*cc, *CFLAGS, "-fPIC", "-shared", "-o", str(built),
               *(str(Path(tmp) / name) for name in SOURCES if name.endswith(".c")), "-lm"]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if run.returncode != 0:
            raise CCoreBuildError(f"building stewart's C laws failed ({' '.join(cmd)}):\n{run.stderr.strip()}")
        fd, part = tempfile.mkstemp(prefix=target.name + ".", suffix=".part", dir=target.parent)
        os.close(fd)
        try:
            shutil.copyfile(built, part)
            os.replace(part, target)  # atomic: another process sees the whole library or none
        except BaseException:
            Path(part).unlink(missing_ok=True)
            raise


def library_path() -> Path:
    """The built C core for the current sources, built first if no cache holds it."""
    cc = compiler()
    name = f"libstewart_law-{_key(cc)}.so"
    dirs = _cache_dirs()
    for d in dirs:
        if (d / name).is_file():
            return d / name
    errors = []
    for d in dirs:
        try:
            _build(d / name, cc)
            return d / name
        except OSError as err:  # a cache folder that cannot be written: the next one
            errors.append(f"{d}: {err}")
    raise CCoreBuildError("no writable cache folder for stewart's C laws (set STEWART_CACHE_DIR): " + "; ".join(errors))


_LOADED: list[Path] = []
_CDLL: list = []


def cdll():
    """The C core through ctypes (built first if need be), for callers that do not load numba: once a process."""
    if not _CDLL:
        import ctypes

        lib = ctypes.CDLL(str(library_path()))
        P = ctypes.POINTER(ctypes.c_double)
        lib.stewart_sine_rows.argtypes = [P, P, ctypes.c_long, P, P, P]
        lib.stewart_sine_rows.restype = None
        lib.stewart_spline_rows.argtypes = [P, P, ctypes.c_long, P, ctypes.c_long, P, P, P]
        lib.stewart_spline_rows.restype = None
        lib.stewart_demo_rows.argtypes = [P, P, ctypes.c_long, P, P, P]
        lib.stewart_demo_rows.restype = None
        lib.stewart_tool_point_rows.argtypes = [P, ctypes.c_long, P, P, P]
        lib.stewart_tool_point_rows.restype = None
        _CDLL.append(lib)
    return _CDLL[0]


def call_rows(name: str, rows: int, *args, out=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The C core's reference function ``name`` over ``rows`` rows: ``name(*args, qd, qd_dot, qd_ddot)``, each of
    the three (rows, 6) [m, rad; /s; /s^2]. An array in ``args`` is passed as a pointer to its float64 values, an
    int as a C long. ``out``: the three arrays to write in place (C-contiguous float64), else new ones."""
    import ctypes

    P = ctypes.POINTER(ctypes.c_double)
    if out is None:
        out = tuple(np.empty((rows, 6)) for _ in range(3))
    keep = [np.ascontiguousarray(a, dtype=np.float64) if isinstance(a, np.ndarray) else a for a in args]
    passed = [a.ctypes.data_as(P) if isinstance(a, np.ndarray) else a for a in keep]
    for a in out:
        if a.shape != (rows, 6) or a.dtype != np.float64 or not a.flags.c_contiguous:
            raise ValueError(f"{name}: out arrays of shape ({rows}, 6), float64, C-contiguous")
    getattr(cdll(), name)(*passed, *(a.ctypes.data_as(P) for a in out))
    return out[0], out[1], out[2]


def load() -> Path:
    """Build if need be and load the C core into the process's symbol table, once; its path."""
    if not _LOADED:
        import llvmlite.binding as llvm

        path = library_path()
        llvm.load_library_permanently(str(path))
        _LOADED.append(path)
    return _LOADED[0]
