"""Public names imported on first use (PEP 562), so that importing a package loads none of the
heavy libraries (numba, scipy, mujoco) its submodules need until one of its names is used."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Mapping
from importlib import import_module

__all__ = ["lazy_names"]


def lazy_names(package: str, where: Mapping[str, str],
               public: Iterable[str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    where : mapping of str to str
        Each lazily imported name -> the submodule that defines it, relative to ``package``
        (without the leading dot).
    public : iterable of str
        The package's ``__all__``, listed by ``dir()``.

    Returns
    -------
    (__getattr__, __dir__)
        ``__getattr__`` imports the name's submodule and caches the name in the package, so the
        next look-up is a plain attribute.
    """
    public = tuple(public)

    def __getattr__(name: str):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(f".{where[name]}", package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(public))

    return __getattr__, __dir__
