"""Output folders and files that never destroy what stewart did not write.

Every output folder stewart writes holds a marker file, :data:`MARKER`, that lists the files it
wrote with their sizes and SHA-256 content digests. A later command may replace a folder only when
it is such an output and still holds exactly what the marker lists (nothing added, removed from
the listing's folders, resized or edited: an edit that keeps a file's size changes its digest).
A marker written before digests were recorded (sizes only) cannot prove that a file is unchanged,
so such a folder counts as not stewart's: it is replaced only with ``force``. Anything else at the
path is refused with a :class:`~stewart.errors.OutputError` naming it, and left untouched:

* a regular file, a symlink, a FIFO, a device or a socket: always, even with ``force``;
* a folder with other content: unless ``force`` is given, and never when it holds one of the
  command's input files (every file the command reads: the scenario, its platform file, its
  reference table, ...; see :attr:`stewart.simulation.Scenario.input_files`) or the current
  working directory. An input is found inside the folder both as its path names it (a symlink
  there counts) and as that path resolves (the file a symlink elsewhere points to).

A folder is written into a temporary sibling ``.NAME.PID.XXXX.partial`` and put in place at the
end by one atomic exchange (Linux ``renameat2``), under an exclusive lock on the parent folder, so
that a concurrent writer waits for the swap, a kill at any moment leaves either the old or the
new folder at the path, and the leftovers of killed runs are removed by the next run.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import hashlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from .._internal.processes import signals_deferred
from ..errors import ValidationError

__all__ = [
    "OutputError",
    "MARKER",
    "path_kind",
    "atomic_output_dir",
    "check_output_target",
    "check_new_file",
    "folder_lock",
    "is_stewart_output",
    "write_new_file",
]

#: The file inside every stewart output folder that marks it as one.
MARKER = ".stewart-output"


class OutputError(ValidationError):
    """An output path that stewart may not write or replace, or a write that failed (disk full,
    read-only folder). Like every :class:`ValidationError` it names the option and the path."""


_AT_FDCWD = -100
_RENAME_NOREPLACE, _RENAME_EXCHANGE = 1, 2


def file_kind(mode: int) -> str:
    """What a ``stat`` mode is, in words: "a symlink", "a regular file", "a folder", "a FIFO", "a
    socket", "a character device", "a block device" (else "a special file"). One wording for the
    inputs stewart refuses to read and the outputs it refuses to replace."""
    for test, name in (
        (stat.S_ISLNK, "a symlink"),
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return name
    return "a special file"


def path_kind(path: Path) -> str:
    """What is at ``path``, in words (:func:`file_kind`, or "nothing"), without following a symlink."""
    try:
        return file_kind(Path(path).lstat().st_mode)
    except FileNotFoundError:
        return "nothing"
    except OSError as err:
        return f"unreadable ({err.strerror})"


def _listing(root: Path) -> dict[str, int]:
    """Relative path -> size of every regular file under ``root`` (the marker excluded)."""
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            p = Path(dirpath) / f
            rel = p.relative_to(root).as_posix()
            if rel != MARKER:
                out[rel] = p.lstat().st_size
    return out


def _digest(path: Path) -> str:
    """SHA-256 of a regular file's bytes, as hex (read without following a symlink)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _marker(root: Path) -> dict | None:
    path = root / MARKER
    try:
        if not stat.S_ISREG(path.lstat().st_mode) or path.lstat().st_size > 16 << 20:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("tool") == "stewart" else None


def _not_ours(root: Path) -> str | None:
    """Why the folder ``root`` is not (or no longer) exactly what stewart wrote there, in words; None
    if it is. A file counts as stewart's when its size and SHA-256 digest are the marker's."""
    data = _marker(root)
    if data is None:
        return "it is not a stewart output (no marker file)"
    listed, digests = data.get("files", {}), data.get("sha256")
    if not isinstance(listed, dict) or not isinstance(digests, dict):
        return ("its marker, written by an older stewart, records no content digests, so its files cannot be "
                "proven unchanged")
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(dirpath) / name
            rel = p.relative_to(root).as_posix()
            mode = p.lstat().st_mode
            if stat.S_ISDIR(mode):
                if not any(k.startswith(rel + "/") for k in listed):
                    return f"it holds {rel!r}, which stewart did not write there"
            elif rel == MARKER:
                continue
            elif not (stat.S_ISREG(mode) and listed.get(rel) == p.lstat().st_size):
                return f"it holds {rel!r}, which stewart did not write there"
            elif digests.get(rel) != _digest(p):
                return f"{rel!r} was changed since stewart wrote it (its content digest differs)"
    return None


def is_stewart_output(path: Path) -> bool:
    """Whether ``path`` is a folder stewart wrote and that holds only what it wrote, unchanged."""
    path = Path(path)
    try:
        return stat.S_ISDIR(path.lstat().st_mode) and _not_ours(path) is None
    except OSError:
        return False


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def _held_input(real: Path, inputs: Iterable[Path]) -> Path | None:
    """The first of ``inputs`` inside the folder ``real`` (its parents resolved), as the input's path
    names it (its folders resolved, the name kept: a symlink inside counts) or as it resolves."""
    for inp in inputs:
        inp = Path(inp)
        named = Path(os.path.realpath(inp.parent)) / inp.name
        if _inside(named, real) or _inside(inp.resolve(), real):
            return inp
    return None


def check_output_target(target: Path, force: bool = False, inputs: Iterable[Path] = (), option: str = "--out") -> None:
    """Refuse an output path that stewart may not replace (see the module docstring).

    Parameters
    ----------
    target : Path
        The folder a command will write.
    force : bool
        Allow replacing a non-empty folder that is not a stewart output.
    inputs : iterable of Path
        The command's input files: a folder holding one is never replaced.
    option : str
        The option name used in messages.

    Raises
    ------
    OutputError
        Naming the path and why it cannot be replaced. Nothing is touched.
    """
    target = Path(target)
    if target.name in ("", ".", ".."):
        raise OutputError(option, str(target), "this names no folder of its own; a folder name (not '.', '..' or "
                          "'/') is needed")
    real = Path(os.path.realpath(target.parent)) / target.name
    if _inside(Path(os.getcwd()).resolve(), real):
        raise OutputError(option, str(target), "this folder holds the current working directory, which no output "
                          "replaces (not even with --force); choose another folder")
    try:
        mode = target.lstat().st_mode
    except FileNotFoundError:
        return
    except OSError as err:
        raise OutputError(option, str(target), f"it cannot be inspected ({err.strerror}); a path stewart can "
                          "inspect is needed") from None
    if not stat.S_ISDIR(mode):
        raise OutputError(
            option, str(target), f"this is {file_kind(mode)}, which stewart never replaces (not even with --force); a "
            "folder is needed"
        )
    held = _held_input(real, inputs)
    if held is not None:
        raise OutputError(option, str(target), f"this folder holds the input {held}, which no output replaces "
                          "(not even with --force); choose another folder")
    try:
        if not any(target.iterdir()):
            return
        why = _not_ours(target)
    except OSError as err:
        raise OutputError(option, str(target), f"the folder cannot be read ({err.strerror}); a readable one is "
                          "needed") from None
    if why is None or force:
        return
    raise OutputError(
        option,
        str(target),
        f"{why}; a new, empty or unchanged stewart output folder is needed. Choose another folder, or give --force "
        "to replace it",
    )


def _umask() -> int:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o022


def _rename2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2``; False where the kernel or file system does not support it."""
    libc = ctypes.CDLL(None, use_errno=True)
    fn = getattr(libc, "renameat2", None)
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(dst))


def _swap_into_place(tmp: Path, target: Path) -> None:
    """Put ``tmp`` at ``target``; the folder that was there (if any) ends up at ``tmp``."""
    if not target.exists():
        if _rename2(tmp, target, _RENAME_NOREPLACE):
            return
        os.rename(tmp, target)
        return
    if _rename2(tmp, target, _RENAME_EXCHANGE):
        return
    # No atomic exchange here: two renames; a kill between them leaves both under .partial names,
    # which the next run removes.
    old = tmp.with_name(tmp.name.replace(".partial", ".old.partial"))
    os.rename(target, old)
    os.rename(tmp, target)
    os.rename(old, tmp)


def _remove_abandoned(target: Path) -> None:
    """Delete temporary folders for ``target`` left by runs that were killed (their pid is gone)."""
    for tmp in target.parent.glob(f".{target.name}.*.partial"):
        try:
            pid = int(tmp.name[len(target.name) + 2 :].split(".")[0])
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(tmp, ignore_errors=True)
        except (ValueError, PermissionError, OSError):
            continue


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """An exclusive flock on ``folder`` itself (no lock file is left behind): held by the swap of an
    output folder into place in its parent, and by whatever else creates a file there that two
    processes may both want to create (a new design study's schema)."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _write_marker(root: Path, kind: str) -> None:
    from .._internal.version import __version__

    files = dict(sorted(_listing(root).items()))
    body = {"tool": "stewart", "kind": kind, "version": __version__, "files": files,
            "sha256": {rel: _digest(root / rel) for rel in files}}
    (root / MARKER).write_text(json.dumps(body, indent=1) + "\n", encoding="utf-8")


def _missing_parents(path: Path) -> list[Path]:
    out = []
    for p in [path, *path.parents]:
        if p.exists() or p.is_symlink():
            break
        out.append(p)
    return out


@contextlib.contextmanager
def atomic_output_dir(
    target: Path, force: bool = False, inputs: Iterable[Path] = (), kind: str = "run", option: str = "--out"
) -> Iterator[Path]:
    """Yield a temporary folder beside ``target``; on success, put it at ``target``.

    Parameters
    ----------
    target : Path
        The output folder. What may be there is decided by :func:`check_output_target`, first
        when this is entered and again, under the lock, just before the swap.
    force, inputs, option
        As for :func:`check_output_target`.
    kind : str
        Recorded in the marker file (``"run"``, ``"reproduce"``).

    Raises
    ------
    OutputError
        If ``target`` may not be replaced, or writing fails (disk full, read-only folder, ...);
        the temporary folder is removed and ``target`` is left as it was.
    """
    target = Path(target)
    inputs = tuple(inputs)
    check_output_target(target, force, inputs, option)
    created = _missing_parents(target.parent)
    tmp = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        _remove_abandoned(target)
        with signals_deferred():  # a Ctrl-C between mkdtemp and the assignment would leave the folder unknown
            tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".partial", dir=target.parent))
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes it 0700; an output folder gets the umask's mode
        yield tmp
        _write_marker(tmp, kind)
        with folder_lock(target.parent):
            check_output_target(target, force, inputs, option)  # another writer may have been first
            _swap_into_place(tmp, target)
        shutil.rmtree(tmp, ignore_errors=True)  # what was at target before, if anything
    except OSError as err:
        _cleanup(tmp, created)
        raise OutputError(option, str(target), f"the folder could not be written ({err.strerror or err}); the path "
                          "is left as it was") from None
    except BaseException:
        _cleanup(tmp, created)
        raise


def _cleanup(tmp: Path | None, created: list[Path]) -> None:
    with signals_deferred():  # a second Ctrl-C must not cut the removal short
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        for p in created:  # the parents this call made, deepest first, if still empty
            with contextlib.suppress(OSError):
                p.rmdir()


def _exists(path: Path) -> str:
    return f"{path.name} already exists; give --force to replace it"


def check_new_file(path: Path, force: bool = False, option: str = "--save", inputs: Iterable[Path] = ()) -> None:
    """Refuse a file path that :func:`write_new_file` would refuse (same rules, ``inputs`` included);
    touch nothing."""
    path = Path(path)
    try:
        mode = path.lstat().st_mode
    except FileNotFoundError:
        mode = None
    except OSError as err:
        raise OutputError(option, str(path), f"it cannot be inspected ({err.strerror}); a path stewart can inspect "
                          "is needed") from None
    if mode is not None and not stat.S_ISREG(mode):
        raise OutputError(option, str(path), f"this is {file_kind(mode)}, which stewart never replaces; a regular "
                          "file or a new path is needed")
    held = _held_input(Path(os.path.realpath(path.parent)) / path.name, inputs) if mode is not None else None
    if held is not None:
        raise OutputError(option, str(path), f"this is the input {held}, which no output replaces (not even with "
                          "--force); choose another file")
    if mode is not None and not force:
        raise OutputError(option, str(path), _exists(path))
    if not path.parent.is_dir():
        raise OutputError(option, str(path), f"{path.parent} does not exist (an existing folder is needed)")


def write_new_file(path: Path, data: bytes, force: bool = False, option: str = "--save", inputs: Iterable[Path] = ()) -> None:
    """Write ``data`` to ``path`` atomically, never over something that is not a regular file.

    Without ``force`` an existing file is refused; with it, a regular file is replaced, unless it is
    one of ``inputs`` (the files the command reads). A folder, symlink, FIFO or device is always
    refused, and a missing parent folder is an error (not created).

    Raises
    ------
    OutputError
        Naming the path; nothing is written.
    """
    path = Path(path)
    check_new_file(path, force, option, inputs)
    tmp = None
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        tmp = Path(name)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        if force:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)  # fails if a file appeared meanwhile: never overwrite without force
            tmp.unlink()
        tmp = None
    except FileExistsError:
        raise OutputError(option, str(path), _exists(path)) from None
    except OSError as err:
        raise OutputError(option, str(path), f"it could not be written ({err.strerror or err}); the path is left "
                          "as it was") from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                tmp.unlink()
