"""A numba kernel bound to its compiled entry point for one set of argument types.

Calling a numba dispatcher resolves the type of every argument first. For an array that is quick,
but a namedtuple of arrays (the loop's :class:`~stewart._jit.loop_types.Problem`, ``Record`` and
``LoopState``) is typed element by element in Python: about 7 us a call, several times what the
kernels behind the Python-stepped loop cost. The loop calls the same kernels with arguments of the
same types every period, so it binds each one once per run.
"""

from __future__ import annotations

__all__ = ["Bound"]


class Bound:
    """``kernel`` (a numba dispatcher) called through the entry point compiled for the types of the
    arguments of its first call (compiled, or loaded from the cache, then if not yet done).

    Every later call must pass arguments of those same types: one instance serves one run.
    """

    __slots__ = ("kernel", "call")

    def __init__(self, kernel):
        self.kernel, self.call = kernel, None

    def __call__(self, *args):
        if self.call is None:
            signature = tuple(self.kernel.typeof_pyval(a) for a in args)
            if signature not in self.kernel.overloads:
                self.kernel.compile(signature)
            self.call = self.kernel.overloads[signature].entry_point
        return self.call(*args)
