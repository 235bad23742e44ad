"""The search space of ``stewart design``: a bounded controller's gains, log-uniform around the
scenario's own values.

Six-vector gains are searched per axis group: one value for the translation axes (X, Y, Z; a
force amplitude in N, a slope in 1/m or s/m) and one for the rotation axes (beta, gamma, delta;
N m, 1/rad, s/rad). Each is log-uniform in ``[c / span, c span]`` around ``c``, the geometric mean
of the scenario's value over the group.

The adaptation gain is one scale ``g`` [1/(N s)] times each parameter's size squared:
``Gamma_k = g phi0_k^2`` (phi0 the initial estimate [kg], so the three estimates adapt at rates
in proportion to their sizes). ``g`` is log-uniform in ``[g0 / GAMMA_SPAN, g0 GAMMA_SPAN]`` around
the scenario's ``g0 = geomean_k(Gamma_k / phi0_k^2)``. ``epsilon`` is log-uniform in
``[eps0 / EPSILON_DOWN, eps0 EPSILON_UP]`` and TCAC's ``alpha`` uniform in ``[ALPHA_LOW, 1]``.

Values become gains only through the scenario machinery: :func:`designed_spec` writes them into a
:class:`~stewart.simulation.ControllerSpec`, and :func:`stewart.simulation.build_controller` checks
them as it would a scenario file's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control import BoundedGains, DesignSpace, family, lookup
from ..errors import ValidationError
from ..simulation import ControllerSpec, Scenario, build_controller

__all__ = [
    "ALPHA_LOW",
    "DESIGNABLE",
    "EPSILON_DOWN",
    "EPSILON_UP",
    "GAMMA_SPAN",
    "SPAN",
    "Axis",
    "SearchSpace",
    "designed_gains",
    "designed_spec",
    "search_space",
]

#: Controller types ``stewart design`` tunes: those that declare a design space (members of the
#: bounded family (17); ``type_ in DESIGNABLE`` looks the declaration up, plug-ins too).
DESIGNABLE = family("designable")
#: Factor each way around the scenario's value, for force amplitudes and slopes.
SPAN = 10.0
#: Factor each way around the scenario's adaptation scale g0.
GAMMA_SPAN = 100.0
#: epsilon is searched from eps0 / EPSILON_DOWN to eps0 EPSILON_UP (a small epsilon is what lets
#: Theorem 1's conditions hold, so the range reaches far down).
EPSILON_DOWN, EPSILON_UP = 1e4, 10.0
#: Smallest fractional power alpha of TCAC's (7).
ALPHA_LOW = 0.1
#: Where a scenario's value is zero (LP2, Gamma or epsilon may be), the centre used instead.
_FALLBACK_EPSILON = 1.0

_GROUPS = (("trans", slice(0, 3)), ("rot", slice(3, 6)))


@dataclass(frozen=True)
class Axis:
    """One searched number: ``name`` in ``[low, high]``, log-uniform when ``log``."""

    name: str
    low: float
    high: float
    log: bool = True
    centre: float = 1.0  #: the scenario's own value


@dataclass(frozen=True)
class SearchSpace:
    """The searched numbers of one controller, and how they map onto its gain keys.

    Attributes
    ----------
    controller, type : str
        The scenario's controller name and its type (one that declares a design space).
    axes : tuple of Axis
        In the order Optuna suggests them.
    phi0 : ndarray, shape (3,) [kg]
        The sizes that scale Gamma.
    """

    controller: str
    type: str
    axes: tuple[Axis, ...]
    phi0: np.ndarray

    @property
    def names(self) -> list[str]:
        return [a.name for a in self.axes]

    def suggest(self, trial) -> dict[str, float]:
        """Ask an Optuna trial for every axis."""
        return {a.name: trial.suggest_float(a.name, a.low, a.high, log=a.log) for a in self.axes}

    def centre(self) -> dict[str, float]:
        """The scenario's own values (clipped into the box)."""
        return {a.name: float(np.clip(a.centre, a.low, a.high)) for a in self.axes}

    def gain_params(self, values: dict[str, float]) -> dict:
        """The controller's gain keys for ``values`` (scenario-file form: lists of floats).

        Raises
        ------
        ValidationError
            A value missing, or outside its axis's range.
        """
        for a in self.axes:
            v = values.get(a.name)
            if not isinstance(v, (int, float)) or not (a.low * (1 - 1e-12) <= v <= a.high * (1 + 1e-12)):
                raise ValidationError(f"design.{a.name}", v, f"a number in [{a.low:.6g}, {a.high:.6g}]")
        out = {}
        design = _design_space(self.type)
        for key in design.vectors:
            t, r = values[f"{key}_trans"], values[f"{key}_rot"]
            out[key] = [float(t)] * 3 + [float(r)] * 3
        out["Gamma"] = [float(values["gamma_scale"] * p ** 2) for p in self.phi0]
        out["epsilon"] = float(values["epsilon"])
        if design.alpha:
            out["alpha"] = float(values["alpha"])
        return out

    def describe(self) -> list[dict]:
        """The axes as JSON-ready dicts (recorded with the study, compared on resume)."""
        return [{"name": a.name, "low": a.low, "high": a.high, "log": a.log} for a in self.axes]


def _design_space(type_: str) -> DesignSpace:
    space = lookup(type_).design_space
    if space is None:
        raise ValidationError("type", type_, f"a controller type with a design space ({', '.join(DESIGNABLE)}, or a "
                              "plug-in that declares one)")
    return space


def _geomean(x: np.ndarray) -> float:
    return float(np.exp(np.mean(np.log(x))))


def _log_axis(name: str, centre: float, down: float, up: float) -> Axis:
    return Axis(name, float(centre / down), float(centre * up), True, float(centre))


def search_space(scenario: Scenario, controller: str, span: float = SPAN) -> SearchSpace:
    """The search space around ``controller``'s gains in ``scenario``.

    Raises
    ------
    ValidationError
        ``controller`` is not a controller of the scenario (field ``--controller``), or not of a
        designable type (:data:`DESIGNABLE`), or ``span`` is not a number > 1.
    """
    names = [c.name for c in scenario.controllers]
    if controller not in names:
        raise ValidationError("--controller", controller, f"one of the scenario's controllers {names}", scenario.source)
    spec = scenario.controller(controller)
    if spec.type not in DESIGNABLE:
        ok = [c.name for c in scenario.controllers if c.type in DESIGNABLE]
        raise ValidationError("--controller", controller, f"a controller of a type with a design space "
                              f"({', '.join(DESIGNABLE)}, or a plug-in that declares one; {controller!r} is "
                              f"{spec.type!r}); this scenario has {ok or 'none'}", scenario.source)
    if not (isinstance(span, (int, float)) and np.isfinite(span) and span > 1):
        raise ValidationError("span", span, "a number > 1")
    gains = designed_gains(spec)
    kind = lookup(spec.type)
    design = _design_space(spec.type)
    p = {**kind.defaults, **spec.params}  # a slope left out is the type's default (1)
    axes = []
    for key in design.vectors:
        full = np.broadcast_to(np.asarray(p.get(key) if p.get(key) is not None else 0.0, float), (6,))
        for group, sl in _GROUPS:
            part = full[sl]
            if np.all(part > 0):
                c = _geomean(part)
            else:  # LP2 = 0: centre on the group's first amplitude
                first = np.broadcast_to(np.asarray(p[design.amplitude], float), (6,))[sl]
                c = _geomean(first)
            axes.append(_log_axis(f"{key}_{group}", c, span, span))
    phi0 = gains.phi0.copy()
    ratio = gains.Gamma / phi0 ** 2
    g0 = _geomean(ratio[ratio > 0]) if np.any(ratio > 0) else 1.0 / _geomean(phi0) ** 2
    axes.append(_log_axis("gamma_scale", g0, GAMMA_SPAN, GAMMA_SPAN))
    eps0 = gains.epsilon if gains.epsilon > 0 else _FALLBACK_EPSILON
    axes.append(_log_axis("epsilon", eps0, EPSILON_DOWN, EPSILON_UP))
    if design.alpha:
        axes.append(Axis("alpha", ALPHA_LOW, 1.0, False, float(gains.alpha)))
    phi0.setflags(write=False)
    return SearchSpace(controller, spec.type, tuple(axes), phi0)


def designed_spec(spec: ControllerSpec, space: SearchSpace, values: dict[str, float]) -> ControllerSpec:
    """``spec`` with the searched gains replaced by ``values``; checked by :func:`build_controller`."""
    new = ControllerSpec(spec.name, spec.type, {**spec.params, **space.gain_params(values)})
    designed_gains(new)
    return new


def designed_gains(spec: ControllerSpec) -> BoundedGains:
    """The :class:`BoundedGains` the scenario machinery builds from ``spec``."""
    return build_controller(spec).gains
