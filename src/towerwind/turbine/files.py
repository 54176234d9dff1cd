"""Turbine description files (YAML): reading, writing, built-ins.

File format (YAML, SI units, angles in degrees)::

    name: windpact-1.5mw
    description: ...
    air_density: 1.225            # kg/m^3
    rotor:
      n_blades: 3
      hub_radius: 1.75            # m
      tip_radius: 35.0            # m
      radius: [...]               # m, element centres from rotor centre
      element_length: [...]       # m, optional
      chord: [...]                # m
      twist_deg: [...]            # deg
      airfoil_id: [...]           # 0-based index into airfoils
      precone_deg: 0.0
      precurve: [...]             # m, optional: out-of-plane offset per station, + downwind
      precurve_angle_deg: [...]   # deg, optional: local cant (default the precurve's slope)
      shaft_tilt_deg: 5.0
      overhang: 3.3               # m, apex upwind of tower axis
      hub_height: 84.29           # m
      airfoils:
        - name: s818_2703
          alpha_deg: [...]        # or: polar_file: airfoil2.csv (alpha_deg, cl, cd[, cm])
          cl: [...]
          cd: [...]
          unsteady: {alpha0_deg: -3.0, c_nalpha: 6.2, cd0: 0.008}   # optional: AeroDyn UA
    drivetrain: {gearbox_ratio, rotor_inertia, generator_inertia, generator_efficiency, ...}
    tower: {height, base_height, station_fraction, mass_density, fa_stiffness, ...}
    nacelle: {nacelle_mass, hub_mass, hub_inertia, ...}
    blade_structure: {span_fraction, mass_density, flap_stiffness, edge_stiffness, ...}
    controller: {rated_power, rated_rotor_speed_rpm, ...}
    aero_options: {drag_in_axial_induction: true, ...}

The field names are those of the dataclasses in :mod:`towerwind.turbine.model`;
unknown keys are rejected with the key named.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from towerwind.exceptions import TurbineError
from towerwind.turbine.model import (
    Airfoil,
    BladeStructure,
    Controller,
    Drivetrain,
    Nacelle,
    Rotor,
    Tower,
    Turbine,
)

__all__ = [
    "BUILTIN_TURBINES",
    "builtin_turbine_path",
    "read_polar_csv",
    "read_turbine_yaml",
    "turbine_from_dict",
    "write_turbine_yaml",
]

BUILTIN_TURBINES: dict[str, str] = {
    "windpact-1.5mw": "windpact-1.5mw.yaml",
    "nrel-5mw": "nrel-5mw.yaml",
}


def builtin_turbine_path(name: str) -> Path:
    """Path of the YAML file of a built-in turbine (copy it to make your own)."""
    key = name.lower()
    if key not in BUILTIN_TURBINES:
        raise TurbineError(
            f"unknown built-in turbine {name!r}; available: {', '.join(sorted(BUILTIN_TURBINES))}"
        )
    ref = resources.files("towerwind.turbine") / "data" / BUILTIN_TURBINES[key]
    return Path(str(ref))


def _check_keys(cls: type, data: dict[str, Any], where: str, extra: tuple[str, ...] = ()) -> None:
    if not isinstance(data, dict):
        raise TurbineError(f"{where} must be a mapping, got {type(data).__name__}")
    allowed = {f.name for f in dataclasses.fields(cls)} | set(extra)
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise TurbineError(
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; "
            f"allowed: {', '.join(sorted(allowed - {'source'}))}"
        )


def _build(cls: type, data: dict[str, Any], where: str, **overrides: Any):
    _check_keys(cls, data, where, extra=tuple(overrides))
    kwargs = {k: v for k, v in data.items() if k != "source"}
    kwargs.update(overrides)
    required = [
        f.name
        for f in dataclasses.fields(cls)
        if f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING  # type: ignore[misc]
        and f.name not in kwargs
    ]
    if required:
        raise TurbineError(f"{where}: missing required key(s) {', '.join(map(repr, required))}")
    try:
        return cls(**kwargs, source=where)
    except TurbineError:
        raise
    except (TypeError, ValueError) as exc:
        raise TurbineError(f"{where}: {exc}") from exc


def read_polar_csv(path: str | Path, name: str | None = None) -> Airfoil:
    """Read a polar CSV with header ``alpha_deg,cl,cd[,cm]``.

    Raises
    ------
    TurbineError
        Missing file, missing columns or invalid polar (named with the file).
    """
    p = Path(path)
    if not p.is_file():
        raise TurbineError(f"polar file not found: {p}")
    try:
        data = np.genfromtxt(p, delimiter=",", names=True)
    except ValueError as exc:
        raise TurbineError(f"{p}: cannot parse polar CSV ({exc})") from exc
    cols = data.dtype.names or ()
    for c in ("alpha_deg", "cl", "cd"):
        if c not in cols:
            raise TurbineError(f"{p}: missing column {c!r} (have {', '.join(cols)})")
    return Airfoil(
        name=name or p.stem,
        alpha_deg=np.atleast_1d(data["alpha_deg"]),
        cl=np.atleast_1d(data["cl"]),
        cd=np.atleast_1d(data["cd"]),
        cm=np.atleast_1d(data["cm"]) if "cm" in cols else None,
        source=str(p),
    )


def turbine_from_dict(data: dict[str, Any], *, source: str = "", base_dir: Path | None = None
                      ) -> Turbine:
    """Build a :class:`Turbine` from the mapping of a YAML description."""
    where = source or "turbine"
    _check_keys(Turbine, data, where)
    for key in ("name", "rotor", "drivetrain", "tower", "nacelle", "controller"):
        if key not in data:
            raise TurbineError(f"{where}: missing required section {key!r}")
    rd = dict(data["rotor"])
    afs = rd.pop("airfoils", None)
    if not afs:
        raise TurbineError(f"{where}: rotor.airfoils: missing or empty")
    airfoils = []
    for i, af in enumerate(afs):
        w = f"{where}: rotor.airfoils[{i}]"
        if not isinstance(af, dict):
            raise TurbineError(f"{w} must be a mapping")
        if "polar_file" in af:
            pf = Path(af["polar_file"])
            if not pf.is_absolute() and base_dir is not None:
                pf = base_dir / pf
            a = read_polar_csv(pf, name=af.get("name"))
            if af.get("unsteady") is not None:
                a = a.replace(unsteady=af["unsteady"])
            airfoils.append(a)
        else:
            airfoils.append(_build(Airfoil, af, w))
    rotor = _build(Rotor, rd, f"{where}: rotor", airfoils=tuple(airfoils))
    bs = data.get("blade_structure")
    return Turbine(
        name=str(data["name"]),
        rotor=rotor,
        drivetrain=_build(Drivetrain, data["drivetrain"], f"{where}: drivetrain"),
        tower=_build(Tower, data["tower"], f"{where}: tower"),
        nacelle=_build(Nacelle, data["nacelle"], f"{where}: nacelle"),
        controller=_build(Controller, data["controller"], f"{where}: controller"),
        blade_structure=None if bs is None else _build(BladeStructure, bs,
                                                       f"{where}: blade_structure"),
        air_density=data.get("air_density", 1.225),
        description=str(data.get("description", "")),
        aero_options=dict(data.get("aero_options", {}) or {}),
        source=where,
    )


def read_turbine_yaml(path: str | Path) -> Turbine:
    """Read a turbine description YAML file."""
    p = Path(path)
    if not p.is_file():
        raise TurbineError(f"turbine file not found: {p}")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise TurbineError(f"{p}: invalid YAML ({exc})") from exc
    return turbine_from_dict(data, source=str(p), base_dir=p.parent)


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items() if x is not None}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float):
        return float(f"{v:.10g}")
    return v


class _FlowDumper(yaml.SafeDumper):
    pass


def _repr_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(not isinstance(x, dict | list) for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowDumper.add_representer(list, _repr_list)


def write_turbine_yaml(turbine: Turbine, path: str | Path, header: str = "") -> Path:
    """Write ``turbine`` as a human-editable YAML description."""
    p = Path(path)
    d = turbine.to_dict()
    order = ["name", "description", "air_density", "rotor", "drivetrain", "tower", "nacelle",
             "blade_structure", "controller", "aero_options"]
    d = {k: d[k] for k in order if k in d and d[k] is not None}
    text = yaml.dump(_plain(d), Dumper=_FlowDumper, sort_keys=False, width=100)
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + text
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p
