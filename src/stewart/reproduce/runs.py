"""The runs behind the reproduction: every scenario variant the report draws on.

Each run is a scenario variant and a controller; the tables are written as CSV next to the report
(``DIR/runs/<variant>/<controller>.csv``), and everything in the report is computed back from
them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .._internal.shipped import shipped_dir
from ..errors import ValidationError
from ..simulation import Scenario, load_scenario

__all__ = ["Variant", "variants", "certified_variants", "tracking_variants", "read_csv_table", "SCENARIO_DIR",
           "LONG_HORIZON", "CERTIFIED", "DESIGN_FILE", "TRACKING", "TIGHTNESS", "read_provenance", "tightness_scenarios"]

#: The shipped scenarios: the package's own folder (``stewart/scenarios``, package data), a real
#: folder in a checkout and in an installed wheel alike.
SCENARIO_DIR = shipped_dir("scenario")
#: The scenario of the report's third column (``<scenario dir>/certified.toml``): gains judged by the
#: certified envelope (:func:`stewart.certify.envelope.certify_scenario`), for the sampled-data loop the
#: runs use and for the continuous-time loop (23). Optional: without it the column says it is absent.
CERTIFIED = "certified"
#: Beside it, the provenance of its gains as ``stewart design`` records it (optional too).
DESIGN_FILE = "certified.design.json"
#: The keys of :data:`DESIGN_FILE` the report quotes, in this order: of the file itself, or of each
#: entry of its ``controllers`` list (one per designed controller).
PROVENANCE_KEYS = ("controller", "trials", "seed", "study", "command")
#: Keys of the file itself that say how the maneuver was chosen, quoted too.
MANEUVER_KEYS = ("maneuver_rule", "maneuver_why")
#: Length of the long-horizon run of `paper` [s].
LONG_HORIZON = 20.0
#: The scenarios of the tracking section (``<scenario dir>/<name>.toml``, each optional): the
#: MathWorks demo's motion centred on home under the limit, and the demo as its files define it.
TRACKING = ("demo", "demo-literal")
#: The scenarios whose certificates the tightness section measures (:mod:`stewart.reproduce.tightness`), each
#: optional: the motion simulator of its own platform, tracking at 1 kHz over a payload range.
TIGHTNESS = ("simulator",)


@dataclass(frozen=True)
class Variant:
    key: str  #: folder name, e.g. "paper-impulse"
    title: str
    scenario: Scenario
    impulse: bool


#: The controllers the report compares (the paper's claims are about them): name -> type. A
#: scenario may hold any other controllers besides; they are run and reported too.
REQUIRED_CONTROLLERS = {"TCAC": "tcac", "AC": "ac"}


def _load(name: str, scenario_dir: Path) -> Scenario:
    """A scenario of the reproduction, refused here, before anything runs, unless it holds the
    controllers the report compares."""
    path = scenario_dir / f"{name}.toml"
    sc = load_scenario(path)
    have = {c.name: c.type for c in sc.controllers}
    for ctrl, kind in REQUIRED_CONTROLLERS.items():
        if have.get(ctrl) != kind:
            raise ValidationError(
                "controller", [f"{k} ({t})" for k, t in have.items()],
                f"a controller named {ctrl!r} of type {kind!r}: the report compares "
                + " and ".join(f"{k} ({t})" for k, t in REQUIRED_CONTROLLERS.items())
                + "; other controllers of any type may be added", str(path))
    return sc


#: The fault runs of the report: `paper` without the impulse, one fault each (scenario file keys).
FAULTS = {
    "fault-noise-bias": ("sensor noise (1e-4 m/rad, 1e-3 per s) and a 2 mm / 2 mrad bias on every axis",
                         dict(noise_q=np.full(6, 1e-4), noise_qdot=np.full(6, 1e-3), bias_q=np.full(6, 2e-3), seed=1)),
    "fault-stale": ("a stale sensor: from 0.5 s it repeats one sample for 40 periods (20 ms)",
                    dict(stale_start=0.5, stale_periods=40)),
    "fault-capped-leg": ("leg 5 capped at 2e4 N", None),
    "fault-payload": ("a 1500 kg platform, above phi_max = 1300 kg", None),
}


def _fault(sc: Scenario, key: str) -> Scenario:
    from ..simulation.scenario import ActuatorFault
    if key == "fault-capped-leg":
        return replace(sc, actuator_faults=(ActuatorFault(5, "capped", 2e4, 0.0, sc.duration),))
    if key == "fault-payload":
        return replace(sc, plant=sc.plant.with_masses(m_top=1500.0))
    return replace(sc, **FAULTS[key][1])


def variants(scenario_dir: Path = SCENARIO_DIR, engines: tuple[str, ...] = ("mujoco",)) -> list[Variant]:
    """The run plan: `paper-literal` and `paper`, each without and with the impulse, a
    long-horizon `paper`, `paper` under each fault of :data:`FAULTS`, `paper` on each other
    plant in ``engines`` (by default the MuJoCo one), and, if the folder has them, the
    :func:`certified_variants` and the :func:`tracking_variants`."""
    lit, pap = _load("paper-literal", scenario_dir), _load("paper", scenario_dir)
    out = [
        Variant("paper-literal", "paper-literal (Section 4, Table 1), no disturbance", lit.without_disturbances(), False),
        Variant("paper-literal-impulse", "paper-literal with the 5e4 N impulse at 0.4 s", lit, True),
        Variant("paper", "paper (feasible counterpart), no disturbance", pap.without_disturbances(), False),
        Variant("paper-impulse", "paper with the 5e4 N impulse at 2.0 s", pap, True),
        Variant("paper-long", f"paper over {LONG_HORIZON:g} s, no disturbance",
                replace(pap.without_disturbances(), duration=LONG_HORIZON), False),
    ]
    calm = pap.without_disturbances()
    for key, (title, _) in FAULTS.items():
        out.append(Variant(key, f"paper with {title}", _fault(calm, key), False))
    for engine in engines:
        if engine == "mujoco":  # refuse a plant MuJoCo cannot simulate now, not after the other runs
            from ..mujoco_plant.requirements import check_platform_for_mujoco
            check_platform_for_mujoco(pap.plant, pap.force_limit, str(scenario_dir / "paper.toml"))
        out.append(Variant(f"paper-{engine}", f"paper on the {engine} plant, no disturbance",
                           replace(pap.without_disturbances(), engine=engine), False))
    return out + certified_variants(scenario_dir, engines) + tracking_variants(scenario_dir)


def certified_variants(scenario_dir: Path = SCENARIO_DIR, engines: tuple[str, ...] = ("mujoco",)) -> list[Variant]:
    """`certified` without and with its impulse, on the analytic plant and on each plant in
    ``engines``; [] if the folder has no ``certified.toml``.

    Unlike `paper`, both runs go to the other plants too: the column checks the runs against the
    envelope (force bound and radius), which is about the disturbed motion as well as the calm one, on
    both plants.
    """
    path = scenario_dir / f"{CERTIFIED}.toml"
    if not path.is_file():
        return []
    sc = _load(CERTIFIED, scenario_dir)
    if not sc.disturbances:
        raise ValidationError("disturbance", [], "at least one [[disturbance]] (the impulse run of the column)", str(path))
    calm = sc.without_disturbances()
    d = sc.disturbances[0]
    kick = f"the {_magnitude(d.force)} N impulse at {d.start:g} s"
    out = [Variant(CERTIFIED, f"{CERTIFIED}, no disturbance", calm, False),
           Variant(f"{CERTIFIED}-impulse", f"{CERTIFIED} with {kick}", sc, True)]
    for engine in engines:
        if engine == "mujoco":
            from ..mujoco_plant.requirements import check_platform_for_mujoco
            check_platform_for_mujoco(sc.plant, sc.force_limit, str(path))
        out += [Variant(f"{CERTIFIED}-{engine}", f"{CERTIFIED} on the {engine} plant, no disturbance",
                        replace(calm, engine=engine), False),
                Variant(f"{CERTIFIED}-impulse-{engine}", f"{CERTIFIED} on the {engine} plant with {kick}",
                        replace(sc, engine=engine), True)]
    return out


def tracking_variants(scenario_dir: Path = SCENARIO_DIR) -> list[Variant]:
    """`demo` and `demo-literal` (:data:`TRACKING`) as their files are, each only if the folder
    has its file.

    Raises
    ------
    ValidationError
        If such a file has no moving reference to track (``[task.reference]``): the section
        measures tracking, and a set point would give it nothing to measure.
    """
    out = []
    for key in TRACKING:
        path = Path(scenario_dir) / f"{key}.toml"
        if not path.is_file():
            continue
        sc = load_scenario(path)
        if not sc.tracking:
            raise ValidationError("task.reference", sc.reference_description,
                                  f"a moving reference ([task.reference]): {key}.toml is the tracking section's",
                                  str(path))
        out.append(Variant(key, f"{key}, its reference tracked ({sc.duration:g} s)", sc, False))
    return out


def _magnitude(force) -> str:
    """A disturbance's force per leg, as one number if every leg gets the same."""
    f = np.asarray(force, float)
    return f"{f[0]:g}" if np.all(f == f[0]) else "[" + ", ".join(f"{x:g}" for x in f) + "]"


def read_provenance(scenario_dir: Path = SCENARIO_DIR) -> dict | None:
    """What :data:`DESIGN_FILE` says of how `certified`'s gains were found; None if there is no
    such file.

    Returns
    -------
    dict or None
        The file's :data:`MANEUVER_KEYS` and :data:`PROVENANCE_KEYS` that are present, in that
        order, and, if it has a ``controllers`` list, ``controllers``: the
        :data:`PROVENANCE_KEYS` of each entry. Nothing else of the file is quoted.

    Raises
    ------
    ValidationError
        If the file is not a JSON object (it is refused before anything runs).
    """
    import json
    path = scenario_dir / DESIGN_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValidationError("file", path.name, f"a JSON object written by `stewart design` ({err})", str(path)) from None
    if not isinstance(data, dict):
        raise ValidationError("file", type(data).__name__, "a JSON object written by `stewart design`", str(path))
    out = {k: data[k] for k in (*MANEUVER_KEYS, *PROVENANCE_KEYS) if k in data}
    entries = data.get("controllers")
    if isinstance(entries, list):
        out["controllers"] = [{k: e[k] for k in PROVENANCE_KEYS if k in e} for e in entries if isinstance(e, dict)]
    return out


def read_csv_table(path: Path) -> dict[str, np.ndarray]:
    """Read back a table written by :func:`stewart.io.write_table` (CSV)."""
    import pyarrow.csv as pacsv
    # One thread: on the report's tables (some 400 MB of CSV) Arrow's threads took twice the CPU
    # time and, with the other core busy, more wall time too (measured).
    tab = pacsv.read_csv(path, read_options=pacsv.ReadOptions(use_threads=False))
    return {c: tab.column(c).to_numpy().astype(float) for c in tab.column_names}


def tightness_scenarios(scenario_dir: Path = SCENARIO_DIR) -> dict[str, Scenario]:
    """The :data:`TIGHTNESS` scenarios the folder has, by name, loaded (a bad file is refused here, before any
    work)."""
    folder = Path(scenario_dir)
    return {n: load_scenario(folder / f"{n}.toml") for n in TIGHTNESS if (folder / f"{n}.toml").exists()}


def reproduction_inputs(scenario_dir: Path = SCENARIO_DIR) -> list[Path]:
    """The files a reproduction reads: ``paper.toml``, ``paper-literal.toml``, and
    ``certified.toml`` with its design record and the :data:`TRACKING` and :data:`TIGHTNESS` scenarios where they exist,
    with every file each of them names (:attr:`Scenario.input_files`: a platform file, a reference
    table, wherever they are). No output may replace them.

    Raises
    ------
    ValidationError
        A scenario that cannot be read: it is refused here, before any work.
    """
    folder = Path(scenario_dir)
    if not folder.is_dir():
        from ..io.safe import path_kind
        raise ValidationError("--scenarios", str(folder), f"there is {path_kind(folder)} at {folder}; a folder holding "
                              "paper.toml and paper-literal.toml is needed")
    names = ["paper", "paper-literal", CERTIFIED, *TRACKING, *TIGHTNESS]
    files = [folder / f"{n}.toml" for n in names if n in ("paper", "paper-literal") or (folder / f"{n}.toml").exists()]
    out = [*files, *([folder / DESIGN_FILE] if (folder / DESIGN_FILE).exists() else [])]
    for path in files:
        out += load_scenario(path).input_files
    return list(dict.fromkeys(out))
