"""strutt — stability and vibration of gear trains, from Python.

The same engine as the ``strutt`` command line, called in-process: a case (a TOML file, a TOML
string or a dict with the case-file schema) is validated exactly as the CLI validates it, each
analysis is the study function the CLI calls, and each result's ``to_json()`` is the JSON the
CLI prints (the same bytes, built by the same function). Numeric fields are numpy arrays.

Units: speeds are input-body rpm, forces N, torques and pre-loads N m, deflections m, angles
arcsec, frequencies Hz, stiffnesses N/m (meshes) and N m/rad (springs), mesh phases γ in mesh
cycles ([0, 1)), stiffness variation in % peak-to-peak. Non-dimensional time is τ = ω_ref t,
ω_ref = sqrt(k̄₁/m_e,₁) of the first mesh (``Case.omega_ref``, rad/s).

Functions::

    case = strutt.load_case("reports/cases/robot_joint.toml")
    strutt.modes(case)                      # statics, modes, ranked resonances
    strutt.floquet(case, rpm=480)           # multipliers, ρ ± δρ, verdict
    strutt.map(case, rpm, mesh_phase=g)     # stability over speed × a parameter
    strutt.response(case, rpm=480)          # periodic forced response, mesh forces, K_v
    strutt.preload(case, rpm)               # pre-load that keeps every mesh closed

Errors: :class:`InputError` (``.field``, ``.value``, ``.allowed``), :class:`NumericalError`,
:class:`CheckFailed` (``.result``). The GIL is released while a study runs.
"""

import json as _json
import os as _os
from typing import Any, Dict, Mapping, Optional, Sequence, Union

import numpy as _np

from . import _strutt
from ._errors import CheckFailed, InputError, NumericalError, StruttError
from ._strutt import (
    Case,
    FloquetResult,
    MapResult,
    ModesResult,
    PreloadResult,
    ResponseResult,
)

__all__ = [
    "Case",
    "CheckFailed",
    "FloquetResult",
    "INSTABILITIES",
    "InputError",
    "MapResult",
    "ModesResult",
    "NumericalError",
    "PreloadResult",
    "ResponseResult",
    "StruttError",
    "VERDICTS",
    "case_from_dict",
    "case_from_toml",
    "floquet",
    "grid",
    "load_case",
    "map",
    "modes",
    "preload",
    "response",
]

__version__: str = _strutt.VERSION

#: Names of the verdict classes of :attr:`MapResult.verdict` (index = class code).
VERDICTS = ("stable", "marginal", "unstable")
#: Names of the instability classes of :attr:`MapResult.instability` (index = class code).
INSTABILITIES = ("none", "flip", "divergence", "neimark_sacker")

ArrayLike = Union[Sequence[float], _np.ndarray]
PathLike = Union[str, "_os.PathLike[str]"]


def _f64(name: str, values: ArrayLike) -> _np.ndarray:
    a = _np.ascontiguousarray(values, dtype=_np.float64)
    if a.ndim != 1:
        raise InputError(
            f"invalid `{name}`: a one-dimensional array of values", name, repr(a.shape), "a 1-D array"
        )
    return a


def load_case(path: PathLike) -> Case:
    """Read, parse and validate a case file (``.json`` as JSON, anything else as TOML).

    Any case form: ``[train]`` (bodies, meshes, springs, torques, pre-load pattern),
    ``[drive]`` (the dual-pinion drive) or ``[gear]`` (one physical mesh). The case name
    defaults to the file stem; ``case_file`` in every result's JSON is ``path`` as given here
    (so ``to_json()`` equals the CLI's output when the CLI is given the same path).

    Raises:
        InputError: the file cannot be read, does not parse (``.field`` names the key), or a
            value is out of range (``.field`` is the dotted key, ``.allowed`` the range).
    """
    p = _os.fspath(path)
    return _strutt.load_case(p, str(p))


def case_from_toml(text: str, name: str = "case") -> Case:
    """Validate a case given as TOML text (the case-file schema, same checks as a file).

    ``name`` is used when the text has no ``name`` key. ``case_file`` in the results' JSON is
    ``"<toml>"``.

    Raises:
        InputError: as :func:`load_case`; an unknown key is refused with ``.field`` = the key.
    """
    return _strutt.case_from_text(text, name, "<toml>", False)


def _locate(d: Any, key: str, path: str = "") -> Optional[str]:
    """The dotted path of the first occurrence of `key` in nested dicts/lists."""
    if isinstance(d, Mapping):
        for k, v in d.items():
            p = f"{path}.{k}" if path else str(k)
            if k == key:
                return p
            found = _locate(v, key, p)
            if found:
                return found
    elif isinstance(d, (list, tuple)):
        for i, v in enumerate(d):
            found = _locate(v, key, f"{path}[{i}]")
            if found:
                return found
    return None


def case_from_dict(case: Mapping[str, Any], name: str = "case") -> Case:
    """Validate a case given as a dict with the case-file schema (tables as dicts, arrays of
    tables as lists of dicts), with the same checks as a file. Gear trains can be built in
    code this way::

        strutt.case_from_dict({"train": {"body": [...], "mesh": [...], ...}})

    Raises:
        InputError: as :func:`load_case`; an unknown key is refused with ``.field`` = the key
            and ``.path`` = its dotted place in the dict (e.g. ``train.mesh[0].bogus``).
    """
    try:
        text = _json.dumps(case, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise InputError(f"the case dict is not plain data: {e}", None, None, "str, numbers, bools, lists and dicts") from None
    try:
        return _strutt.case_from_text(text, name, "<dict>", True)
    except InputError as e:
        e.path = _locate(case, e.field) if e.field else None
        raise


def modes(case: Case, orders: int = 4) -> ModesResult:
    """Statics, natural modes with modal damping, and resonances ranked by excitation.

    The undamped modes at mean mesh stiffness in the static contact state (frequency in Hz,
    mass-normalised shapes), each with its modal damping ratio from the damped eigenvalues,
    and every resonance up to harmonic order ``orders`` (1…64) ranked by its first-order
    excitation: forced (n f_m = f_i) by the dynamic mesh deflection at resonance (m),
    parametric (n f_m = f_i + f_j) by r = ε / (2 sqrt(ζ_i ζ_j)) (r > 1: the tongue opens).
    Speeds are input-body rpm. ``to_json()`` is ``strutt modes CASE --json``.
    """
    return _strutt.modes(case, int(orders))


def floquet(case: Case, rpm: Optional[float] = None, *, tolerance: Optional[float] = None) -> FloquetResult:
    """Floquet stability at one input speed.

    The monodromy matrix Φ(T) over the train's common period T (exact on piecewise-constant
    meshes), its multipliers μ (``.multipliers``, complex128, descending modulus) with error
    estimates, the spectral radius ρ ± δρ, the verdict ("stable": ρ + δρ < 1, "unstable":
    ρ − δρ > 1, else "marginal"), how stability is lost (flip / divergence / neimark_sacker)
    and the parametric tongue an unstable point is in.

    Args:
        case: the case.
        rpm: input-body speed (rpm); default the case's ``speed_rpm``.
        tolerance: accuracy target of the multipliers relative to ρ (default 1e-10, allowed
            [1e-14, 1e-2]).

    Raises:
        InputError: rpm outside the accepted range or below the work bound (``.field`` =
            ``rpm``), a bad tolerance.
        NumericalError: the result fails its Liouville check (residual > 1e3 × tolerance).

    ``to_json()`` is ``strutt floquet CASE --rpm RPM --json``.
    """
    return _strutt.floquet(case, None if rpm is None else float(rpm), tolerance)


def map(
    case: Case,
    rpm: ArrayLike,
    *,
    mesh_phase: Optional[ArrayLike] = None,
    variation: Optional[ArrayLike] = None,
    kappa: Optional[ArrayLike] = None,
    spring_stiffness: Optional[ArrayLike] = None,
    mesh: Union[str, Sequence[str], None] = None,
    spring: Union[str, Sequence[str], None] = None,
    tolerance: Optional[float] = None,
    threads: Optional[int] = None,
    refine: bool = True,
) -> MapResult:
    """A Floquet stability map over input speed × one parameter.

    Args:
        case: the case.
        rpm: input-body speeds (rpm), strictly increasing: the columns.
        mesh_phase: phases γ of one mesh (mesh cycles, each in [0, 1)); the mesh is ``mesh``,
            default the second mesh of a two-mesh train.
        variation: peak-to-peak stiffness variation (% of the mean) of the meshes ``mesh``
            (default the first), each shape scaled about its mean.
        kappa: κ of the cosine meshes ``mesh`` (default every cosine mesh): k = k̄ (1 + κ cos θ).
        spring_stiffness: stiffness (N m/rad) of the springs ``spring`` (default the first;
            a ``[drive]``: both worm stages).
        mesh, spring: a name or a list of names ("all": every one).
        tolerance: as :func:`floquet`.
        threads: worker threads of this map (a local pool; default all cores). The result is
            the same bits for any count.
        refine: refine each boundary ρ = 1 along the speed axis (bisection to 2⁻⁴⁰ of the
            grid step) and label its tongue.

    Give exactly one of ``mesh_phase``, ``variation``, ``kappa``, ``spring_stiffness`` (the
    rows). Result arrays have shape (rows, speeds); ``.verdict`` and ``.instability`` are
    int8 class grids (:data:`VERDICTS`, :data:`INSTABILITIES`). ``to_json()`` is the
    ``map.json`` that ``strutt map`` writes for the same axes (axes of ``MIN:MAX:N`` are
    :func:`grid`).

    Raises:
        InputError: an axis value out of range, an unknown mesh or spring, too many points.
        NumericalError: the largest Liouville residual exceeds 1e3 × tolerance.
    """
    axes = {
        "mesh_phase": mesh_phase,
        "variation": variation,
        "kappa": kappa,
        "spring_stiffness": spring_stiffness,
    }
    given = [k for k, v in axes.items() if v is not None]
    if len(given) != 1:
        raise InputError(
            "give exactly one of mesh_phase, variation, kappa and spring_stiffness (the map's rows)",
            "mesh_phase",
            ", ".join(given) if given else "none",
            "exactly one of mesh_phase, variation, kappa, spring_stiffness",
        )
    kind = given[0]
    names = spring if kind == "spring_stiffness" else mesh
    if (kind == "spring_stiffness" and mesh is not None) or (kind != "spring_stiffness" and spring is not None):
        other = "mesh" if kind == "spring_stiffness" else "spring"
        raise InputError(f"`{other}` does not apply to a {kind} map", other, repr(mesh if other == "mesh" else spring), "mesh with mesh_phase/variation/kappa, spring with spring_stiffness")
    if isinstance(names, str):
        names = list(case.springs if kind == "spring_stiffness" else case.meshes) if names == "all" else [names]
    elif names is not None:
        names = [str(n) for n in names]
    return _strutt.map(
        case,
        _f64("rpm", rpm),
        kind,
        _f64(kind, axes[kind]),
        names,
        tolerance,
        threads,
        bool(refine),
    )


def response(case: Case, rpm: Optional[float] = None, *, check: bool = True) -> ResponseResult:
    """The periodic forced response at one input speed (rpm; default the case's speed).

    The periodic orbit with the meshes of the static contact state closed, exact on
    piecewise-constant meshes: mesh forces (N) min/max, static force, dynamic factor K_v,
    mesh deflections (m), position errors (arcsec). Its check: every engaged mesh stays closed
    (F > 0) over the period, otherwise the linear orbit is not the drive's response.

    Raises:
        CheckFailed: (``check=True``) a mesh opens; the result is ``.result``.
        InputError, NumericalError: as :func:`floquet`.

    ``to_json()`` is ``strutt response CASE --rpm RPM --json``.
    """
    r = _strutt.response(case, None if rpm is None else float(rpm))
    if check and not r.valid:
        what = ", ".join(f"mesh {n} (F min {f:.4g} N)" for n, f in r.opening)
        raise CheckFailed(
            f"check failed: {what} would pull on its teeth — the linear orbit is not the drive's response",
            r,
        )
    return r


def preload(
    case: Case,
    rpm: ArrayLike,
    *,
    mesh_phase: Optional[ArrayLike] = None,
    mesh: Optional[str] = None,
    check: bool = True,
) -> PreloadResult:
    """Pre-load sizing: the pre-load magnitude (N m) that keeps every mesh closed.

    Per speed the feasible interval [P_lo, P_hi] (``.required`` = P_lo, ``.upper`` = P_hi;
    NaN where no pre-load works), the empty bands with their edges and reason, and the largest
    required pre-load outside them. With ``mesh_phase`` (γ values of mesh ``mesh``, mesh cycles)
    the same over speed × phase and the best placement (``.largest``).

    Args:
        rpm: input-body speeds (rpm), strictly increasing.
        check: (sweep only) raise :class:`CheckFailed` when the case's pre-load does not keep
            every mesh closed at every speed (the CLI's exit 1).

    ``to_json()`` is ``strutt preload CASE --rpm … [--mesh-phase …] --json``.
    """
    g = None if mesh_phase is None else _f64("mesh_phase", mesh_phase)
    r = _strutt.preload(case, _f64("rpm", rpm), g, mesh)
    if check and r.case_preload_sufficient is False:
        raise CheckFailed(
            f"check failed: the case's pre-load {case.preload:.4g} N m does not keep every mesh closed at every speed of the sweep",
            r,
        )
    return r


def grid(min: float, max: float, n: int, periodic: bool = False) -> _np.ndarray:
    """The values of the CLI's axis ``MIN:MAX:N``: n points from min to max inclusive, or
    (``periodic``, a phase axis) n points of [min, max) — bit for bit the CLI's values."""
    return _strutt.grid(float(min), float(max), int(n), bool(periodic))
