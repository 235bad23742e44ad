"""The certified envelope: a region the motion provably stays in, and the force bound over it.

For a controller of the bounded family (17) (tcac, ac, tpd) and a scenario that starts at rest at
q0 and holds the set point q_d, the chain of docs/certify.md ("The certified envelope") runs:

0. the assumptions: the scenario's closed loop is the one the chain proves things about
   (:data:`COVERED_LOOP`), apart from the sampling (:func:`loop_assumptions`);

1. region R = q_d + [-w, w] -> proven constants over R (m_bar, m_low, xi_chi, |J|);
2. V(0) (24) -> plus the disturbance's energy -> a level ``V_bar`` that V cannot reach while q is
   in R (:func:`~.lyapunov.sublevel_value`);
3. ``{V <= V_bar}`` -> a box q_d + [-r, r] (:func:`~.lyapunov.sublevel_radius`) and speed bounds;
4. V' <= 0 on that set (:func:`~.lyapunov.dissipation_margin`), the legs inside their stroke, and
   the force the law can command there below the actuator limit (so the clip never acts and the
   closed loop is (23));
5. if the box fits strictly inside R, the continuous-time loop (23) never leaves it (the first exit
   would need V to reach V_bar first). Otherwise R grows to the box and the chain is run again (a
   fixed point), up to ``max_iterations`` times;
6. the sampled-data loop the simulator runs (:mod:`.sampled`): over [0, duration], with the hold's
   error, the estimate's jumps and the disturbance bounded on the tube ``{V <= V_bar}``, V stays below
   a proven ``V_s``; if ``V_s < V_bar`` the tube is invariant over [0, duration]: certified. Beside it the
   decay link (:mod:`.decay`) keeps the loop's dissipation: a proven rate ``W >= lambda V_x`` bounds V_x for
   every t >= 0 by a level that does not grow with the duration; where it closes the certificate covers every
   t >= 0 (:data:`COVERED_LOOP_ALWAYS`), and the better of the two links is kept. If neither closes,
   the tube's level is raised to the better link's level (with its own box, region and constants) and the chain is run
   again, until it closes, another link fails, ``V_s`` exceeds the level by :data:`SAMPLED_GIVE_UP`, or
   the iterations run out. The largest period for which the last tube closes is searched for too.

:func:`certify_scenario` runs it with every proof made for the region at hand (seconds).
:class:`~stewart.certify.design_region.DesignRegion` makes the gain-free proofs once over a fixed R
and re-evaluates the chain for a new gain set in milliseconds, for the search of ``stewart design``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from flint import arb

from ..analysis.theorem import default_region, mass_bounds
from ..control import family, lookup
from ..control.gains import BoundedGains
from ..dynamics import mass_matrix
from ..errors import ValidationError
from ..kinematics.legs import jacobian
from ..simulation import Scenario, build_controller
from .arb import ball_upper
from .bound import Certificate, force_bound
from .decay import DecayLevel, decay_level, decay_rate
from .decrease import (
    condition1_margin,
    dissipation_margin,
    disturbance_growth,
    effective_gains,
    lyapunov_start_upper,
    speed_bound,
    sublevel_radius,
    sublevel_value,
)
from .inertia import mass_constants, xi_chi_bound
from .noise import law_noise_bound, noisy_box, update_noise_bound
from .region import disturbance_speed, legs_within_stroke, mass_partial_norms
from .sampled import SampledLevel, TubeConstants, jacobian_partials, largest_period, regressor_partials, sampled_level
from .structure import payload_mass_constants

__all__ = ["Link", "Envelope", "certify_scenario", "scenario_assumptions", "loop_assumptions", "Uncovered", "sampled_loop_note",
           "sampled_scope_note", "covered_loop", "COVERED_LOOP", "CONTINUOUS_LOOP", "LEVEL_MARGIN", "REGION_GROWTH",
           "SAMPLED_GIVE_UP", "SAMPLED_JUMP", "raised_level", "SAMPLED_LINK", "DECAY_LINK", "COVERED_LOOP_ALWAYS",
           "covered_loop_always",
           "decay_scope_note"]

_SOURCE = "certify_scenario"
#: Relative margin on V_bar (makes "V never reaches V_bar" strict).
LEVEL_MARGIN = 1e-6
#: Each new region is the last sublevel box (or region) widened by this fraction.
REGION_GROWTH = 0.05
#: The first region is the sampled guess of the sublevel box widened by this fraction (the proven
#: constants are a little worse than the sampled ones, so the guess alone is usually too small).
FIRST_GROWTH = 0.15
#: Relative gap at which the proofs of m_bar, m_low and xi_chi stop: the chain needs m_low > 0 and
#: uses m_bar only through eps^2 m_bar, so a loose but valid bound costs little.
CONSTANT_GAP = 0.5
#: Violation reported for a link that cannot be evaluated at all (Optuna needs a finite number).
UNBOUNDED_VIOLATION = 1e6
#: The name of the sampled-data link (:mod:`.sampled`).
SAMPLED_LINK = "sampled-data tube over [0, duration]"
#: The name of the decay link (:mod:`.decay`): the sampled-data loop's tube for every t >= 0.
DECAY_LINK = "sampled-data tube for every t >= 0"
#: The fixed point of the sampled-data links stops raising the tube's level when the ratio of the link's level
#: to the tube's did not fall below this fraction of the previous iteration's: the bounds the link rests on grow
#: about as fast as the tube, so no level closes within the iterations.
SAMPLED_GIVE_UP = 0.95
#: A step of the sampled-data fixed point raises the level at most this many times the link's own level (the
#: secant's estimate of the fixed point is a guess; the next iteration proves or refutes it).
SAMPLED_JUMP = 4.0
#: The loop every certificate of :func:`certify_scenario` is about (docs/certify.md, "What the certificate
#: covers"); :func:`covered_loop` adds the scenario's period and duration.
COVERED_LOOP = ("the sampled-data closed loop the simulator runs: the law (17) read at every control period T_c from "
                "exact q and q', its command held by a zero-order hold, the estimate updated and clipped once a "
                "period, an ideal actuator (no lag, no rate limit, no fault; the clip at the limit and the end-stops "
                "proven never to act), the analytic plant with the scenario's masses as an exact ODE between samples, "
                "from rest at q0 towards the set point q_d, over the scenario's duration")
#: The loop the chain proves without the sampled-data link (the law applied at every instant): kept for comparison.
CONTINUOUS_LOOP = ("the continuous-time closed loop (23): the law applied at every instant to exact q and q', an ideal "
                   "actuator (no lag, no rate limit, no fault; the clip and the end-stops proven never to act), the "
                   "analytic plant with the scenario's masses, from rest at q0 towards the set point q_d")


#: The loop a certificate whose decay link holds is about (:mod:`.decay`): :data:`COVERED_LOOP` for every t >= 0.
COVERED_LOOP_ALWAYS = COVERED_LOOP.replace("over the scenario's duration", "for every t >= 0")


def covered_loop(control_period: float, duration: float) -> str:
    """:data:`COVERED_LOOP` at the scenario's ``control_period`` and ``duration`` [s]."""
    return f"{COVERED_LOOP} (T_c = {control_period * 1e3:g} ms, t in [0, {duration:g}] s)"


def covered_loop_always(control_period: float) -> str:
    """:data:`COVERED_LOOP_ALWAYS` at the scenario's ``control_period`` [s]: the decay link held."""
    return f"{COVERED_LOOP_ALWAYS} (T_c = {control_period * 1e3:g} ms, every t >= 0)"


def decay_scope_note(control_period: float) -> str:
    """What a certificate of the sampled-data loop at ``control_period`` [s] for every t >= 0 does not claim."""
    return (f"convergence to q_d is not claimed (a tube for every t >= 0: the motion ends below the ultimate level; "
            f"with alpha < 1 no sampled loop converges); the RK4 substeps between samples are numerics, the proof "
            f"(T_c = {control_period * 1e3:g} ms) is about the exact ODE between samples")


def sampled_loop_note(control_period: float) -> str:
    """What a proof of the continuous-time loop (23) alone (Theorem 1, a path without the sampled-data
    link) says of the loop the simulator runs at ``control_period`` [s]: nothing proven."""
    return (f"the sampled loop the simulator runs (zero-order hold at T_c = {control_period * 1e3:g} ms) is not "
            "certified: simulation checks it only")


def sampled_scope_note(control_period: float, duration: float) -> str:
    """What a certificate of the sampled-data loop at ``control_period`` over [0, ``duration``] [s] does not claim."""
    return (f"nothing is claimed after t = {duration:g} s (the certificate is a tube over [0, duration], not "
            f"convergence: with alpha < 1 no sampled loop converges); the RK4 substeps between samples are numerics, the proof "
            f"(T_c = {control_period * 1e3:g} ms) is about the exact ODE between samples")


@dataclass(frozen=True)
class Uncovered:
    """One way a scenario's loop differs from :data:`COVERED_LOOP`: the scenario key, its value, why."""

    field: str
    value: object
    reason: str


def loop_assumptions(scenario: Scenario, tracking: bool = False) -> list[Uncovered]:
    """Every way ``scenario``'s closed loop differs from :data:`COVERED_LOOP` ([] if none).

    With ``tracking`` (the tracking chain, :mod:`.tracking`), a moving reference is covered when its
    derivatives have proven bounds (:func:`.reference.reference_bounds`), and refused with the reason when not.

    The sampling is not listed: the chain's sampled-data link covers the zero-order hold at the
    scenario's control period (:mod:`.sampled`). What is listed
    changes the loop's equations themselves (another sensor, actuator or plant, another start or
    target), so a certificate of (23) would say nothing about it. End-stops are not listed either:
    the chain proves the legs stay inside them (link "legs inside their stroke").
    """
    sc, out = scenario, []
    noisy = bool(np.any(sc.noise_q > 0) or np.any(sc.noise_qdot > 0))
    if noisy and sc.noise_distribution != "uniform":
        out.append(Uncovered("sensor.noise_distribution", sc.noise_distribution,
                             f"sensor.noise_distribution = {sc.noise_distribution!r} with noise_q, noise_qdot > 0: "
                             "Gaussian noise has no bound, so no force or tube bound holds for every sample; "
                             "a bounded noise is covered: noise_distribution = 'uniform' (amplitudes noise_q, noise_qdot)"))
    if np.any(sc.bias_q != 0) or np.any(sc.bias_qdot != 0) or sc.stale_periods > 0 or sc.measure != "pose":
        out.append(Uncovered("sensor", {"measure": sc.measure, "stale_periods": sc.stale_periods},
                             "the sensor is not exact apart from bounded noise (a bias, stale samples or leg "
                             "measurement): the proofs assume q and q' measured exactly up to uniform noise"))
    if sc.actuator_faults:
        out.append(Uncovered("actuator_fault", len(sc.actuator_faults), "the scenario has actuator faults"))
    if sc.actuator_bandwidth is not None:
        out.append(Uncovered("actuator.bandwidth", sc.actuator_bandwidth,
                             f"actuator.bandwidth = {sc.actuator_bandwidth:g} Hz: the delivered force lags the commanded "
                             "one, and the proofs assume an ideal actuator"))
    if np.isfinite(sc.rate_limit):
        out.append(Uncovered("actuator.rate_limit", sc.rate_limit,
                             f"actuator.rate_limit = {sc.rate_limit:g} N/s: the delivered force's rate is limited, and "
                             "the proofs assume an ideal actuator"))
    if sc.leg_speed_limit is not None:
        out.append(Uncovered("actuator.leg_speed_limit", sc.leg_speed_limit,
                             f"the legs' speed limit {sc.leg_speed_limit:g} m/s stops a run whose legs move faster, and "
                             "the chain does not prove the legs' speeds under it: remove it to certify the loop "
                             "without it (a run then shows its legs' speeds)"))
    if sc.engine != "analytic":
        out.append(Uncovered("plant.engine", sc.engine,
                             f"plant.engine = {sc.engine!r}: the proofs are about the analytic plant "
                             "(stewart.dynamics); certify with engine = 'analytic', the other plant is checked by "
                             "simulation only"))
    if np.any(sc.qdot0 != 0) and not (tracking and sc.tracking):  # along a reference V(0) takes e'(0) = q'(0) - q_d'(0)
        out.append(Uncovered("task.qdot0", np.asarray(sc.qdot0).tolist(),
                             f"task.qdot0 = {np.asarray(sc.qdot0).tolist()}: the chain bounds V(0) for a start at rest "
                             "(q'(0) = 0) only"))
    if tracking and sc.tracking:
        unbounded = _reference_unbounded(sc)
        if unbounded:
            out.append(Uncovered("task.reference", sc.reference_description.get("type"), unbounded))
    elif getattr(sc, "reference", None) is not None:
        out.append(Uncovered("task.reference", sc.reference_description.get("type"),
                             "the scenario tracks a reference: the proofs hold a set point (q_d constant)"))
    if not (np.array_equal(sc.model.base_points, sc.plant.base_points)
            and np.array_equal(sc.model.top_points, sc.plant.top_points)):
        out.append(Uncovered("plant", sc.plant.name, "the controller's model and the plant differ in geometry"))
    model_com, plant_com = sc.model.body.com, sc.plant.body.com
    if not np.array_equal(model_com, plant_com):
        out.append(Uncovered("plant.payload", plant_com.tolist(),
                             f"the moving body's centre of mass differs between the controller's model {model_com.tolist()} m "
                             f"and the plant {plant_com.tolist()} m: the gravity regressor Y(q) holds the model's, so the "
                             "plant's weight is not Y(q) phi for any masses phi"))
    payload, com = sc.plant.payload, sc.plant.body.com
    if sc.m_top_range is not None and (payload is not None or np.any(com != 0)):
        # the chain's range rests on M(q; m) = M(q; m_lo) + (m - m_lo) blockdiag(I_3, 0), dM/dq and C independent of
        # m: exact for a top alone with its centre of mass at the frame's origin, and for nothing else
        what = (f"a payload ({payload.mass:g} kg at {payload.com.tolist()} m), whose inertia and centre of mass move "
                "with its mass" if payload is not None else
                f"a centre of mass at {com.tolist()} m, off the frame's origin, whose point mass m J_c^T J_c moves with m")
        out.append(Uncovered("plant.m_top_range", list(sc.m_top_range),
                             f"plant.m_top_range on a platform with {what}: the chain covers a range of the top's mass "
                             "alone, with its centre of mass at the frame's origin (M's and C's dependence on the mass is "
                             "then blockdiag(I_3, 0) and nothing else); certify at the payload's mass (no range)"))
    return out


def _reference_unbounded(scenario: Scenario) -> str:
    """Why the tracking chain cannot take ``scenario``'s reference ("" if it can): a type that declares no proven
    bounds of its derivatives (``Reference.derivative_bounds``), or whose declared bounds are malformed."""
    from .reference import reference_bounds
    try:
        reference_bounds(scenario.reference, 0.0, float(scenario.duration), order=2)
    except ValidationError as err:
        return (f"the reference's derivatives have no proven bounds ({err.allowed}): the tracking chain needs proven "
                "bounds of q_d, q_d' and q_d'' over [0, duration]")
    except TypeError as err:
        return f"the reference's declared derivative bounds are malformed: {err}"
    return ""


@dataclass(frozen=True)
class Link:
    """One inequality of the chain: ``holds``, a dimensionless ``violation`` (<= 0 iff it holds) and a sentence."""

    name: str
    holds: bool
    violation: float
    text: str

    def to_dict(self) -> dict:
        v = float(self.violation)
        return {"name": self.name, "holds": bool(self.holds), "violation": v if np.isfinite(v) else None,
                "text": self.text}


@dataclass(frozen=True)
class Envelope:
    """The certified envelope of one controller on one scenario.

    Attributes
    ----------
    controller : str
    certified : bool
        Every link holds: for every motion of :data:`COVERED_LOOP` (the sampled-data loop at
        ``control_period``) from the initial state (any true parameters in the projection bounds that
        the constants were proven for), for t in [0, duration], the pose stays in
        ``q_d + [-radius, radius]`` and ``|tau_i| <= force_bound``. Nothing is claimed after duration.
    links : tuple of Link
        In the order of the chain.
    region : (lower, upper)
        The region R over which the constants are proven [m, rad].
    radius : ndarray, shape (6,)
        Half-widths of the sublevel box around q_d [m, rad] (``inf`` if not reached).
    speed : ndarray, shape (6,)
        Proven speed bounds on the sublevel set [m/s, rad/s].
    V0, V_bar : float
        Upper bounds of V(0) and the level V stays below [J].
    m_bar, m_low, xi_chi : float
        The proven constants over R; ``xi_chi`` is NaN when it was not computed (eps = 0 needs
        none; without a proven m_low > 0 it is not tried).
    force : Certificate or None
        The force certificate over the sublevel box, with the effective gains.
    force_limit : float [N]
    theorem1 : list of dict or None
        Theorem 1's conditions over R, decided rigorously (:func:`.theorem.theorem1_certified`),
        reported beside the chain (the chain does not rest on them: docs/certify.md says why).
    iterations : int
    seconds : float
    control_period : float [s]
        The scenario's sampling period, the one the sampled-data link is proven at.
    duration : float [s]
        The end of the interval [0, duration] the certificate is about.
    sampled : SampledLevel or None
        The sampled-data link's numbers on the last tube tried (None when the chain stopped before it,
        or on a path that does not evaluate it: :class:`~.design_region.DesignRegion`).
    continuous_certified : bool
        Every link but the sampled-data one holds: the continuous-time loop (23) (:data:`CONTINUOUS_LOOP`)
        stays in the box for all time; reported for comparison.
    largest_period : float [s]
        The largest control period found for which the last tube's chain closes (NaN: none tried closes,
        or the chain stopped before the sampled-data link); :func:`.sampled.largest_period`.
    period_resolution : float
        Relative resolution of that search: the next period tried, ``largest_period (1 + resolution)``,
        does not close (``inf``: the search's doublings never failed; NaN: no search).
    tube : TubeConstants or None
        The proven constants of the last tube whose continuous links held (the search's input).
    decay : DecayLevel or None
        The decay link's numbers (:mod:`.decay`) on the last tube tried: where it holds (``always``) the
        certificate covers every t >= 0, not only [0, duration]; None where it was not evaluated.
    """

    controller: str
    certified: bool
    links: tuple
    region: tuple
    radius: np.ndarray
    speed: np.ndarray
    V0: float
    V_bar: float
    m_bar: float
    m_low: float
    xi_chi: float
    force: Certificate | None
    force_limit: float
    qd: np.ndarray
    theorem1: list | None = None
    iterations: int = 1
    seconds: float = 0.0
    control_period: float = float("nan")
    duration: float = float("nan")
    sampled: SampledLevel | None = None
    continuous_certified: bool = False
    largest_period: float = float("nan")
    period_resolution: float = float("nan")
    tube: TubeConstants | None = None
    m_top_range: tuple | None = None
    #: Along a reference (:func:`.tracking.certify_tracking`): the path's windows and their proven numbers
    #: (a :class:`~.tracking.TrackingPath`); None for a set point. ``radius`` then bounds ``|q_i(t) - q_d,i(t)|``.
    path: object = None
    decay: DecayLevel | None = None
    #: The sensor's uniform noise amplitudes ``(a_q (6,) [m, rad], a_v (6,) [m/s, rad/s])`` the certificate covers;
    #: None for exact measurements.
    noise: tuple | None = None

    @property
    def always(self) -> bool:
        """Certified for every t >= 0: the decay link (:data:`DECAY_LINK`) is the sampled-data link that held."""
        return self.certified and any(link.name == DECAY_LINK and link.holds for link in self.links)

    @property
    def noise_clause(self) -> str:
        """What the certificate covers of the sensor: ``""`` for exact measurements, or measurements within
        ``+-a`` of the true state (uniform noise of amplitudes ``noise``)."""
        if self.noise is None:
            return ""
        a_q, a_v = (np.asarray(a, float).tolist() for a in self.noise)
        return (f", with measurements within +-a of the true state (uniform sensor noise, a_q = {a_q} [m, rad], "
                f"a_v = {a_v} [m/s, rad/s])")

    @property
    def payload_clause(self) -> str:
        """What the certificate covers of the payload: ``""`` for the scenario's exact masses, or every top
        mass of ``plant.m_top_range`` (``m_top_range`` [kg]: Assumption 3 and the constants hold over it)."""
        if self.m_top_range is None:
            return ""
        low, high = self.m_top_range
        return f", for every top mass m_top in [{low:g}, {high:g}] kg (plant.m_top_range)"

    @property
    def force_bound(self) -> float:
        """The proven bound of ``max_i |tau_i|`` over the envelope [N] (``inf`` without one)."""
        return float(np.max(self.force.upper)) if self.force is not None else float("inf")

    @property
    def violation(self) -> float:
        """The largest violation of any link (<= 0 iff certified); finite."""
        return float(min(max(link.violation for link in self.links), UNBOUNDED_VIOLATION))

    @property
    def failed_link(self) -> Link | None:
        """The first link of the chain that does not hold."""
        return next((link for link in self.links if not link.holds), None)

    @property
    def sampled_loop(self) -> str:
        """What a certificate of the sampled-data loop does not claim (:func:`sampled_scope_note`); on a path
        without the sampled-data link (``sampled`` None), that the sampled loop is not certified
        (:func:`sampled_loop_note`)."""
        if self.sampled is None:
            return sampled_loop_note(self.control_period)
        if self.always:
            return decay_scope_note(self.control_period)
        return sampled_scope_note(self.control_period, self.duration)

    @property
    def verdict(self) -> str:
        """One sentence: what is proven, for which loop, and what is not; or the first link that fails."""
        r = np.round(self.radius, 6).tolist()
        if self.always:
            return (f"certified for the sampled-data loop at T_c = {self.control_period * 1e3:g} ms for every t >= 0: "
                    f"|tau_i| <= {self.force_bound:.6g} N < limit {self.force_limit:.6g} N for every motion of that loop "
                    f"from this initial state{self.payload_clause}{self.noise_clause}, and the pose stays in "
                    f"R = q_d +- {r} [m, rad]; "
                    f"{self.sampled_loop}")
        if self.certified and self.sampled is not None:
            # along a reference (path) the tube is around q_d(t): the tracking error is what stays bounded
            stays = (f"the tracking error stays in |q_i(t) - q_d,i(t)| <= {r}" if self.path is not None
                     else f"the pose stays in R = q_d +- {r}")
            return (f"certified for the sampled-data loop at T_c = {self.control_period * 1e3:g} ms over t in "
                    f"[0, {self.duration:g}] s: |tau_i| <= {self.force_bound:.6g} N < limit {self.force_limit:.6g} N "
                    f"for every motion of that loop from this initial state{self.payload_clause}{self.noise_clause}, and {stays} "
                    f"[m, rad]; {self.sampled_loop}")
        if self.certified:
            return (f"certified for the continuous-time closed loop (23): |tau_i| <= {self.force_bound:.6g} N < limit "
                    f"{self.force_limit:.6g} N for every motion of that loop from this initial state{self.payload_clause}, "
                    "and the pose "
                    f"stays in R = q_d +- {r} [m, rad]; {self.sampled_loop}")
        link = self.failed_link
        text = f"not certified: {link.name}: {link.text}"
        if self.continuous_certified and self.path is not None:
            text += (f" (the continuous-time closed loop (23) alone is certified along the reference over t in "
                     f"[0, {self.duration:g}] s: |tau_i| <= {self.force_bound:.6g} N, and the tracking error stays in "
                     f"|q_i(t) - q_d,i(t)| <= {r} [m, rad])")
        elif self.continuous_certified:
            text += (f" (the continuous-time closed loop (23) alone is certified: |tau_i| <= {self.force_bound:.6g} N, "
                     f"R = q_d +- {r} [m, rad])")
        return text

    def _covers(self) -> str:
        """The loop a certified envelope is about, with its period, interval and payload; along a reference
        (``path``) the law reads q_d(t_k), q_d'(t_k) and the feedforward at each sample instead of a set point."""
        text = (covered_loop_always(self.control_period) if self.always
                else covered_loop(self.control_period, self.duration) if self.sampled is not None
                else CONTINUOUS_LOOP) + self.payload_clause
        if self.noise is not None:  # the law reads noisy samples: say so where the loop says "exact"
            a_q, a_v = (np.asarray(a, float).tolist() for a in self.noise)
            text = text.replace("exact q and q'", f"measurements of q and q' within +-a of the true state (uniform "
                                f"sensor noise, a_q = {a_q} [m, rad], a_v = {a_v} [m/s, rad/s])")
        if self.path is not None:
            text = text.replace("towards the set point q_d", "along the reference q_d(t) (q_d, q_d' and the feedforward "
                                "read at each sample and held with the command)")
        return text

    def to_dict(self) -> dict:
        fin = lambda a: [float(x) if np.isfinite(x) else None for x in np.asarray(a, float)]  # noqa: E731
        return {"controller": self.controller, "certified": self.certified, "verdict": self.verdict,
                "links": [link.to_dict() for link in self.links],
                "region": {"lower": fin(self.region[0]), "upper": fin(self.region[1])},
                "qd": fin(self.qd), "radius": fin(self.radius), "speed": fin(self.speed),
                "V0": self.V0, "V_bar": self.V_bar, "m_bar": self.m_bar, "m_low": self.m_low,
                "xi_chi": self.xi_chi if np.isfinite(self.xi_chi) else None,
                "force_bound": self.force_bound if np.isfinite(self.force_bound) else None,
                "force_limit": self.force_limit, "theorem1": self.theorem1, "iterations": self.iterations,
                "seconds": self.seconds,
                "control_period": self.control_period if np.isfinite(self.control_period) else None,
                "duration": self.duration if np.isfinite(self.duration) else None,
                "covers": self._covers() if self.certified else None,
                "m_top_range": list(self.m_top_range) if self.m_top_range is not None else None,
                # the uniform sensor noise the proofs take in (None: exact measurements)
                "noise": None if self.noise is None else {"q": fin(self.noise[0]), "qdot": fin(self.noise[1])},
                "not_covered": [self.sampled_loop] + [link.text for link in self.links if link.name == "assumptions"],
                "continuous_certified": self.continuous_certified,
                "sampled": self.sampled.to_dict() if self.sampled is not None else None,
                "decay": self.decay.to_dict() if self.decay is not None else None,
                "largest_period": self.largest_period if np.isfinite(self.largest_period) else None,
                "period_resolution": self.period_resolution if np.isfinite(self.period_resolution) else None,
                "path": self.path.to_dict() if self.path is not None else None}


def _link(name: str, violation: float, text: str) -> Link:
    v = float(violation) if not np.isnan(violation) else np.inf
    return Link(name, bool(v <= 0), v, text)


def _strict(ratio: float) -> float:
    """The violation of a strict inequality ``x < y`` from ``ratio = x / y - 1``: equality fails it."""
    return ratio if ratio < 0 else max(ratio, 1e-12)


@dataclass(frozen=True)
class _Problem:
    """What the chain needs from the scenario and the controller."""

    name: str
    gains: BoundedGains  #: the bound gains (tpd: phi = the model's masses)
    q0: np.ndarray
    qd: np.ndarray
    phi_tilde0: np.ndarray
    windows: tuple  #: (start, stop, force (6,)) of each disturbance
    limit: float
    model: object = field(repr=False)
    plant: object = field(repr=False)
    stroke: tuple | None = None  #: the end-stops the run enforces [m] (the scenario's stroke)
    control_period: float = float("nan")  #: [s]
    duration: float = float("nan")  #: [s]
    #: ``plant.m_top_range`` [kg], or None: the plant's masses exact. With a range, ``plant`` is the plant at its
    #: lightest end: M grows with the top's mass in the Loewner order, so ``f^T M^-1 f`` (the disturbance's
    #: speed) is largest there, and every other use of ``plant`` (J, Y, dM/dq) does not depend on that mass.
    m_top_range: tuple | None = None
    #: The sensor's uniform noise amplitudes on q and q' (6,) each [m, rad], [m/s, rad/s]; zeros: exact.
    noise_q: np.ndarray = field(default_factory=lambda: np.zeros(6))
    noise_qdot: np.ndarray = field(default_factory=lambda: np.zeros(6))
    #: q'(0) [m/s, rad/s]: zeros for a set point (the chain covers a start at rest there); along a reference,
    #: the start's e'(0) = q'(0) - q_d'(0) enters V(0)
    qdot0: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def end_plants(self) -> tuple:
        """The plants at the two ends of ``m_top_range`` (the lightest first), or ``(plant,)`` without one: a
        constant that is concave or convex in the top's mass (M's eigenvalues, xi_chi) is bounded by them."""
        if self.m_top_range is None:
            return (self.plant,)
        return tuple(self.plant.with_masses(m_top=m) for m in sorted(set(self.m_top_range)))


def scenario_assumptions(scenario: Scenario, name: str, tracking: bool = False) -> tuple[_Problem, list[str]]:
    """The chain's inputs for controller ``name``, and every assumption of the chain the scenario breaks.

    The chain assumes exact measurements (Assumption 1), a set point held from rest (Assumption 2),
    true parameters inside the projection bounds (Assumption 3), ideal and healthy actuators, the
    analytic plant, and a model with the plant's geometry (:func:`loop_assumptions`); a non-adapted
    parameter must equal the plant's (its gravity error would be a persistent force).

    With ``plant.m_top_range`` the true parameters are ``phi(m) = [m, m_lower, m_upper]`` for every top
    mass m of the range: phi is affine in m and the projection box is convex, so Assumption 3 holds over
    the range iff it holds at both ends, which are checked; the initial estimation error ``phi~(0)``
    takes, per component, the larger magnitude of the two ends (each term of V(0) is a square).
    """
    if not isinstance(scenario, Scenario):
        raise ValidationError("scenario", type(scenario).__name__, "a Scenario (stewart.load_scenario)", _SOURCE)
    spec = scenario.controller(name)
    if not lookup(spec.type).certifiable:
        raise ValidationError("controller", name, f"a controller of a certifiable type of the bounded family (17) "
                              f"({', '.join(family('certifiable'))}, or a plug-in that declares it); "
                              f"{name!r} is of type {spec.type!r}", scenario.source)
    ctrl = build_controller(spec)
    gains = ctrl.bound_gains(scenario.model)
    broken = [u.reason for u in loop_assumptions(scenario, tracking=tracking)]
    adapted = gains.Gamma > 0
    payload = scenario.m_top_range
    ends = (scenario.plant,) if payload is None else tuple(scenario.plant.with_masses(m_top=m) for m in payload)
    tildes = []
    for plant in ends:
        phi_true = np.asarray(plant.phi, float)
        which = "the plant's masses" if payload is None else \
            f"at m_top = {plant.body.mass:g} kg (an end of plant.m_top_range {list(payload)}), the plant's masses"
        outside = adapted & ((phi_true < gains.phi_min) | (phi_true > gains.phi_max))
        if np.any(outside):
            broken.append(f"{which} {phi_true.tolist()} are outside the projection bounds "
                          f"[{gains.phi_min.tolist()}, {gains.phi_max.tolist()}] (Assumption 3)")
        fixed = ~adapted & (gains.phi0 != phi_true)
        if np.any(fixed):
            broken.append(f"the non-adapted masses {gains.phi0[fixed].tolist()} differ from the plant's "
                          f"{phi_true[fixed].tolist()}" + ("" if payload is None else f" at m_top = {plant.body.mass:g} kg")
                          + ": their gravity error is a persistent force")
        tildes.append(np.where(adapted, gains.phi0 - phi_true, 0.0))
    windows = tuple((d.start, d.stop, np.asarray(d.force, float)) for d in scenario.disturbances)
    tildes = np.array(tildes)
    phi_tilde0 = tildes[np.argmax(np.abs(tildes), axis=0), np.arange(3)]  # per component, the worse end
    amplitudes = (np.zeros(6), np.zeros(6))
    if scenario.noise_distribution == "uniform":
        # bounded: certify_scenario proves the force over the measured box and passes the law's and the update's
        # errors from the noise (stewart.certify.noise) to the sampled-data links
        amplitudes = (np.asarray(scenario.noise_q, float), np.asarray(scenario.noise_qdot, float))
    plant = min(ends, key=lambda p: p.body.mass)
    return _Problem(name, gains, scenario.q0, scenario.qd, phi_tilde0, windows, float(scenario.force_limit),
                    scenario.model, plant, scenario.stroke, float(scenario.control_period),
                    float(scenario.duration), payload, *amplitudes, np.asarray(scenario.qdot0, float)), broken


def _chain(pb: _Problem, region, m_bar: float, m_low: float, xi: float, speeds, force_fn, legs_fn,
           complete: bool = False, level: float | None = None):
    """One pass of the chain over region R with its proven constants. Returns the links and the
    numbers. The force and the legs are evaluated only when the pose part of the chain holds, or,
    with ``complete`` (cheap force functions: a search wants every link's violation), whenever the
    radius is finite, over the part of the sublevel box inside R. ``level`` (optional) raises the
    tube's level V_bar to it (the sampled-data loop's tube is a larger sublevel set)."""
    g, (lo, hi) = pb.gains, region
    w = np.minimum(pb.qd - lo, hi - pb.qd)
    links = []
    nums = {"radius": np.full(6, np.inf), "speed": np.full(6, np.inf), "V0": float("inf"), "V_bar": float("inf"),
            "force": None}
    if not (np.isfinite(m_bar) and m_low > 0):
        links.append(_link("mass", UNBOUNDED_VIOLATION, f"M is not proven positive definite and bounded over R "
                           f"(m_low = {m_low:.6g}, m_bar = {m_bar:.6g}): R may be too wide for the enclosure"))
        return links, nums
    links.append(_link("mass", -1.0, f"m_low = {m_low:.6g} > 0 and m_bar = {m_bar:.6g} proven over R"))
    c1 = condition1_margin(g, m_bar)
    links.append(_link("condition 1 (per axis)", float(c1.max() - 1.0),
                       f"max_i eps^2 m_bar KP1_i / LP1_i = {c1.max():.6g} (must be <= 1)"))
    if not links[-1].holds:
        return links, nums
    V0 = lyapunov_start_upper(g, pb.q0 - pb.qd, pb.phi_tilde0)
    growth = disturbance_growth([(a, b, s) for (a, b, _), s in zip(pb.windows, speeds)])
    V_bar = sublevel_value(V0, growth, LEVEL_MARGIN)
    if level is not None and level > ball_upper(V_bar):
        V_bar = arb(float(level))
    r = sublevel_radius(g, m_bar, V_bar)
    v = speed_bound(g, V_bar, m_low, r)
    nums.update(radius=r, speed=v, V0=ball_upper(V0), V_bar=ball_upper(V_bar))
    # with sensor noise the law reads poses up to a_q outside the sublevel box: that measured box must lie in R too,
    # where the force link's enclosures (and DesignRegion's) are proven
    noisy = bool(np.any(pb.noise_q > 0) or np.any(pb.noise_qdot > 0))
    inside = float(np.max((r + pb.noise_q) / w) - 1.0) if np.all(w > 0) else float("inf")
    measured = f" widened by the sensor noise a_q = {pb.noise_q.tolist()}" if noisy else ""
    links.append(_link("sublevel box inside R", _strict(inside),
                       f"V(0) <= {ball_upper(V0):.6g} J, V stays below {ball_upper(V_bar):.6g} J; "
                       f"the sublevel box q_d +- "
                       f"{np.round(r, 6).tolist()}{measured} must lie strictly inside R = q_d +- {np.round(w, 6).tolist()}"))
    if g.epsilon > 0:
        dm = dissipation_margin(g, xi, v)
        scale = g.epsilon * xi if g.epsilon * xi > 0 else 1.0
        links.append(_link("V' <= 0 on the sublevel set", float(np.max(-dm / scale)),
                           f"min_i [min(h_i(KD_i), h_i(g_i)) - eps xi_chi] = {dm.min():.6g} (must be >= 0; "
                           f"xi_chi = {xi:.6g}, speeds <= {np.round(v, 6).tolist()})"))
    else:
        links.append(_link("V' <= 0 on the sublevel set", -1.0, "eps = 0: V' = -q'^T LD Tanh(KD q') <= 0"))
    if not (all(link.holds for link in links) or (complete and np.all(np.isfinite(r)))):
        return links, nums
    box = (np.maximum(pb.qd - r, lo), np.minimum(pb.qd + r, hi))
    ok, text = legs_fn(*box)
    links.append(_link("legs inside their stroke", -1.0 if ok else 1.0, text))
    if noisy:
        # the law reads q + n_q, q' + n_v: its command is bounded over the measured box, each saturated term at
        # r + a_q and v + a_v (docs/certify.md, "Bounded sensor noise")
        cert = force_fn(*noisy_box(*box, pb.noise_q), effective_gains(g, r + pb.noise_q, v + pb.noise_qdot))
    else:
        cert = force_fn(*box, effective_gains(g, r, v))
    nums["force"] = cert
    top = float(np.max(cert.upper))
    if not np.isfinite(top):
        text = "the sublevel box may hold a singular pose: the force bound is unbounded"
        links.append(_link("force under the limit", UNBOUNDED_VIOLATION, text))
    else:
        links.append(_link("force under the limit", _strict(top / pb.limit - 1.0),
                           f"proven |tau_i| <= {top:.6g} N over the sublevel box (a pose there reaches "
                           f"{float(np.max(cert.lower)):.6g} N); limit {pb.limit:.6g} N"))
    return links, nums


def _continuous_holds(links) -> bool:
    """Every link of the continuous-time chain holds (the force link is its last)."""
    cont = [link for link in links if link.name not in (SAMPLED_LINK, DECAY_LINK)]
    return bool(cont) and all(link.holds for link in cont) and cont[-1].name == "force under the limit"


def _envelope(pb, region, links, nums, consts, iterations, seconds, theorem1=None, sampled=None,
              period=(float("nan"), float("nan")), tube=None, decay=None) -> Envelope:
    continuous = _continuous_holds(links)
    # a path that evaluates the sampled-data link (sampled given) is certified only when it holds too
    certified = continuous and all(link.holds for link in links) and (
        sampled is None or any(link.name in (SAMPLED_LINK, DECAY_LINK) for link in links))
    return Envelope(pb.name, certified, tuple(links), (np.asarray(region[0], float), np.asarray(region[1], float)),
                    np.asarray(nums["radius"], float), np.asarray(nums["speed"], float), float(nums["V0"]),
                    float(nums["V_bar"]), float(consts[0]), float(consts[1]), float(consts[2]), nums["force"],
                    pb.limit, np.asarray(pb.qd, float), theorem1, int(iterations), float(seconds),
                    float(pb.control_period), float(pb.duration), sampled, continuous, float(period[0]),
                    float(period[1]), tube, pb.m_top_range, decay=decay,
                    noise=(pb.noise_q, pb.noise_qdot) if np.any(pb.noise_q > 0) or np.any(pb.noise_qdot > 0) else None)


def _initial_halfwidth(pb: _Problem) -> np.ndarray:
    """A first guess of the sublevel box, from sampled constants (no proof rests on it)."""
    lo, hi = default_region(pb.q0, pb.qd)
    m = mass_bounds(pb.plant, lo, hi, samples=200, seed=0)
    J = jacobian(pb.model, pb.qd)
    Minv = np.linalg.inv(mass_matrix(pb.plant, pb.qd))
    speeds = [(a, b, float(np.sqrt((J.T @ f) @ Minv @ (J.T @ f)))) for a, b, f in pb.windows]
    V_bar = sublevel_value(lyapunov_start_upper(pb.gains, pb.q0 - pb.qd, pb.phi_tilde0),
                           disturbance_growth(speeds), LEVEL_MARGIN)
    if np.max(condition1_margin(pb.gains, m["m_bar"])) > 1:
        return np.maximum(np.abs(pb.q0 - pb.qd), 1e-3)
    return np.maximum(sublevel_radius(pb.gains, m["m_bar"], V_bar), 1e-6)


def raised_level(history: list[tuple[float, float]], overshoot: float = math.nan, sum_level: float = math.nan
                 ) -> float | None:
    """The next tube level of the sampled-data fixed point, or None to stop.

    Parameters
    ----------
    history : list of (level, link_level)
        Each iteration so far whose continuous-time chain held: the tube's level ``V_c`` [J] and the better
        sampled-data link's level on that tube [J], oldest first; the last one did not close.

    overshoot : float
        The decay link's :attr:`~.decay.DecayLevel.overshoot` on the last tube (NaN: not computed).
    sum_level : float
        The last tube's level of the link over [0, duration], ``V_s`` [J] (NaN: not computed).

    Returns
    -------
    float or None
        The link's level, or the secant's estimate of the level where the two meet (the link's level as an
        affine function of the tube's, through the last two iterations) when that is larger, capped at
        :data:`SAMPLED_JUMP` times the link's level, plus :data:`REGION_GROWTH`; None when the link's level is
        not finite, or when its ratio to the tube's level did not fall to :data:`SAMPLED_GIVE_UP` of the
        previous ratio (the bounds grow about as fast as the tube: no fixed point within reach), or when the decay
        link's update overshoot is 1 or more (its tube-wide bound closes on no tube) and ``V_s`` exceeds the tube's
        level :data:`SAMPLED_JUMP` times (a sum over the run that the wider tubes only raise).

    Notes
    -----
    Every level tried is proven or refuted by the next iteration's own chain, so the rule only decides how
    fast the iteration moves, never what is certified. From a continuous-time tube that is far smaller than
    the hold's error (a loop that tracks almost exactly), the first step is a jump of any size.
    """
    level, link = history[-1]
    if not math.isfinite(link) or link <= 0 or (overshoot >= 1.0 and not sum_level <= SAMPLED_JUMP * level):
        return None
    target = link
    if len(history) >= 2:
        level0, link0 = history[-2]
        if link / level > SAMPLED_GIVE_UP * (link0 / level0):
            return None
        slope = (link - link0) / (level - level0) if level != level0 else math.nan
        if 0.0 <= slope < 1.0:
            target = min(max(link, (link - slope * level) / (1.0 - slope)), SAMPLED_JUMP * link)
    return target * (1 + REGION_GROWTH)


def certify_scenario(scenario: Scenario, controller: str, max_iterations: int = 6, rel_gap: float = 0.05,
                     max_leaves: int = 512, mass_leaves: int = 60, xi_leaves: int = 60,
                     theorem: bool = True, max_windows: int | None = None, workers: int = 1) -> Envelope:
    """The certified envelope of ``controller`` on ``scenario`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
    controller : str
        A controller of the scenario, of the bounded family (tcac, ac, tpd).
    max_iterations : int
        Regions tried before the fixed point is given up.
    rel_gap, max_leaves : float, int
        Budget of the force certificate over the sublevel box (:func:`.force_bound`).
    mass_leaves, xi_leaves : int
        Leaf budgets of the proven m_bar, m_low and xi_chi over each region.
    theorem : bool
        Also decide Theorem 1's conditions over the final region (reported, not used by the chain).
    max_windows : int, optional
        Along a reference: the most windows of time the path is cut into (default
        :data:`stewart.certify.tracking.MAX_WINDOWS`); more windows give tighter constants over a long or fast
        path, at a cost in proportion.
    workers : int
        Along a reference: processes that prove the windows' constants (the same envelope for any number).

    Returns
    -------
    Envelope
        ``certified``, ``verdict``, the region, the constants and every link.

    Raises
    ------
    ValidationError
        For a controller outside the bounded family or bad budgets.
    """
    t0 = time.perf_counter()
    for key, value in (("max_iterations", max_iterations), ("max_leaves", max_leaves), ("mass_leaves", mass_leaves),
                       ("xi_leaves", xi_leaves), ("max_windows", 1 if max_windows is None else max_windows),
                       ("workers", workers)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValidationError(key, value, "an integer >= 1", _SOURCE)
    if isinstance(scenario, Scenario) and scenario.tracking:  # along a reference: the tube of :mod:`.tracking`
        from .tracking import MAX_WINDOWS, certify_tracking
        return certify_tracking(scenario, controller, max_iterations=max_iterations, rel_gap=rel_gap,
                                max_leaves=max_leaves, mass_leaves=mass_leaves, xi_leaves=xi_leaves,
                                max_windows=MAX_WINDOWS if max_windows is None else int(max_windows),
                                workers=workers)
    pb, broken = scenario_assumptions(scenario, controller)
    if broken:
        link = _link("assumptions", UNBOUNDED_VIOLATION, "; ".join(broken))
        nan = (np.full(6, np.nan), np.full(6, np.nan))
        return _envelope(pb, nan, [link], {"radius": np.full(6, np.inf), "speed": np.full(6, np.inf), "V0": np.inf,
                                           "V_bar": np.inf, "force": None},
                         (np.nan, np.nan, np.nan), 0, time.perf_counter() - t0)  # nan: not computed
    w = _initial_halfwidth(pb) * (1 + FIRST_GROWTH)
    legs = lambda lo, hi: legs_within_stroke(pb.plant, lo, hi, stroke=pb.stroke)  # noqa: E731
    bound = lambda lo, hi, g: force_bound(pb.model, lo, hi, g, rel_gap=rel_gap, max_leaves=max_leaves)  # noqa: E731
    level, sampled, closed = None, None, None  # the tube's level; the sampled link; the last tube whose chain held
    decay, kept = None, None  # the decay link (:mod:`.decay`) on the last tube; that tube's chain
    history: list[tuple[float, float]] = []  # (the tube's level, the sampled-data link's) where the chain held
    for it in range(1, int(max_iterations) + 1):
        region = (pb.qd - w, pb.qd + w)
        mass = _proven_mass(pb.plant, region, int(mass_leaves), pb.m_top_range)
        # S of xi_chi is affine in M, hence in the top's mass: rho(sym S) is convex in it, largest at an end
        xi_proof = (max((xi_chi_bound(p, pb.gains, pb.qd, *region, max_leaves=int(xi_leaves), rel_gap=CONSTANT_GAP,
                                      samples=50) for p in pb.end_plants()), key=lambda b: b.xi_chi)
                    if pb.gains.epsilon > 0 and mass.m_low > 0 and np.isfinite(mass.m_bar) else None)
        xi = xi_proof.xi_chi if xi_proof is not None else np.nan  # nan: not computed
        speeds = _disturbance_speeds(pb, region, mass.m_low)
        links, nums = _chain(pb, region, mass.m_bar, mass.m_low, xi, speeds, bound, legs, level=level)
        if _continuous_holds(links):
            tube = _tube_constants(pb, region, nums, mass.m_low, speeds)
            noise = _noise_errors(pb, tube, region)
            sampled = sampled_level(pb.gains, tube, nums["V0"], pb.control_period, pb.duration, *noise)
            decay_of = _decay_fn(pb, tube, mass.m_bar, xi, *noise)
            decay = decay_of(pb.control_period)
            closed = (tube, nums["V0"], decay_of, noise)
            links.append(_sampled_links(sampled, decay))
            kept = (region, links, nums, mass, xi, xi_proof)  # the last tube whose continuous-time chain held
            history.append((sampled.candidate, min(sampled.level, decay.level)))  # the better link's level
            raised = (None if links[-1].holds or it == max_iterations
                      else raised_level(history, decay.overshoot, sampled.level))
            if raised is None:
                break
            # a larger tube: its own constants, and a region that holds its box
            level = raised
            r = sublevel_radius(pb.gains, mass.m_bar, arb(level))
            w = np.maximum(w, (r + pb.noise_q) * (1 + REGION_GROWTH)) if np.all(np.isfinite(r)) else r
            if not np.all(np.isfinite(w)):
                break
            continue
        inside = next((link for link in links if link.name == "sublevel box inside R"), None)
        # a tube raised for the sampled-data links (level) that fails a continuous-time link ends the search: the
        # last tube whose chain held is the certificate's, and a wider region only loosens every constant
        if inside is None or inside.holds or level is not None or it == max_iterations:
            break
        w = np.maximum(w, nums["radius"] + pb.noise_q) * (1 + REGION_GROWTH)  # the measured box too
        if not np.all(np.isfinite(w)):
            break
    if kept is not None and not _continuous_holds(links):
        # a larger tube (raised for the sampled-data links) failed a continuous-time link: the envelope is the
        # last tube whose continuous-time chain held, with its failing sampled-data link, so that the
        # continuous-time verdict proven on it is not lost
        region, links, nums, mass, xi, xi_proof = kept
    period = (np.nan, np.nan)
    if closed is not None:
        period = largest_period(pb.gains, closed[0], closed[1], pb.duration, pb.control_period,
                                also=lambda p: closed[2](p).holds, law_error=closed[3][0], update_error=closed[3][1])
    theorem1 = None
    if theorem and mass.m_low > 0:
        from .conditions import hardest_true_parameters, theorem1_certified
        phi_true = hardest_true_parameters(pb.gains.phi0, pb.plant.phi, pb.m_top_range)  # over the payload range
        theorem1 = theorem1_certified(pb.plant, pb.gains, pb.q0, pb.qd, phi_true=phi_true, region=region,
                                      samples=500, chi_samples=100, mass_leaves=int(mass_leaves),
                                      chi_leaves=int(xi_leaves), mass=mass, xi=xi_proof)  # the chain's, over R
    return _envelope(pb, region, links, nums, (mass.m_bar, mass.m_low, xi), it, time.perf_counter() - t0, theorem1,
                     sampled, period, closed[0] if closed is not None else None, decay)


def _tube_constants(pb: _Problem, region, nums: dict, m_low: float, speeds) -> TubeConstants:
    """The proven bounds the sampled-data links read, over region R and the tube of ``nums`` (one chain pass
    whose continuous links held). J's bounds are the model's (the law's J^-T) and the plant's (its J^T),
    Y's both as well (the law's Y phi_hat, the plant's G): the larger of each is used."""
    lo, hi = region
    Jm, DJm = jacobian_partials(pb.model, lo, hi)
    Jp, DJp = jacobian_partials(pb.plant, lo, hi)
    Ym, DYm = regressor_partials(pb.model, lo, hi)
    Yp, DYp = regressor_partials(pb.plant, lo, hi)
    V_bar = float(nums["V_bar"])
    zeta = ball_upper((2 * arb(V_bar) / arb(float(m_low))).sqrt())
    d = np.max([np.abs(f) for _, _, f in pb.windows], axis=0) if pb.windows else np.zeros(6)
    D = ball_upper(sum(((arb(float(b)) - arb(float(a))) * arb(float(s)) for (a, b, _), s in zip(pb.windows, speeds)),
                       arb(0)))
    return TubeConstants(V_bar, np.asarray(nums["radius"], float), np.asarray(nums["speed"], float), zeta,
                         np.asarray(nums["force"].upper, float), float(m_low), mass_partial_norms(pb.plant, lo, hi, 1),
                         np.maximum(Jm, Jp), np.maximum(DJm, DJp), np.maximum(Ym, Yp), np.maximum(DYm, DYp), d, D)


def _decay_fn(pb: _Problem, tube: TubeConstants, m_bar: float, xi: float, law_error=None, update_error=None):
    """The decay link's level at a control period on ``tube`` (:func:`.decay.decay_level`): its rate, which does
    not depend on the period, proven once. ``V_x(0)`` is V(0) without the estimate's term; the true masses are
    the plant's (none with a payload range: then ``|phi~_c|`` is bounded by the projection box alone).
    ``law_error`` (6,) [N, N m] and ``update_error`` (3,) bound the applied law's and the update's errors from
    bounded sensor noise (:func:`_noise_errors`). The hold error is bounded in the state too (a set point's
    law: :func:`.decay.state_hold_bound`)."""
    V0x = ball_upper(lyapunov_start_upper(pb.gains, pb.q0 - pb.qd, np.zeros(3)))
    rates = decay_rate(pb.gains, m_bar, xi if np.isfinite(xi) else 0.0, tube.radius, tube.speed)
    phi_true = None if pb.m_top_range is not None else np.asarray(pb.plant.phi, float)
    return lambda period: decay_level(pb.gains, tube, m_bar, xi, V0x, period, law_error=law_error,
                                      phi_true=phi_true, phi_tilde0=pb.phi_tilde0, rates=rates,
                                      update_error=update_error, state_hold=True)


def _noise_errors(pb: _Problem, tube: TubeConstants, region) -> tuple:
    """``(law_error (6,) [N, N m], update_error (3,))`` from the sensor's uniform noise over the tube's box
    (:func:`.noise.law_noise_bound` with the tube's radius, speed and force; :func:`.noise.update_noise_bound`
    with its zeta), or ``(None, None)`` for exact measurements."""
    if not (np.any(pb.noise_q > 0) or np.any(pb.noise_qdot > 0)):
        return None, None
    lo, hi = region
    box = (np.maximum(pb.qd - tube.radius, lo), np.minimum(pb.qd + tube.radius, hi))
    law = law_noise_bound(pb.model, pb.gains, *box, pb.noise_q, pb.noise_qdot, radius=tube.radius, speed=tube.speed,
                          force=tube.force)
    update = update_noise_bound(pb.model, pb.gains, *box, pb.noise_q, pb.noise_qdot, float(tube.zeta),
                                radius=tube.radius)
    return law, update


def _decay_text(d: DecayLevel) -> str:
    text = (f"V_x <= {d.level:.6g} J must stay below {d.candidate:.6g} J: decay rate {d.rate:.4g} /s "
            f"(theta = {d.theta:g}, set by {d.limited_by}), V_x(0) <= {d.V0:.6g} J, ultimate level {d.ultimate:.6g} J "
            f"(form {d.form}), perturbation <= {np.round(d.perturbation, 1).tolist()} [N, N m], disturbance "
            f"{d.disturbance:.3g} J")
    if not d.holds and np.isfinite(d.overshoot):  # why it fails, where the estimate's update is the cause
        text += (f"; the update's overshoot T_c Gamma_c g_c^2 / 2, bounded over the tube, is {d.overshoot:.3g} times "
                 "the kept dissipation (T_c sum_c Gamma_c ||Y_c||^2 / (m_low lambda))"
                 + (": at this Gamma and period that bound alone exceeds the dissipation on any tube with these "
                    "constants" if d.overshoot >= 1 else ""))
    return text


def _sampled_links(s: SampledLevel, d: DecayLevel) -> Link:
    """The sampled-data link kept: the decay link (every t >= 0) where it holds, else today's over [0, duration]
    where it holds, else the latter failing with both sets of numbers (its violation the smaller of the two)."""
    if d.holds:
        return _link(DECAY_LINK, _strict(d.level / d.candidate - 1.0), f"at T_c = {s.period * 1e3:g} ms, {_decay_text(d)}")
    link = _sampled_link(s)
    if link.holds:
        return link
    ratio = d.level / d.candidate - 1.0 if np.isfinite(d.level) else UNBOUNDED_VIOLATION
    return _link(SAMPLED_LINK, min(link.violation, _strict(ratio)), f"{link.text}; for every t >= 0: "
                 f"{_decay_text(d)}")


def _sampled_link(s: SampledLevel) -> Link:
    """The sampled-data link: ``V_s < V_c`` (:mod:`.sampled`), with its numbers."""
    ratio = s.level / s.candidate - 1.0 if np.isfinite(s.level) else UNBOUNDED_VIOLATION
    share = ", ".join(f"{x:.3g} ({b})" for x, b in zip(s.periods * s.adaptation + s.adaptation_once,
                                                         s.adaptation_bound))
    return _link(SAMPLED_LINK, _strict(ratio),
                 f"at T_c = {s.period * 1e3:g} ms over {s.periods} periods, V <= {s.level:.6g} J must stay below "
                 f"the tube's level {s.candidate:.6g} J: V(0) <= {s.V0:.6g} J, hold error {s.periods * s.hold:.6g} J "
                 f"({s.hold:.3g} J a period, |q''| <= {s.acceleration:.3g}), adaptation {share} J, disturbance "
                 f"{s.disturbance:.3g} J")

def _proven_mass(plant, region, leaves: int, m_top_range: tuple | None = None):
    """Proven m_bar, m_low over the region: each the better of the leaf search and the bound from M's
    structure (:func:`~.inertia.mass_constants` proves both; ``m_low_by`` and ``m_bar_by`` say which
    won), so a region too wide for the leaf search still gets ``m_low > 0`` if it is clear of gimbal
    lock. The leaf budget is raised fourfold once if m_low > 0 is not shown with the first.

    With ``m_top_range`` (low, high) [kg] both hold for every top mass of the range
    (:func:`~.structure.payload_mass_constants`: M is affine in that mass, so its bounds at the two ends
    bound the range); the result is the lighter end's MassConstants with ``m_bar`` (and its witness)
    from the end that gave the larger one."""
    def proven(budget: int):
        if m_top_range is None:
            return mass_constants(plant, *region, max_leaves=budget, rel_gap=CONSTANT_GAP, samples=200)
        ends = payload_mass_constants(plant, *region, m_top_range, max_leaves=budget, rel_gap=CONSTANT_GAP,
                                      samples=200).ends
        low, high = min(ends, key=lambda c: c.m_low), max(ends, key=lambda c: c.m_bar)
        return replace(low, m_bar=high.m_bar, m_bar_sampled=high.m_bar_sampled, q_m_bar_sampled=high.q_m_bar_sampled,
                       m_bar_by=high.m_bar_by, converged=all(c.converged for c in ends))

    mass = proven(leaves)
    if not mass.m_low > 0:
        mass = proven(4 * leaves)
    return mass


def _disturbance_speeds(pb: _Problem, region, m_low: float) -> list[float]:
    """Per disturbance window, a proven ``sup_R sqrt(f^T M^-1 f)`` (``inf`` without a positive m_low)."""
    if not m_low > 0:
        return [np.inf for _ in pb.windows]
    return [disturbance_speed(pb.model, pb.plant, *region, f, m_low) for _, _, f in pb.windows]
