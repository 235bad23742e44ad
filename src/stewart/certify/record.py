"""The certificate a program can read: ``stewart certify --save FILE`` builds, writes and reads it.

:func:`envelope_certificate` and :func:`box_certificate` turn one controller's proof into its
certificate, :func:`certificate_record` builds the whole document of one run and validates it
against the schema's models (:mod:`stewart.certify.certificate_schema`, which says what the file
holds and how the schema grows), :func:`write_certificate` writes it (``stewart.io.safe``: a new
file, or ``force`` for a regular file stewart may replace, atomically), and :func:`read_certificate`
reads one back and refuses a malformed or foreign file with one :class:`~stewart.errors.ValidationError`
naming the field. A number that is not finite, or was not computed, is ``null``; no ``NaN`` or
``Infinity`` token is ever written, and none is read. docs/schemas.md ("Certificate files") lists
every field with its type and unit.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError as PydanticValidationError

from ..errors import ValidationError
from .certificate_schema import (
    KINDS,
    POSE_UNITS,
    SCHEMA,
    SPEED_UNITS,
    BoxCertificate,
    CertificateFile,
    EnvelopeCertificate,
)

__all__ = [
    "SCHEMA",
    "POSE_UNITS",
    "SPEED_UNITS",
    "CertificateFile",
    "EnvelopeCertificate",
    "BoxCertificate",
    "envelope_certificate",
    "box_certificate",
    "certificate_record",
    "write_certificate",
    "read_certificate",
]

#: The largest certificate file read back [bytes] (a certificate is a few tens of kB).
MAX_CERTIFICATE_BYTES = 16 << 20

_BOX_CLAIM = (
    "the force the law commands at every pose of the box, whatever the velocities and estimates: a "
    "property of the law at each pose, so it holds for the sampled loop's commands too"
)
_BOX_NOT_COVERED = (
    "where the motion goes: that it stays in the box is not claimed (the envelope, stewart certify "
    "without --box, proves a region the motion stays in)",
    "the force an actuator delivers (a lag or a rate limit) and a fault",
)


# -- building a document ---------------------------------------------------------------------------
def _numbers(values) -> list:
    """A float array as a list, each entry finite or None."""
    return [float(x) if np.isfinite(x) else None for x in np.asarray(values, float).ravel()]


def _number(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def _box(lower, upper) -> dict:
    return {"lower": _numbers(lower), "upper": _numbers(upper), "units": list(POSE_UNITS)}


def _force(cert, limit: float) -> dict:
    """The ``force`` record of a :class:`~stewart.certify.bound.Certificate` (None: not run)."""
    if cert is None:
        return {
            "per_leg": [None] * 6,
            "overall": None,
            "bound39": None,
            "found": None,
            "witness": None,
            "limit": float(limit),
            "singular_leaf": None,
        }
    upper = np.asarray(cert.upper, float)
    leaf = cert.singular_leaf
    return {
        "per_leg": _numbers(upper),
        "overall": _number(np.max(upper)),
        "bound39": _number(cert.upper39),
        "found": _number(np.max(cert.lower)),
        "witness": _numbers(cert.witness),
        "limit": float(limit),
        "singular_leaf": _box(*leaf) if leaf is not None else None,
    }


def _budget(cert, rel_gap: float, max_leaves: int, mass_leaves: int, iterations: int | None) -> dict:
    return {
        "rel_gap": float(rel_gap),
        "max_leaves": int(max_leaves),
        "mass_leaves": int(mass_leaves),
        "leaves": int(cert.leaves) if cert is not None else None,
        "gap": _number(cert.gap) if cert is not None else None,
        "iterations": iterations,
    }


def _controller_type(scenario, name: str) -> str:
    return scenario.controller(name).type


def _assumptions(scenario, name: str) -> dict:
    """The scenario's terms an envelope of ``name`` is proven for, as numbers (:class:`Assumptions`)."""
    from ..io.output import json_ready

    exact = not (np.any(np.asarray(scenario.noise_q) > 0) or np.any(np.asarray(scenario.noise_qdot) > 0))
    noise = None if exact else {
        "distribution": scenario.noise_distribution,
        "measure": scenario.measure,
        "q": _numbers(scenario.noise_q),
        "qdot": _numbers(scenario.noise_qdot),
    }
    return {
        "reference": json_ready(scenario.reference_description) if scenario.tracking else None,
        "feedforward": str(scenario.controller(name).params.get("feedforward", "none")),
        "q0": _numbers(scenario.q0),
        "qdot0": _numbers(scenario.qdot0),
        "payload": None if scenario.m_top_range is None else [float(x) for x in scenario.m_top_range],
        "noise": noise,
        "disturbances": [{"start": float(d.start), "stop": float(d.stop), "force": _numbers(d.force)}
                         for d in scenario.disturbances],
    }


def envelope_certificate(envelope, scenario, *, rel_gap: float = 0.05, max_leaves: int = 512, mass_leaves: int = 60) -> dict:
    """The ``kind = "envelope"`` certificate of one :class:`~stewart.certify.envelope.Envelope`.

    Parameters
    ----------
    envelope : Envelope
        What :func:`~stewart.certify.envelope.certify_scenario` returned for ``scenario``.
    scenario : Scenario
        The scenario it was computed for (the controller's type, the reference).
    rel_gap, max_leaves, mass_leaves : float, int, int
        The budget it was computed with (recorded as given).

    Returns
    -------
    dict
        Plain JSON values, every non-finite number None. The tube holds over [0, ``duration``]
        (``tube.t_stop``) unless the envelope is a certificate of the continuous-time loop (23) alone
        (certified without the sampled-data link: every t >= 0).
    """
    from ..io.output import json_ready

    e = envelope
    summary = e.to_dict()  # the envelope's own account of what it covers, and of the sampled-data link
    links = [link.to_dict() for link in e.links]
    failed = e.failed_link
    continuous_only = e.certified and (e.sampled is None or e.always)  # the tube holds for every t >= 0
    return {
        "kind": "envelope",
        "controller": e.controller,
        "type": _controller_type(scenario, e.controller),
        "verdict": {
            "certified": bool(e.certified),
            "text": e.verdict,
            "failed_link": None if e.certified or failed is None else failed.name,
        },
        "covers": {"loop": summary.get("covers"), "not_covered": list(summary.get("not_covered", []))},
        "control_period": _number(e.control_period),
        "duration": _number(e.duration),
        "assumptions": _assumptions(scenario, e.controller),
        "region": _box(*e.region),
        "tube": {
            "center": None if getattr(scenario, "tracking", False) else _numbers(e.qd),
            "radius": _numbers(e.radius),
            "units": list(POSE_UNITS),
            "t_start": 0.0,
            "t_stop": None if continuous_only else _number(e.duration),
        },
        "speed": {"bound": _numbers(e.speed), "units": list(SPEED_UNITS)},
        "force": _force(e.force, e.force_limit),
        "constants": {"m_bar": _number(e.m_bar), "m_low": _number(e.m_low), "xi_chi": _number(e.xi_chi)},
        "level": {"V0": _number(e.V0), "V_bar": _number(e.V_bar)},
        # the file says sampled_data: the link's numbers are proven, and "sampled" elsewhere names an estimate
        "sampled_data": json_ready(summary["sampled"]),
        "decay": json_ready(summary.get("decay")),
        "largest_period": summary["largest_period"],
        "period_resolution": summary["period_resolution"],
        "continuous_certified": bool(e.continuous_certified),
        "links": links,
        "theorem1": json_ready(e.theorem1) if e.theorem1 is not None else None,
        "budget": _budget(e.force, rel_gap, max_leaves, mass_leaves, int(e.iterations)),
        "seconds": float(e.seconds),
    }


def box_certificate(
    verdict, scenario, lower, upper, mass, *, rel_gap: float = 0.05, max_leaves: int = 512, mass_leaves: int = 50
) -> dict:
    """The ``kind = "box"`` certificate of one :class:`~stewart.certify.box.BoxVerdict`.

    Parameters
    ----------
    verdict : BoxVerdict
        One controller's force certificate over the box.
    scenario : Scenario
    lower, upper : array_like, shape (6,) [m, rad]
        The box.
    mass : MassConstants
        M's proven eigenvalue bounds over the box.
    rel_gap, max_leaves, mass_leaves : float, int, int
        The budget it was computed with.
    """
    c = verdict.certificate
    certified = bool(verdict.certified)
    return {
        "kind": "box",
        "controller": verdict.controller,
        "type": _controller_type(scenario, verdict.controller),
        "verdict": {"certified": certified, "text": verdict.verdict(), "failed_link": None},
        "covers": {"loop": _BOX_CLAIM + verdict.feedforward_note() if certified else None,
                   "not_covered": list(_BOX_NOT_COVERED)},
        "control_period": _number(scenario.control_period),
        "region": _box(lower, upper),
        "force": _force(c, verdict.force_limit),
        "constants": {"m_bar": _number(mass.m_bar), "m_low": _number(mass.m_low), "xi_chi": None},
        "budget": _budget(c, rel_gap, max_leaves, mass_leaves, None),
        "seconds": float(c.seconds),
    }


def _sha256(path: Path) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def certificate_record(
    scenario, certificates: Sequence[dict], *, file: str | Path | None = None, overrides: Iterable[str] = ()
) -> dict:
    """The whole certificate document of one run, validated against :class:`CertificateFile`.

    Parameters
    ----------
    scenario : Scenario
        The scenario certified (after its overrides).
    certificates : sequence of dict
        One per controller: :func:`envelope_certificate` or :func:`box_certificate`.
    file : str or Path, optional
        The scenario file as the user named it (default: the first of ``scenario.input_files``).
    overrides : iterable of str
        The ``--set`` items applied to the file.

    Returns
    -------
    dict
        The document, plain JSON values (``schema`` first).

    Raises
    ------
    ValidationError
        If the document does not fit the schema (a bug, never bad input: nothing is written then).
    """
    from .._internal.version import __version__

    inputs = [Path(p) for p in getattr(scenario, "input_files", ())]
    if file is None and inputs:
        file = inputs[0]
    path = Path(file) if file is not None else None
    doc = {
        "schema": SCHEMA,
        "stewart_version": __version__,
        "scenario": {
            "name": scenario.name,
            "file": str(path) if path is not None else None,
            "sha256": _sha256(path) if path is not None else None,
            "overrides": list(overrides),
            "inputs": [{"file": str(p), "sha256": _sha256(p)} for p in inputs],
        },
        "platform": {
            "name": scenario.plant.name,
            "plant_masses": _numbers(scenario.plant.phi),
            "model_masses": _numbers(scenario.model.phi),
        },
        "certificates": list(certificates),
    }
    return _validated(doc, "certificate").model_dump(mode="json", by_alias=True)


def _validated(doc: Any, source: str) -> CertificateFile:
    from ..platform.toml_file import raise_from_pydantic

    if isinstance(doc, dict) and doc.get("schema") != SCHEMA:
        # a foreign or newer file: say so before pydantic lists what it lacks
        raise ValidationError("schema", doc.get("schema", "<missing>"), f"{SCHEMA!r} (a stewart certificate file)", source)
    certificates = doc.get("certificates") if isinstance(doc, dict) else None
    for i, cert in enumerate(certificates if isinstance(certificates, list) else ()):
        if isinstance(cert, dict) and cert.get("kind") not in KINDS:  # before pydantic, which would quote it whole
            raise ValidationError(
                f"certificates[{i}].kind",
                cert.get("kind", "<missing>"),
                f"one of {', '.join(map(repr, KINDS))} (the kinds of {SCHEMA})",
                source,
            )
    try:
        return CertificateFile.model_validate(doc)
    except PydanticValidationError as err:
        raise_from_pydantic(_without_kind_tags(err), CertificateFile, source)
        raise  # unreachable: raise_from_pydantic always raises


def _without_kind_tags(err: PydanticValidationError) -> PydanticValidationError:
    """``err`` with the ``kind`` pydantic puts in an error's location inside a certificate
    (``certificates.0.envelope.force``), so that the field reads ``certificates[0].force``."""
    kinds = set(KINDS)
    details = []
    for e in err.errors():
        loc = tuple(e["loc"])
        if len(loc) > 2 and loc[0] == "certificates" and loc[2] in kinds:
            loc = loc[:2] + loc[3:]
        details.append({"type": e["type"], "loc": loc, "input": e.get("input"), "ctx": e.get("ctx", {})})
    return PydanticValidationError.from_exception_data(err.title, details)


def write_certificate(
    path: str | Path, record: dict, *, force: bool = False, inputs: Iterable[Path] = (), option: str = "--save"
) -> None:
    """Write ``record`` (:func:`certificate_record`) to ``path`` as JSON, atomically.

    Follows :func:`stewart.io.safe.write_new_file`: a new file, or with ``force`` a regular file
    that is none of ``inputs``; never a folder, a symlink or a device. The document is validated
    first, and written with ``allow_nan=False`` (no ``NaN`` or ``Infinity`` token).

    Raises
    ------
    OutputError
        Naming ``option`` and the path; nothing is written.
    """
    from ..io.safe import write_new_file

    doc = _validated(record, "certificate").model_dump(mode="json", by_alias=True)
    data = (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode("utf-8")
    write_new_file(Path(path), data, force=force, option=option, inputs=inputs)


def _refuse_constant(token: str):
    raise ValueError(f"{token} is not a JSON number")


def _finite_float(text: str) -> float:
    """A JSON number as a float, refused when it overflows to inf (1e400): a certificate holds finite numbers."""
    x = float(text)
    if not np.isfinite(x):
        raise ValueError(f"the number {text[:40]} is not finite as a double")
    return x


def read_certificate(path: str | Path) -> CertificateFile:
    """Read a certificate file back, validated.

    Raises
    ------
    ValidationError
        Naming the path for a file that cannot be read or is not JSON (a ``NaN`` or ``Infinity``
        token included), and the field for one that does not fit the schema: ``schema`` for a
        foreign file or another schema id, the dotted field otherwise.
    """
    from ..platform.toml_file import open_regular_file

    path = Path(path)
    source = str(path)
    with open_regular_file(path, "certificate", MAX_CERTIFICATE_BYTES, source) as fh:
        raw = fh.read()
    try:
        doc = json.loads(raw.decode("utf-8"), parse_constant=_refuse_constant, parse_float=_finite_float)
    except UnicodeDecodeError:
        raise ValidationError("path", source, "a UTF-8 JSON certificate file is needed (this is not UTF-8)", source) from None
    except ValueError as err:  # json.JSONDecodeError, or a NaN / Infinity token
        raise ValidationError("json", str(err), "valid JSON with finite numbers (null for none)", source) from None
    except RecursionError:
        raise ValidationError("json", "<nested too deeply to parse>", "a stewart certificate file", source) from None
    if not isinstance(doc, dict):
        raise ValidationError("schema", type(doc).__name__, f"a JSON object with schema = {SCHEMA!r}", source)
    return _validated(doc, source)
