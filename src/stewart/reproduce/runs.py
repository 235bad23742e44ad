"""The runs behind the reproduction: every scenario variant the report draws on.

Each run is a scenario variant and a controller; the tables are written as CSV next to the report
(``DIR/runs/<variant>/<controller>.csv``), and everything in the report is computed back from
them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ..simulation import Scenario, load_scenario

__all__ = ["Variant", "variants", "read_csv_table", "SCENARIO_DIR", "LONG_HORIZON"]

#: The shipped scenarios (repo checkout) .
SCENARIO_DIR = Path(__file__).resolve().parents[3] / "scenarios"
#: Length of the long-horizon run of `paper` [s].
LONG_HORIZON = 20.0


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
    long-horizon `paper`, `paper` under each fault of :data:`FAULTS`, and `paper` on each other
    plant in ``engines`` (by default the MuJoCo one)."""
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
    return out


def read_csv_table(path: Path) -> dict[str, np.ndarray]:
    """Read back a table written by :func:`stewart.io.write_table` (CSV)."""
    import pyarrow.csv as pacsv
    tab = pacsv.read_csv(path)
    return {c: tab.column(c).to_numpy().astype(float) for c in tab.column_names}
