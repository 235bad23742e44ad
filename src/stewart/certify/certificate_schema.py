"""The schema of the certificate file ``stewart certify --save FILE`` writes: its pydantic models.

A document (:class:`CertificateFile`) is one ``stewart certify`` run: the ``schema`` id (:data:`SCHEMA`),
the stewart version, the scenario (its files with their SHA-256 digests, the ``--set`` overrides), the
platform, and one certificate per controller, of a ``kind``: ``"envelope"`` (:class:`EnvelopeCertificate`,
the tube over [0, duration] of the sampled-data loop at the control period, with the sampled-data
link's numbers and the continuous-time loop's verdict beside it) or ``"box"`` (:class:`BoxCertificate`,
the force over a given box of poses). :mod:`stewart.certify.record` builds, writes and reads documents.

The models are strict (a number is a JSON number, never a string or a boolean) and refuse a number that
is not finite: one not finite, or not computed, is ``null``. Additions keep the schema id: a reader of
``stewart.certificate/1`` ignores fields it does not know, and a field added within the id has a default
(``null``), so a document written before it reads too (the envelope's ``duration``, ``sampled_data``,
``largest_period``, ``period_resolution`` and ``continuous_certified`` came so). A field never changes
its meaning or unit under one id; a change that would is a new id. A ``kind`` this reader does not know
is refused by name: a new kind is a new claim, never to be taken for one it knows. docs/schemas.md
("Certificate files") lists every field with its type and unit.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "SCHEMA",
    "KINDS",
    "POSE_UNITS",
    "SPEED_UNITS",
    "CertificateFile",
    "EnvelopeCertificate",
    "BoxCertificate",
    "SampledDataLink",
    "DecayLink",
]

#: The schema id every certificate document carries in its ``schema`` field.
SCHEMA = "stewart.certificate/1"
#: The kinds of certificate this schema knows.
KINDS = ("envelope", "box")
#: The unit of each axis of a pose q = [X, Y, Z, beta, gamma, delta].
POSE_UNITS = ("m", "m", "m", "rad", "rad", "rad")
#: The unit of each axis of a velocity q'.
SPEED_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")


class _Record(BaseModel):
    # strict: a number is a JSON number, never a string or a boolean; extra keys are ignored, so a
    # reader of this schema id reads a later document that only adds fields
    model_config = ConfigDict(extra="ignore", strict=True, allow_inf_nan=False, frozen=True, populate_by_name=True)


def _field(description: str, unit: str | None = None, **kw: Any) -> Any:
    """A field with its description and, for docs/schemas.md, its unit ("" for a dimensionless number)."""
    extra = {"unit": unit} if unit is not None else None
    return Field(description=description, json_schema_extra=extra, **kw)


Number = float | None  #: finite (allow_inf_nan=False), or null: not finite, or not computed
Axes = Annotated[list[Number], Field(min_length=6, max_length=6)]
Params = Annotated[list[Number], Field(min_length=3, max_length=3)]  #: one per mass parameter [m_top, m_lower, m_upper]
Units = Annotated[list[str], Field(min_length=6, max_length=6)]
Digest = Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]


class InputFile(_Record):
    """``scenario.inputs[]``: one file the scenario was read from."""

    file: str = _field("The path, as the scenario named it (made absolute).")
    sha256: Digest = _field("SHA-256 digest of its bytes when the certificate was made, lower-case hex.")


class ScenarioRecord(_Record):
    """``scenario``: what was certified."""

    name: str = _field("The scenario's name.")
    file: str | None = _field("The scenario file as given on the command line; null for a scenario built in Python.")
    sha256: Digest | None = _field("SHA-256 digest of the scenario file's bytes, lower-case hex; null without a file.")
    overrides: list[str] = _field(
        "The `--set KEY.PATH=VALUE` items applied to the file before it was validated, in "
        "order: the certified scenario is the file with these."
    )
    inputs: list[InputFile] = _field(
        "Every file the scenario was read from (the scenario, its `plant.file`, its reference table), each with its digest."
    )


class PlatformRecord(_Record):
    """``platform``: the platform the proofs are about."""

    name: str = _field("The platform's name (preset or file).")
    plant_masses: Annotated[list[float], Field(min_length=3, max_length=3)] = _field(
        "The simulated plant's gravity parameters phi = [m_top, m_lower, m_upper], the masses the constants are proven for.", "kg"
    )
    model_masses: Annotated[list[float], Field(min_length=3, max_length=3)] = _field(
        "The controllers' model's [m_top, m_lower, m_upper].", "kg"
    )


class Verdict(_Record):
    """``certificates[].verdict``: what was proven, in one flag and one sentence."""

    certified: bool = _field(
        "Every link holds (envelope), or the proven force bound is finite and below the limit "
        "on every leg (box). The command's exit code is 0 when every certificate is certified, "
        "3 when not."
    )
    text: str = _field(
        "One sentence: what is proven, for which loop, and what is not; or the first link that fails, with its numbers."
    )
    failed_link: str | None = _field(
        "The name of the first link that does not hold; null when certified (and for a box, which has no chain)."
    )


class Covers(_Record):
    """``certificates[].covers``: the loop the proof is about, and what it does not cover."""

    loop: str | None = _field(
        "The loop the certificate is proven for, in words (an envelope: the sampled-data loop at `control_period` over "
        "[0, `duration`]); null when nothing is proven (not certified)."
    )
    not_covered: list[str] = _field(
        "What the certificate does not cover, one sentence each (what comes after the scenario's duration, a refused "
        "assumption, ...)."
    )


class Noise(_Record):
    """``certificates[].assumptions.noise``: the sensor noise of the scenario."""

    distribution: Literal["gaussian", "uniform"] = _field(
        "uniform: each sample's noise on [-a, a] (bounded: a certificate can cover it); gaussian: normal with that "
        "deviation (unbounded: no certificate covers it, the assumptions link refuses it)."
    )
    measure: Literal["pose", "legs"] = _field("What the sensor measures: pose (q and q') or legs (leg lengths and rates).")
    q: Axes = _field("The amplitude (uniform) or deviation (gaussian) on each measured coordinate.", "m, rad (legs: m)")
    qdot: Axes = _field("The same on the rates.", "m/s, rad/s (legs: m/s)")


class DisturbanceWindow(_Record):
    """``certificates[].assumptions.disturbances[]``: a leg-force disturbance the chain bounds over its window."""

    start: float = _field("Its first time.", "s")
    stop: float = _field("Its last time.", "s")
    force: Axes = _field("The force added on each leg over the window.", "N")


class Assumptions(_Record):
    """``certificates[].assumptions``: the scenario's terms the proof is about, as numbers (``covers.loop`` says
    the same in words, and ``covers.not_covered`` what is refused)."""

    reference: dict[str, Any] | None = _field(
        "The reference q_d(t) as the scenario gives it (its `[task.reference]` table, as loaded); null: a set point "
        "(`tube.center`)."
    )
    feedforward: str = _field("The controller's feedforward: \"none\", or \"reference\" (the model's M q_d'' + C q_d').")
    q0: Axes = _field("The initial pose.", "m, rad")
    qdot0: Axes = _field("The initial velocity.", "m/s, rad/s")
    payload: list[float] | None = _field(
        "plant.m_top_range: the proof holds for every mass of the moving body in [low, high] (its centre of mass and "
        "inertia as the platform's); null: the scenario's own masses only.",
        "kg",
    )
    noise: Noise | None = _field("The sensor noise; null: exact measurements.")
    disturbances: list[DisturbanceWindow] = _field("Every disturbance window of the scenario, in its order.")


class Box(_Record):
    """A box of poses ``[lower, upper]``."""

    lower: Axes = _field("Lower corner, per axis [X, Y, Z, beta, gamma, delta].", "m, rad")
    upper: Axes = _field("Upper corner, per axis.", "m, rad")
    units: Units = _field("The unit of each axis: m, m, m, rad, rad, rad.")


class Tube(_Record):
    """``certificates[].tube``: the proven bound on the tracking error |q_i(t) - q_d,i(t)| <= radius_i."""

    center: Axes | None = _field(
        "The set point q_d the tube is around; null along a reference (the tube is then around q_d(t)).", "m, rad"
    )
    radius: Axes = _field(
        "Half-width of the tube per axis, for every t in [t_start, t_stop]; null where none was "
        "proven (the chain stopped before it).",
        "m, rad",
    )
    units: Units = _field("The unit of each axis of center and radius: m, m, m, rad, rad, rad.")
    t_start: float = _field("The first time the radius holds.", "s")
    t_stop: Number = _field(
        "The last time the radius holds: the scenario's duration for a certificate of the sampled-data loop over "
        "[0, duration], which claims nothing after it; null: for every t >= t_start (the decay link's certificate of "
        "the sampled-data loop, or one of the continuous-time loop (23) alone).",
        "s",
    )


class Speed(_Record):
    """``certificates[].speed``: proven bounds on |q'_i| on the sublevel set."""

    bound: Axes = _field("Speed bound per axis; null where none was proven.", "m/s, rad/s")
    units: Units = _field("The unit of each axis: m/s, m/s, m/s, rad/s, rad/s, rad/s.")


class Force(_Record):
    """``certificates[].force``: the proven bound on the commanded leg forces |tau_i|."""

    per_leg: Axes = _field(
        "Proven upper bound of |tau_i|, leg 1 to 6, over the tube (envelope) or the box (row-wise "
        "bound); null where no finite bound was proven.",
        "N",
    )
    overall: Number = _field("max_i per_leg: the bound compared with the limit; null when not proven finite.", "N")
    bound39: Number = _field(
        "Proven upper bound of (39) over the same poses (envelope: with the effective gains); "
        "null when not computed or not finite.",
        "N",
    )
    found: Number = _field(
        "The largest row-wise bound the search evaluated at one pose (an estimate, not a proof: "
        "the true maximum lies in [found, overall]).",
        "N",
    )
    witness: Axes | None = _field("The pose where `found` was evaluated; null when not computed.", "m, rad")
    limit: float = _field("The actuator limit |tau_i| <= limit of the scenario.", "N")
    singular_leaf: Box | None = _field(
        "The smallest sub-box not proven free of singular poses, when the bound is unbounded because of it; else null."
    )


class Constants(_Record):
    """``certificates[].constants``: the constants proven over the region."""

    m_bar: Number = _field(
        "Proven upper bound of lambda_max(M(q)) over the region; null when not proven finite.",
        "M's mixed units (kg, kg m, kg m^2)",
    )
    m_low: Number = _field(
        "Proven lower bound of lambda_min(M(q)) over the region (M is proven positive definite "
        "when it is > 0); null when not finite.",
        "M's mixed units (kg, kg m, kg m^2)",
    )
    xi_chi: Number = _field(
        "Proven upper bound of xi_chi over the region; null when not computed (eps = 0 needs "
        "none; without m_low > 0 it is not tried; a box does not need it) or not finite.",
        "mixed (as chi / ||q'||^2, docs/certify.md)",
    )


class Level(_Record):
    """``certificates[].level``: the Lyapunov function's bounds (24)."""

    V0: Number = _field("Proven upper bound of V at t = 0; null when not computed.", "J")
    V_bar: Number = _field(
        "The tube's level: the tube is the set V <= V_bar, which V is proven never to reach over the tube's interval "
        "(V(0) plus the disturbances' energy, raised when the sampled-data link needed a larger tube); null when "
        "not computed.",
        "J",
    )


class SampledDataLink(_Record):
    """``certificates[].sampled_data``: the sampled-data link's numbers, on the last tube it was evaluated on.

    The loop the simulator runs holds the law's command over each control period T (zero-order hold)
    and updates the estimate once a period. Over [0, duration], on the tube, V (24) is proven to stay
    below ``level = (sqrt(V0 + sum(adaptation_once) + periods (hold_per_period + sum(adaptation_per_period)))
    + D / sqrt(2))^2`` (D the disturbances' growth of sqrt(V), ``disturbance`` its share); the tube is
    invariant over [0, duration] when ``level < candidate`` (``holds``). Every bound is proven with
    outward rounding (docs/certify.md).
    """

    period: float = _field("The control period T the link is proven at: the scenario's.", "s")
    duration: float = _field("The end of the interval [0, duration] the link is about.", "s")
    periods: int = _field("The periods counted: floor(duration / period) + 1.")
    acceleration: Number = _field(
        "Proven upper bound of ||q''||_2 on the tube at this period (one 2-norm over the six axes).", "m/s^2, rad/s^2"
    )
    hold_per_period: Number = _field(
        "Proven upper bound of V's growth over one period from the hold error (the held command against the law at "
        "the current state).",
        "J",
    )
    adaptation_per_period: Params = _field(
        "Per mass parameter, proven upper bound of its share of V's growth per period from the estimate's update "
        "once a period (0 for one not adapted).",
        "J",
    )
    adaptation_once: Params = _field("Per mass parameter, the part of its share counted once over the run.", "J")
    adaptation_bound: Annotated[list[Literal["A", "B", "-"]], Field(min_length=3, max_length=3)] = _field(
        "Per mass parameter, which bound gave its share (the smaller over the run): \"A\" (the update's jump cancels the "
        "term z^T Y phi~ over a period), \"B\" (no cancellation: bounded through the estimate's box), \"-\" (not adapted)."
    )
    rate: Number = _field(
        "The proven rate of V's growth apart from the disturbance: (hold_per_period + sum(adaptation_per_period)) / period.",
        "W",
    )
    disturbance: Number = _field("The disturbances' share of `level`.", "J")
    V0: Number = _field("Proven upper bound of V at t = 0.", "J")
    level: Number = _field(
        "The proven level V_s: over [0, duration] V stays below it while the motion is on the tube (throughout, "
        "when `holds`); null when not finite.",
        "J",
    )
    candidate: Number = _field(
        "The level V_c of the tube the link was evaluated on (`level.V_bar` when the link is among `links`).", "J"
    )
    holds: bool = _field("level < candidate: the tube is invariant over [0, duration].")


class DecayLink(_Record):
    """``certificates[].decay``: the decay link's numbers (the sampled-data tube for every t >= 0), on the last tube
    it was evaluated on.

    With the loop's dissipation kept (a share ``theta`` of the position term), ``W >= rate V_x`` on the tube
    (``V_x`` = V (24) without the estimate's term), so V_x stays below ``level`` for every t >= 0 while the
    motion is on the tube, whatever the duration, and ends below ``ultimate``; the tube is invariant for every
    t >= 0 when ``level < candidate`` (``holds``). Every bound is proven with outward rounding (docs/certify.md).
    """

    period: float = _field("The control period T the link is proven at: the scenario's.", "s")
    rate: Number = _field("The proven decay rate lambda of V_x on the tube (0: none proven).", "1/s")
    theta: Number = _field("The share of eps LP1 Tanh(KP1 dq)^2 kept as position dissipation.", "")
    beta: Number = _field("Young's weight on the cross term of V_x in the rate's proof.", "")
    limited_by: str = _field("The term and axis that set the rate (velocity, position (LP1), position (LP2)).")
    perturbation: Axes = _field(
        "Per axis, the proven bound of the force the link treats as a perturbation over a period: the hold error, "
        "the law's error, and the estimate's error for the parameters whose update is not counted on.",
        "N, N m",
    )
    form: str = _field(
        "Which bound of the perturbation's power gave the level: \"norm\", \"dissipation\" or \"adaptation\" (the "
        "estimate's update cancels its term up to the sampling)."
    )
    cancelled: list[int] = _field("The mass parameters (0, 1, 2) whose update's cancellation the form \"adaptation\" keeps.")
    V0: Number = _field("Proven upper bound of V_x at t = 0.", "J")
    ultimate: Number = _field("The proven level V_x ends below after the disturbance windows.", "J")
    disturbance: Number = _field("The disturbances' share of `level`.", "J")
    level: Number = _field("The proven level V_u: V_x stays below it for every t >= 0 on the tube; null when not finite.", "J")
    candidate: Number = _field("The level V_c of the tube the link was evaluated on.", "J")
    holds: bool = _field("level < candidate: the tube is invariant for every t >= 0.")
    hold: str | None = _field(
        "Which bound of the hold error gave the level: \"tube\" (the tube's worst case) or \"state\" (terms in the "
        "current state, absorbed into the kept dissipation); null in older documents.",
        default=None,
    )
    absorbed: Number = _field(
        "With hold \"state\", the proven share nu of the kept dissipation that absorbs the state's terms (the rate is "
        "then (1 - nu) times `rate`); null otherwise.",
        "",
        default=None,
    )
    overshoot: Number = _field(
        "A diagnostic, not a bound: T_c sum_c Gamma_c ||Y_c||^2 / (m_low lambda), the share of the kept dissipation the "
        "update's overshoot takes when bounded over the tube (at 1 or more that bound cannot close on any tube); null "
        "with nothing adapted, or in older documents.",
        "",
        default=None,
    )


class LinkRecord(_Record):
    """``certificates[].links[]``: one inequality of the chain, in the chain's order."""

    name: str = _field("The link's name, e.g. \"mass\", \"force under the limit\".")
    holds: bool = _field("The inequality is proven.")
    violation: Number = _field("Dimensionless: <= 0 iff it holds; null when it could not be evaluated.", "")
    text: str = _field("The inequality with its numbers, in one sentence.")


class ConditionRecord(_Record):
    """``certificates[].theorem1[]``: one of Theorem 1's conditions over the region, decided rigorously."""

    name: str = _field("The condition, with its inequality.")
    status: str = _field("\"satisfied\", \"violated\" or \"undecided\".")
    lhs: Number = _field("Its left-hand side, as decided (null when not finite).")
    rhs: Number = _field("Its right-hand side, as decided (null when not finite).")
    how: str = _field("Which number decided the verdict, and how it was proven.")
    numbers: dict[str, Any] = _field(
        "The condition's numbers, sampled and proven, as `stewart check --json` reports them (null for a number not finite)."
    )


class Budget(_Record):
    """``certificates[].budget``: the search's limits and what it used."""

    rel_gap: float = _field("The force search stops when overall / found <= 1 + rel_gap.", "")
    max_leaves: int = _field("Sub-boxes at most, per force certificate.")
    mass_leaves: int = _field("Sub-boxes at most for M's eigenvalue bounds, per region.")
    leaves: int | None = _field("Sub-boxes the force certificate used; null when it was not run.")
    gap: Number = _field("overall / found reached (>= 1); null when not run or not finite.", "")
    iterations: int | None = _field(
        "Regions the envelope's fixed point tried (0: refused by the assumptions link); null for a box."
    )


class EnvelopeCertificate(_Record):
    """``certificates[]`` with ``kind = "envelope"``: a region the motion stays in and the force over it."""

    kind: Literal["envelope"] = _field("The kind of certificate: the certified envelope of the motion.")
    controller: str = _field("The controller's name in the scenario.")
    type: str = _field("Its type (tcac, ac, tpd, or a certifiable plug-in).")
    verdict: Verdict = _field("What is proven.")
    covers: Covers = _field("The loop it is proven for.")
    control_period: Number = _field(
        "The scenario's control period T_c, the one the sampled-data link is proven at (`covers` says which loop "
        "the certificate covers).",
        "s",
    )
    duration: Number = _field(
        "The scenario's duration: the certificate is about t in [0, duration] (`tube.t_stop`); null in a document without it.",
        "s",
        default=None,
    )
    assumptions: Assumptions | None = _field(
        "The scenario's terms the proof is about, as numbers: reference, feedforward, initial state, payload range, "
        "noise, disturbances; null in a document without them.",
        default=None,
    )
    region: Box = _field("The region R over which the constants are proven; nulls when refused before any proof.")
    tube: Tube = _field("The proven tube around q_d.")
    speed: Speed = _field("The proven speed bounds.")
    force: Force = _field("The proven force bound over the tube.")
    constants: Constants = _field("The proven constants over R.")
    level: Level = _field("The Lyapunov bounds.")
    sampled_data: SampledDataLink | None = _field(
        "The sampled-data link's numbers; null when the chain stopped before it (or in a document without it).",
        default=None,
    )
    decay: DecayLink | None = _field(
        "The decay link's numbers (the tube for every t >= 0); null when the chain stopped before it (or in a "
        "document without it).",
        default=None,
    )
    largest_period: Number = _field(
        "The largest control period found for which the last tube's chain closes, each period tried proven with "
        "the tube's constants; null when none tried closes, or the chain stopped before the sampled-data link.",
        "s",
        default=None,
    )
    period_resolution: Number = _field(
        "Relative resolution of that search: the next period tried, largest_period (1 + period_resolution), does "
        "not close; null when there was no search, or when every larger period tried closed (largest_period is "
        "then only a lower bound).",
        "",
        default=None,
    )
    continuous_certified: bool | None = _field(
        "Every link but the sampled-data one holds: the continuous-time closed loop (23), the law applied at every "
        "instant, a different loop from the one the simulator runs, stays in `tube.radius` for every t >= 0 with "
        "its force under `force.overall`. Reported for comparison, not a claim about `covers.loop`; null in a "
        "document without it.",
        default=None,
    )
    links: list[LinkRecord] = _field("Every link of the chain evaluated, in order; the first that fails ends it.")
    theorem1: list[ConditionRecord] | None = _field(
        "Theorem 1's conditions over R, reported beside the chain (it does not rest on them); null when not decided."
    )
    budget: Budget = _field("The search's budget and use.")
    seconds: float = _field("Wall time of this certificate.", "s")


class BoxCertificate(_Record):
    """``certificates[]`` with ``kind = "box"``: the force over a given box of poses, not a claim about the motion."""

    kind: Literal["box"] = _field("The kind of certificate: the force over a box of poses (`--box`).")
    controller: str = _field("The controller's name in the scenario.")
    type: str = _field("Its type (tcac, ac, tpd, or a certifiable plug-in).")
    verdict: Verdict = _field("What is proven.")
    covers: Covers = _field("What the bound is about.")
    control_period: Number = _field("The scenario's control period T_c.", "s")
    region: Box = _field("The box of poses.")
    force: Force = _field("The proven force bound over the box.")
    constants: Constants = _field(
        "m_bar and m_low proven over the box (the same for every controller: the model's M); xi_chi null."
    )
    budget: Budget = _field("The search's budget and use.")
    seconds: float = _field("Wall time of the force certificate.", "s")


Certificate = Annotated[EnvelopeCertificate | BoxCertificate, Field(discriminator="kind")]


class CertificateFile(_Record):
    """The whole document: one ``stewart certify`` run."""

    schema_id: Literal["stewart.certificate/1"] = _field("The schema id, \"stewart.certificate/1\".", alias="schema")
    stewart_version: str = _field("The stewart version that made the certificate.")
    scenario: ScenarioRecord = _field("The scenario certified.")
    platform: PlatformRecord = _field("Its platform.")
    certificates: Annotated[list[Certificate], Field(min_length=1)] = _field("One per controller certified, in the order asked.")
