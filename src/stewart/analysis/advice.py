"""Advice for a failing `stewart check`: which gain to change, and to what, to bring a force bound
or one of Theorem 1's conditions inside its limit.

Each entry changes one gain (or scales the L gains together), all else equal, and is re-checked
before it is given: the bound or the condition is evaluated again with the suggested gain, and a
suggestion that does not pass is not made. A suggested value is applied to every axis (the gain
becomes that number times the identity).

**Force bounds** ((39) and the row-wise bound, at q0 and along the path). With one L gain replaced
by the value ``v`` on every axis, (39) at a pose is ``||J^-T|| (||Y|| ||phi_max|| + max_j R_j + v)``
and the row-wise bound of leg i is ``sum_j |J^-T|_ij (sum_k |Y_jk| phi_max_k + R_j) + v sum_j
|J^-T|_ij``, where ``R`` is the sum of the other L gains: both affine in ``v`` with a positive
slope, so the largest ``v`` that brings every pose (and every leg) to the target is the smallest of
the closed-form solutions. The target is ``(1 - BOUND_MARGIN)`` times the limit. When even ``v = 0``
is not enough the gain alone cannot do it, and the entry says so. Scaling all L gains by ``s`` is
affine in ``s`` the same way; no scale helps when the gravity term ``|J^-T| |Y| phi_max`` alone is
above the target.

**Theorem 1** (for a condition found violated): the constants are the ones the verdict used, the
sampled ``m_bar``, ``mu_M`` and ``xi_chi`` (a violation is always shown with them), and the advice
makes the condition hold with them with the margin the sampled verdict asks of a pass
(:data:`stewart.analysis.theorem.MARGIN`). That takes the condition out of "violated"; "satisfied"
still needs the proven constants (:mod:`stewart.certify.conditions`), which a wide region may not give.

* Condition 1, ``m_bar eps^2 <= lambda_min(LP1) / lambda_max(KP1)``: the largest epsilon, the LP1
  to raise to, or the KP1 to lower to, each in closed form.
* Condition 2, ``eps <= lambda_min(LP1) / (lambda_max(KP1) lambda_min(LD))`` (exact, no margin,
  re-checked in rationals): the largest epsilon, or the LP1, KP1 or LD change.
* Condition 3, ``lambda_min(LD) lambda_min(KD) / (2 eps xi_chi) >= (1 + sqrt(V_M(0) / (2 m_bar)))^2``:
  the largest epsilon by a bracketed root find (``V_M(0)`` grows with epsilon when ``q'(0) != 0``;
  the lhs falls with it, so there is one root), or the LD or KD to raise to (closed form: neither
  enters ``xi_chi`` or ``V_M(0)``).

Suggested values are rounded to three significant digits in the safe direction (a gain to lower is
rounded down, one to raise is rounded up); ``exact`` is the unrounded boundary value.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal
from fractions import Fraction

import numpy as np
from scipy.optimize import brentq

from ..control.gains import BoundedGains
from ..control.registry import lookup
from ..dynamics import gravity_regressor
from ..kinematics import jacobian
from ..platform import Platform
from .bounds import _batched, force_bound, force_bound_along
from .theorem import MARGIN, V_M, VIOLATED

__all__ = ["Advice", "BOUND_ITEMS", "BOUND_MARGIN", "CONDITION_MARGIN", "scenario_keys", "bound_advice",
           "condition1_advice", "condition2_advice", "condition3_advice", "advise_controller", "fmt"]

#: A bound is brought this fraction under the force limit.
BOUND_MARGIN = 0.02
#: A condition evaluated with sampled constants is brought inside by this relative margin (the
#: margin the sampled verdict asks of a pass).
CONDITION_MARGIN = MARGIN
#: Significant digits of a suggested value.
DIGITS = 3

#: The check items (keys of ``check_scenario``'s ``bounds``) advice is given for: (kind, label).
#: The box maximum is left out: it is a sampled estimate refined by an optimiser whose result
#: depends on the gains, so a value cannot be re-checked exactly against it.
BOUND_ITEMS = {
    "at_q0_bound39": ("bound39", "(39) at q0"),
    "at_q0_rowwise_max": ("rowwise", "the row-wise bound at q0"),
    "path_bound39_max": ("bound39", "(39) along the path"),
    "path_rowwise_max": ("rowwise", "the row-wise bound along the path"),
}

_L_FIELDS = ("LP1", "LP2", "LD")
#: The BoundedGains fields the advice may suggest changing, in the order it names them.
_ADVISED = ("LP1", "LP2", "LD", "KP1", "KD", "epsilon")
_UNITS = {"LP1": " N", "LP2": " N", "LD": " N", "KP1": "", "KD": "", "epsilon": ""}


@dataclass(frozen=True)
class Advice:
    """One suggested change.

    Attributes
    ----------
    controller : str
        The scenario's controller name.
    fixes : str
        The check item it brings inside its limit: a key of :data:`BOUND_ITEMS`, or
        ``"condition1"``, ``"condition2"``, ``"condition3"``.
    gain : str
        The scenario key changed (``LP1``, ``LP``, ``LD``, ``KP1``, ``KP``, ``KD``, ``epsilon``), or
        the L keys joined by ``", "`` for a common scale.
    current : float or list of float or None
        The gain now (a list when its diagonal is not uniform); 1.0 for a scale.
    suggested : float or None
        The value to set on every axis (the factor, for a scale); None when it cannot be reached.
    exact : float or None
        The unrounded boundary value (the target met with equality); None when it cannot be reached.
    changes : dict
        Scenario key -> new value (a number, or a list of six for a scaled non-uniform gain): what
        to write into the controller's table. Empty when it cannot be reached.
    text : str
        One line, for people.
    """

    controller: str
    fixes: str
    gain: str
    current: float | list | None
    suggested: float | None
    exact: float | None
    changes: dict = field(default_factory=dict)
    text: str = ""

    @property
    def reachable(self) -> bool:
        return self.suggested is not None

    def as_dict(self) -> dict:
        """JSON-serialisable, with ``reachable``."""
        return {"controller": self.controller, "fixes": self.fixes, "gain": self.gain, "current": self.current,
                "suggested": self.suggested, "exact": self.exact, "changes": dict(self.changes),
                "reachable": self.reachable, "text": self.text}


def scenario_keys(controller_type: str) -> dict[str, str]:
    """BoundedGains field -> the scenario key of that controller type (AC names LP1, KP1 ``LP``, ``KP``
    and has no LP2; the terminal PD has no epsilon)."""
    declared = lookup(controller_type).gain_keys  # each type's declaration names its gains
    return {field: declared[field] for field in _ADVISED if field in declared}


def fmt(x) -> str:
    """A number with three significant digits, exponent written short (``6.2e4``); lists element-wise."""
    if isinstance(x, (list, tuple, np.ndarray)):
        return "[" + ", ".join(fmt(v) for v in x) + "]"
    s = f"{float(x):.3g}"
    return s.replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def _current(values: np.ndarray) -> float | list:
    """A diagonal as the scenario would write it: one number when uniform."""
    values = np.asarray(values, dtype=float)
    return float(values[0]) if np.all(values == values[0]) else values.tolist()


def _round_safe(x: float, up: bool, step: int = 0) -> float:
    """``x`` to ``DIGITS`` significant digits, rounded up or down, then ``step`` more units of the
    last digit in the same direction. Rounded in decimal (on the shortest text of ``x``) so that a
    float such as 0.001 stays 0.001; the re-check of every suggestion covers the last ulp."""
    if x == 0 or not math.isfinite(x):
        return float(x)
    d = Decimal(repr(float(x)))
    unit = Decimal(1).scaleb(d.adjusted() - (DIGITS - 1))
    v = d.quantize(unit, rounding=ROUND_CEILING if up else ROUND_FLOOR)
    return float(v + step * unit if up else v - step * unit)


def _suggest(exact: float, up: bool, passes: Callable[[float], bool]) -> float | None:
    """The rounded value nearest to ``exact`` on the safe side that ``passes`` (the re-check); None
    if none of the first few does, or the value is negative or not finite."""
    for step in range(4):
        v = _round_safe(exact, up, step)
        if v < 0 or not math.isfinite(v):
            return None
        if passes(v):
            return v
    return None


# --- force bounds -------------------------------------------------------------------------------


def _pieces(platform: Platform, Q: np.ndarray, gains: BoundedGains):
    """|J^-T| (N, 6, 6), the gravity wrench bound ``|Y| phi_max`` (N, 6) and the (39) gravity term
    ``||Y||_inf ||phi_max||_inf`` (N,), at the poses Q (N, 6); ``inf`` where J is singular. The
    poses are evaluated as the check evaluates them (NumPy at one pose, the batch facade along a path)."""
    if Q.shape[0] == 1:
        J, Y = jacobian(platform, Q[0])[None], gravity_regressor(platform, Q[0])[None]
    else:
        J, Y = _batched("jacobian", platform, Q), _batched("gravity_regressor", platform, Q)
    A = np.full(J.shape, np.inf)
    ok = np.linalg.svd(J, compute_uv=False)[:, -1] > 0
    A[ok] = np.abs(np.linalg.inv(np.transpose(J[ok], (0, 2, 1))))
    gw = np.abs(Y) @ gains.phi_max
    g39 = np.abs(Y).sum(axis=2).max(axis=1) * np.abs(gains.phi_max).max()
    return A, gw, g39


def _bound_value(platform: Platform, Q: np.ndarray, gains: BoundedGains, kind: str) -> float:
    """The check's own number for the item: the worst (39) or row-wise bound over the poses [N]."""
    if Q.shape[0] == 1:
        b = force_bound(platform, Q[0], gains)
        return float(b.bound39) if kind == "bound39" else float(np.max(b.rowwise))
    b = force_bound_along(platform, Q, gains)
    return float(np.max(b.bound39)) if kind == "bound39" else float(np.max(b.rowwise))


def _changed(gains: BoundedGains, field_name: str, value: float) -> BoundedGains:
    """``gains`` with one field set: epsilon, or a diagonal gain set to ``value`` on every axis."""
    if field_name == "epsilon":
        return replace(gains, epsilon=float(value))
    return replace(gains, **{field_name: np.full(6, float(value))})


def _scaled(gains: BoundedGains, fields: tuple[str, ...], s: float) -> BoundedGains:
    return replace(gains, **{f: getattr(gains, f) * s for f in fields})


def bound_advice(platform: Platform, Q, gains: BoundedGains, limit: float, item: str, controller: str = "",
                 controller_type: str = "tcac", margin: float = BOUND_MARGIN) -> list[Advice]:
    """Advice that brings a force bound under the limit: each L gain alone, then a common scale.

    Parameters
    ----------
    platform : Platform
    Q : array_like, shape (N, 6) or (6,) [m, rad]
        The poses of the item: q0 alone, or the path's poses.
    gains : BoundedGains
        The gains the check bounded with (``bound_gains``: phi_max is the model's masses for the
        terminal PD).
    limit : float
        Force limit [N].
    item : str
        A key of :data:`BOUND_ITEMS`.
    controller, controller_type : str
        The controller's name and type (for the scenario keys).
    margin : float
        The target is ``(1 - margin) limit``.

    Returns
    -------
    list of Advice
        One per L gain the type has, then the common scale; an entry that cannot be reached says
        why. Empty if the bound is already within the limit.
    """
    kind, label = BOUND_ITEMS[item]
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    keys = scenario_keys(controller_type)
    fields = tuple(f for f in _L_FIELDS if f in keys)
    now = _bound_value(platform, Q, gains, kind)
    if now <= limit:
        return []
    target = (1.0 - margin) * limit
    goal = f"to bring {label} to {fmt(target)} N ({margin:.0%} under the limit {fmt(limit)} N)"
    A, gw, g39 = _pieces(platform, Q, gains)
    L = sum(getattr(gains, f) for f in _L_FIELDS)  # (6,) every L gain, LP2 = 0 for AC
    out = []
    if not np.all(np.isfinite(A)):
        why = f"{label} is infinite: J is singular at a pose of it, and no gain bounds the force there"
        for f in fields:
            out.append(Advice(controller, item, keys[f], _current(getattr(gains, f)), None, None, {}, why))
        return out
    norm_JinvT = A.sum(axis=2).max(axis=1)  # (N,)
    rowsum = A.sum(axis=2)  # (N, 6)

    def passes_with(g: BoundedGains) -> bool:  # the re-check: the check's own number for the item
        return _bound_value(platform, Q, g, kind) <= limit

    for f in fields:
        key, cur = keys[f], _current(getattr(gains, f))
        R = L - getattr(gains, f)  # the other L gains, per axis
        if kind == "bound39":
            exact = float(np.min(target / norm_JinvT - g39 - R.max()))
            at_zero = float(np.max(norm_JinvT * (g39 + R.max())))
        else:
            c = np.einsum("nij,nj->ni", A, gw + R)
            exact = float(np.min((target - c) / rowsum))
            at_zero = float(np.max(c))
        zero_ok = f == "LP2"  # LP1, LD must stay positive (a positive definite gain)
        reachable = exact > 0 or (zero_ok and exact == 0)
        v = _suggest(exact, False, lambda v, f=f: passes_with(_changed(gains, f, v))) if reachable else None
        if not reachable:
            out.append(Advice(controller, item, key, cur, None, None, {},
                              f"{key} alone cannot bring {label} to {fmt(target)} N: even {key} = 0 leaves it at "
                              f"{fmt(at_zero)} N (gravity term and the other L gains)"))
            continue
        if v is None:  # pragma: no cover - the closed form meets the target, its rounding re-checks
            out.append(Advice(controller, item, key, cur, None, None, {},
                              f"{key}: no value near {fmt(exact)} re-checks for {label}"))
            continue
        out.append(Advice(controller, item, key, cur, v, exact, {key: v},
                          f"lower {key} from {fmt(cur)} to {fmt(v)} N {goal}"))

    names = ", ".join(keys[f] for f in fields)
    if kind == "bound39":
        exact = float(np.min((target / norm_JinvT - g39) / L.max()))
        gravity = float(np.max(norm_JinvT * g39))
    else:
        exact = float(np.min((target - np.einsum("nij,nj->ni", A, gw)) / np.einsum("nij,j->ni", A, L)))
        gravity = float(np.max(np.einsum("nij,nj->ni", A, gw)))
    s = _suggest(exact, False, lambda s: passes_with(_scaled(gains, fields, s))) if exact > 0 else None
    if s is None or s == 0:
        out.append(Advice(controller, item, names, 1.0, None, None, {},
                          f"no common scale of {names} can bring {label} to {fmt(target)} N: the gravity term "
                          f"|J^-T| |Y| phi_max alone is {fmt(gravity)} N"))
        return out
    # the new gains written short: each rounded down (a lower L only lowers the bound), re-checked
    new = {f: np.array([_round_safe(float(x) * s, False) for x in getattr(gains, f)]) for f in fields}
    if not passes_with(replace(gains, **new)):  # pragma: no cover - rounding down cannot raise the bound
        new = {f: getattr(gains, f) * s for f in fields}
    changes = {keys[f]: _current(v) for f, v in new.items()}
    what = ", ".join(f"{keys[f]} {fmt(_current(getattr(gains, f)))} -> {fmt(changes[keys[f]])}" for f in fields)
    out.append(Advice(controller, item, names, 1.0, s, exact, changes,
                      f"scale {names} together by {fmt(s)} ({what} N) {goal}"))
    return out


# --- Theorem 1 ----------------------------------------------------------------------------------


def _condition_entries(gains, keys, controller, fixes, label, how, candidates, holds,
                       side_effect: Callable[[BoundedGains], str] | None = None) -> list[Advice]:
    """One entry per candidate ``(field, exact, up)``: rounded on the safe side and re-checked by ``holds``."""
    out = []
    for f, exact, up in candidates:
        if f not in keys or not (math.isfinite(exact) and exact > 0):
            continue
        key = keys[f]
        cur = float(gains.epsilon) if f == "epsilon" else _current(getattr(gains, f))
        v = _suggest(exact, up, lambda v, f=f: holds(_changed(gains, f, v)))
        if v is None or v <= 0:
            continue
        verb = "raise" if up else "lower"
        note = side_effect(_changed(gains, f, v)) if side_effect and f in _L_FIELDS else ""
        out.append(Advice(controller, fixes, key, cur, v, exact, {key: v},
                          f"{verb} {key} from {fmt(cur)} to {fmt(v)}{_UNITS[f]} to satisfy {label} {how}{note}"))
    return out


def _how(margin: float, **constants) -> str:
    listed = ", ".join(f"{k} = {fmt(v)}" for k, v in constants.items())
    return f"with the sampled {listed} ({margin:.0%} margin)"


def condition1_advice(gains: BoundedGains, numbers: dict, controller: str = "", controller_type: str = "tcac",
                      margin: float = CONDITION_MARGIN, side_effect=None) -> list[Advice]:
    """Condition 1, ``m_bar eps^2 <= lambda_min(LP1) / lambda_max(KP1)``, with ``numbers["m_bar"]``
    (the sampled m_bar of the verdict) and a relative margin: the largest epsilon
    ``sqrt(p / ((1 + margin) m_bar))``, the LP1 to raise to ``(1 + margin) m_bar eps^2 lambda_max(KP1)``,
    or the KP1 to lower to ``lambda_min(LP1) / ((1 + margin) m_bar eps^2)``. Empty if it already holds.
    ``side_effect(new_gains) -> str``, when given, is appended to the text of an L gain's change."""
    m_bar, k = float(numbers["m_bar"]), 1.0 + margin

    def holds(g):
        return k * m_bar * g.epsilon**2 <= g.LP1.min() / g.KP1.max()

    if holds(gains):
        return []
    eps, p = float(gains.epsilon), float(gains.LP1.min() / gains.KP1.max())
    candidates = [("epsilon", math.sqrt(p / (k * m_bar)), False),
                  ("LP1", k * m_bar * eps**2 * float(gains.KP1.max()), True),
                  ("KP1", float(gains.LP1.min()) / (k * m_bar * eps**2), False)]
    return _condition_entries(gains, scenario_keys(controller_type), controller, "condition1",
                              "Theorem 1's condition 1", _how(margin, m_bar=m_bar), candidates, holds, side_effect)


def condition2_holds(gains: BoundedGains) -> bool:
    """Condition 2 in exact rationals (the gains are doubles: no rounding can flip it)."""
    rhs = Fraction(float(gains.LP1.min())) / Fraction(float(gains.KP1.max())) / Fraction(float(gains.LD.min()))
    return Fraction(float(gains.epsilon)) <= rhs


def condition2_advice(gains: BoundedGains, controller: str = "", controller_type: str = "tcac",
                      side_effect=None) -> list[Advice]:
    """Condition 2, ``eps <= lambda_min(LP1) / (lambda_max(KP1) lambda_min(LD))`` (gains only,
    exact, no margin): the largest epsilon, or the LP1 to raise to, or the KP1 or LD to lower to.
    Empty if it already holds. ``side_effect`` as in :func:`condition1_advice`."""
    if condition2_holds(gains):
        return []
    eps = float(gains.epsilon)
    lp1, kp1, ld = float(gains.LP1.min()), float(gains.KP1.max()), float(gains.LD.min())
    candidates = [("epsilon", lp1 / kp1 / ld, False), ("LP1", eps * kp1 * ld, True),
                  ("KP1", lp1 / (eps * ld), False), ("LD", lp1 / kp1 / eps, False)]
    return _condition_entries(gains, scenario_keys(controller_type), controller, "condition2",
                              "Theorem 1's condition 2", "(exact: gains only)", candidates, condition2_holds,
                              side_effect)


def condition3_sides(gains: BoundedGains, numbers: dict) -> tuple[float, float]:
    """Condition 3's lhs ``lambda_min(LD) lambda_min(KD) / (2 eps xi_chi)`` and rhs
    ``(1 + sqrt(V_M(0) / (2 m_bar)))^2`` with the sampled constants of ``numbers`` (``xi_chi``,
    ``m_bar``, ``mu_M``, ``dq0``, ``qdot0``, ``phi_tilde0``, as the check reports them)."""
    xi, m_bar = float(numbers["xi_chi"]), float(numbers["m_bar"])
    den = 2.0 * gains.epsilon * xi
    lhs = math.inf if den == 0 else float(gains.LD.min() * gains.KD.min()) / den
    vm0 = V_M(gains, m_bar, float(numbers["mu_M"]), numbers["dq0"], numbers["qdot0"], numbers["phi_tilde0"])
    return lhs, float((1.0 + math.sqrt(vm0 / (2.0 * m_bar))) ** 2)


def _largest_epsilon3(gains: BoundedGains, numbers: dict, k: float) -> float:
    """The epsilon where ``lhs(eps) = k rhs(eps)``: the lhs falls and ``V_M(0)`` grows with epsilon,
    so the difference is decreasing with one root; bracketed by halving epsilon until the condition
    holds, then solved by Brent's method."""
    def gap(eps):
        lhs, rhs = condition3_sides(replace(gains, epsilon=eps), numbers)
        return lhs - k * rhs

    hi = float(gains.epsilon)
    lo = hi / 2
    for _ in range(2000):
        if gap(lo) > 0:
            break
        hi, lo = lo, lo / 2
    else:  # pragma: no cover - the lhs grows like 1 / eps, so the loop always breaks
        return math.nan
    return float(brentq(gap, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500))


def condition3_advice(gains: BoundedGains, numbers: dict, controller: str = "", controller_type: str = "tcac",
                      margin: float = CONDITION_MARGIN, side_effect=None) -> list[Advice]:
    """Condition 3 with the sampled ``xi_chi``, ``m_bar``, ``mu_M`` of the verdict and a relative
    margin (``lhs >= (1 + margin) rhs``): the largest epsilon (bracketed root find), or the LD or KD
    to raise to, ``(1 + margin) rhs 2 eps xi_chi / lambda_min(KD)`` and the same with LD. Empty if it
    already holds. ``side_effect`` as in :func:`condition1_advice`."""
    k = 1.0 + margin

    def holds(g):
        lhs, rhs = condition3_sides(g, numbers)
        return lhs >= k * rhs

    if holds(gains):
        return []
    _, rhs = condition3_sides(gains, numbers)
    need = k * rhs * 2.0 * float(gains.epsilon) * float(numbers["xi_chi"])  # lambda_min(LD) lambda_min(KD) needed
    candidates = [("epsilon", _largest_epsilon3(gains, numbers, k), False),
                  ("LD", need / float(gains.KD.min()), True), ("KD", need / float(gains.LD.min()), True)]
    how = _how(margin, xi_chi=float(numbers["xi_chi"]), m_bar=float(numbers["m_bar"]))
    return _condition_entries(gains, scenario_keys(controller_type), controller, "condition3",
                              "Theorem 1's condition 3", how, candidates, holds, side_effect)


def advise_controller(platform: Platform, controller: str, controller_type: str, gains: BoundedGains, q0, path_q,
                      limit: float, bounds: dict, theorem1: list[dict] | None = None) -> list[Advice]:
    """Every piece of advice for one controller of the bounded family, from what the check found.

    Parameters
    ----------
    platform : Platform
        The model the check bounded with.
    controller, controller_type : str
    gains : BoundedGains
        The gains the check used (``bound_gains``).
    q0 : array_like, shape (6,) [m, rad]
    path_q : array_like, shape (N, 6) [m, rad]
        The path poses the check used.
    limit : float
        Force limit [N].
    bounds : dict
        The check's ``bounds`` entry (its ``exceeds_limit`` says which items fail).
    theorem1 : list of dict, optional
        The check's three conditions; advice for those with status "violated".

    Returns
    -------
    list of Advice
        Empty when nothing it covers fails.
    """
    q0 = np.asarray(q0, dtype=float)
    out: list[Advice] = []
    for item in BOUND_ITEMS:
        if bounds["exceeds_limit"].get(item):
            Q = q0[None] if item.startswith("at_q0") else np.asarray(path_q, dtype=float)
            out += bound_advice(platform, Q, gains, limit, item, controller, controller_type)

    def side_effect(g):  # an L gain changed for a condition moves the force bound: say where to
        b = float(force_bound(platform, q0, g).bound39)
        return f"; (39) at q0 becomes {fmt(b)} N" + (" (above the limit)" if b > limit else "")

    conds = theorem1 or []
    makers = (lambda c: condition1_advice(gains, c["numbers"], controller, controller_type, side_effect=side_effect),
              lambda c: condition2_advice(gains, controller, controller_type, side_effect=side_effect),
              lambda c: condition3_advice(gains, c["numbers"], controller, controller_type, side_effect=side_effect))
    for i, cond in enumerate(conds):
        make = makers[i]
        if not cond["name"].startswith(f"Condition {i + 1}:"):  # pragma: no cover - the layout is fixed
            raise RuntimeError(f"unexpected condition order: {cond['name']!r}")
        if cond["status"] == VIOLATED:
            out += make(cond)
    return out
