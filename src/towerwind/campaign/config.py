"""Campaign description (YAML), validated with pydantic before any work is scheduled.

Minimal form::

    turbine: windpact-1.5mw
    duration: 120            # s per case
    wind_speeds: [14, 18]    # m/s
    turbulence_intensities: [0.12, 0.16]
    seeds: [1, 2]
    methods: [rls]

Every other key has a documented default (see :class:`CampaignConfig`). Unknown keys
are rejected with the key named. Alternatively ``openfast_files: [a.outb, ...]``
evaluates existing OpenFAST records instead of simulating.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from towerwind.exceptions import ConfigurationError
from towerwind.sysid.tower import RELIABLE_IDENTIFICATION_SECONDS
from towerwind.wind.fields import rotor_grid_width

__all__ = ["CampaignConfig", "CaseSpec", "IdentificationConfig", "default_methods",
           "load_campaign", "resolve_grid_width", "rotor_grid_width"]

KNOWN_METHODS = ("rls", "augmented", "fused", "fused-ekf", "rotor-ekf", "hub")
#: methods that hold the mean thrust from the tower channel's static level; an
#: accelerometer has none (ModelError "mean thrust is not observable" in every case)
STATIC_LEVEL_METHODS = ("rls", "augmented")
#: tower channels without a static response (acceleration)
NO_STATIC_LEVEL = ("YawBrTAxp",)
def default_methods(measurement: str) -> list[str]:
    """Methods run when the campaign gives none: ``rls``, or ``fused`` for an accelerometer."""
    return ["fused"] if measurement in NO_STATIC_LEVEL else ["rls"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class IdentificationConfig(_Strict):
    """The identification record the campaign's tower model is built from."""

    wind_speed: float = Field(18.0, gt=0, description="mean hub wind speed (m/s)")
    turbulence_intensity: float = Field(0.16, gt=0, lt=1)
    # identify_tower refuses under 120 s, and under 50 periods of the model's slowest mode
    # (124 s for the WindPACT); from 180 s its fits were reliable (docs/sysid.md, "Record
    # length"): say so when the campaign is loaded, not after its simulations
    duration: float = Field(600.0, description="simulated seconds (after spin-up), at "
                            f"least {RELIABLE_IDENTIFICATION_SECONDS:g}")
    seed: int = 9001
    prbs_amplitude_deg: float = Field(0.5, ge=0)
    order: int | Literal["auto"] = "auto"

    @field_validator("duration")
    @classmethod
    def _long_enough(cls, v: float) -> float:
        if not v >= RELIABLE_IDENTIFICATION_SECONDS:
            raise ValueError(
                f"{v:g} s is too short to identify the tower model on: at least "
                f"{RELIABLE_IDENTIFICATION_SECONDS:g} s is needed (shorter records leave too "
                "few periods of the slowest tower mode or misplace it, docs/sysid.md "
                "\"Record length\"); set identification.duration to 180 or more")
        return v


class NoiseConfig(_Strict):
    """Sensor noise (white, RMS) added before estimation."""

    deflection_m: float = Field(0.001, ge=0)
    acceleration_mps2: float = Field(0.08, ge=0)
    moment_Nm: float = Field(0.0, ge=0)


class CampaignConfig(_Strict):
    """A matrix of turbulent cases × estimator methods.

    Attributes
    ----------
    turbine : str
        Built-in name or path to a turbine YAML / OpenFAST ``.fst``.
    duration : float (s)
        Evaluated length of each case (the spin-up is simulated in addition).
    wind_speeds : list of float (m/s)
        Mean hub-height wind speeds; each must lie within the turbine's
        cut-in..cut-out range.
    turbulence_intensities : list of float (-)
        Longitudinal turbulence intensities (fractions, e.g. 0.16).
    seeds : list of int
        Turbulence seeds (IEC DLC 1.2 uses 6 per wind-speed bin).
    methods : list of str
        Estimator methods (default ``[rls]``; ``[fused]`` with ``YawBrTAxp``, where
        ``rls`` and ``augmented`` are refused): ``rls`` (thesis KF+RLS), ``augmented``,
        ``fused`` (the fused EKF with the dynamic correction of the campaign's
        calibration; the filter without it, ``fused-ekf``, is then added as the
        ablation), ``fused-ekf``, ``rotor-ekf``; the hub anemometer is always reported
        as a baseline.
    measurement : str
        Tower channel the estimator uses (``TTDspFA``, ``YawBrTAxp``, ``TwrBsMyt``).
    spinup : float (s)
        Simulated time discarded at the start of each case (default 30 s).
    dt : float (s)
        Simulation and estimator sample time (default 0.01 s).
    shear_exponent : float
        Power-law shear exponent (default 0.2).
    grid_points : int
        Turbulence grid points per side (default 15).
    grid_width : float (m), optional
        Side of the square turbulence grid; default sized to the rotor
        (:func:`rotor_grid_width`: 120 m, thesis Table 5.1, or ``ceil(2.3 R)`` for a
        larger rotor, 145 m for the NREL 5 MW). Must cover the rotor and stay above
        the ground.
    save_netcdf : bool
        Also write each case's record and estimates as NetCDF.
    openfast_files : list of path, optional
        Evaluate these OpenFAST records instead of simulating (the matrix keys
        are then ignored).
    identification_file : path, optional
        Identify the tower model and calibrate the aero surface on this record
        (e.g. an OpenFAST run with a perturbed pitch) instead of a simulated one.
    model : path, optional
        Use this identified tower model (JSON); the aero calibration is still fitted
        on the identification record.
    identification : mapping
        The simulated identification record (``wind_speed`` 18 m/s, TI 0.16,
        ``duration`` 600 s, ``seed``, ``prbs_amplitude_deg`` 0.5, ``order`` auto).
    noise : mapping
        Sensor noise RMS: ``deflection_m`` 0.001, ``acceleration_mps2`` 0.08,
        ``moment_Nm`` 0.
    """

    turbine: str
    # seconds per simulated case; with openfast_files the scored window after the 60-s
    # start-up (default: the whole record)
    duration: float | None = Field(None, gt=0)
    wind_speeds: list[float] = Field(default_factory=list)
    turbulence_intensities: list[float] = Field(default_factory=lambda: [0.16])
    seeds: list[int] = Field(default_factory=lambda: [1])
    methods: list[str] = Field(default_factory=lambda: ["rls"])
    measurement: Literal["TTDspFA", "YawBrTAxp", "TwrBsMyt"] = "TTDspFA"
    spinup: float = Field(30.0, ge=0)
    dt: float = Field(0.01, gt=0, le=0.1)
    shear_exponent: float = 0.2
    grid_points: int = Field(15, ge=3, le=64)
    # None: sized to the turbine's rotor by load_campaign (rotor_grid_width)
    grid_width: float | None = Field(None, gt=0)
    save_netcdf: bool = False
    identification: IdentificationConfig = Field(default_factory=IdentificationConfig)
    noise: NoiseConfig = Field(default_factory=NoiseConfig)
    openfast_files: list[Path] = Field(default_factory=list)
    identification_file: Path | None = None
    model: Path | None = None

    @model_validator(mode="before")
    @classmethod
    def _methods_for_measurement(cls, data: Any) -> Any:
        # the default `rls` cannot run on an accelerometer: default to `fused` there
        if isinstance(data, dict) and "methods" not in data:
            data = {**data, "methods": default_methods(data.get("measurement", "TTDspFA"))}
        return data

    @model_validator(mode="after")
    def _duration_and_files(self) -> CampaignConfig:
        if self.duration is None and not self.openfast_files:
            raise ValueError("missing required key 'duration' (seconds per simulated case)")
        # a record that is not there is named now, not as a traceback of the first case
        for key in ("identification_file", "model"):
            p = getattr(self, key)
            if p is not None and not Path(p).is_file():
                raise ValueError(f"{key} {str(p)!r} is not a file")
        return self

    @model_validator(mode="after")
    def _methods_observable(self) -> CampaignConfig:
        bad = [m for m in self.methods if m in STATIC_LEVEL_METHODS]
        if self.measurement in NO_STATIC_LEVEL and bad:
            raise ValueError(
                f"methods {bad} cannot run with measurement {self.measurement}: rls and "
                "augmented need a tower channel with a static level (TTDspFA, TwrBsMyt) to "
                "hold the mean thrust, an accelerometer sees only its fluctuations; with "
                f"{self.measurement} use methods: [fused] (and fused-ekf, rotor-ekf)")
        return self

    @field_validator("turbulence_intensities")
    @classmethod
    def _ti_range(cls, v: list[float]) -> list[float]:
        for ti in v:
            if not 0 < ti < 1:
                raise ValueError(f"turbulence intensity {ti} must be a fraction in (0, 1) "
                                 "(e.g. 0.16 for 16 %)")
        return v

    @field_validator("methods")
    @classmethod
    def _methods_known(cls, v: list[str]) -> list[str]:
        if not v:
            raise ValueError("at least one method is needed")
        bad = [m for m in v if m not in KNOWN_METHODS]
        if bad:
            raise ValueError(f"unknown method(s) {bad}; known: {list(KNOWN_METHODS)}")
        return v

    def cases(self) -> list[CaseSpec]:
        """The case matrix, in a stable order."""
        if self.openfast_files:
            return [CaseSpec(openfast_file=str(p)) for p in self.openfast_files]
        return [
            CaseSpec(wind_speed=u, turbulence_intensity=ti, seed=s)
            for u in self.wind_speeds
            for ti in self.turbulence_intensities
            for s in self.seeds
        ]


class CaseSpec(_Strict):
    """One case: a simulated turbulent condition or an OpenFAST record."""

    wind_speed: float | None = None
    turbulence_intensity: float | None = None
    seed: int | None = None
    openfast_file: str | None = None

    def label(self) -> str:
        if self.openfast_file:
            return Path(self.openfast_file).stem
        return (f"U{self.wind_speed:g}_TI{100 * self.turbulence_intensity:g}_s{self.seed}")


def _format_errors(exc: ValidationError, source: str) -> str:
    lines = []
    for e in exc.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "(top level)"
        if e["type"] == "extra_forbidden":
            lines.append(f"unknown key {loc!r}")
        elif e["type"] == "missing":
            lines.append(f"missing required key {loc!r}")
        else:
            msg = e["msg"].removeprefix("Value error, ")
            # a check across keys (methods x measurement) names its keys itself
            lines.append(msg if not e["loc"] else f"{loc}: {msg}")
    return f"{source}: invalid campaign: " + "; ".join(lines)


def load_campaign(source: str | Path | dict[str, Any]) -> CampaignConfig:
    """Read and validate a campaign (YAML path or mapping), including turbine checks.

    Raises
    ------
    ConfigurationError
        Unknown keys, missing keys, empty seed list, unknown turbine, a wind speed
        outside the turbine's cut-in..cut-out range, ... — before any work starts.
    """
    if isinstance(source, dict):
        data, where = source, "campaign"
    else:
        p = Path(source)
        if not p.is_file():
            raise ConfigurationError(f"campaign file not found: {p}")
        try:
            data = yaml.safe_load(p.read_text()) or {}
        except yaml.YAMLError as exc:
            raise ConfigurationError(f"{p}: invalid YAML ({exc})") from exc
        where = str(p)
        base = p.parent
        if isinstance(data, dict):
            data = dict(data)
            if data.get("openfast_files"):
                data["openfast_files"] = [
                    str(f if Path(f).is_absolute() else base / f) for f in data["openfast_files"]
                ]
            for k in ("identification_file", "model"):
                if data.get(k) and not Path(data[k]).is_absolute():
                    data[k] = str(base / data[k])
    if not isinstance(data, dict):
        raise ConfigurationError(f"{where}: a campaign must be a mapping of keys")
    try:
        cfg = CampaignConfig(**data)
    except ValidationError as exc:
        raise ConfigurationError(_format_errors(exc, where)) from None
    if not cfg.openfast_files:
        if not cfg.wind_speeds:
            raise ConfigurationError(f"{where}: wind_speeds is empty; give at least one (m/s)")
        if not cfg.seeds:
            raise ConfigurationError(f"{where}: seeds is empty; give at least one seed "
                                     "(IEC DLC 1.2 uses 6 per wind speed)")
        if not cfg.turbulence_intensities:
            raise ConfigurationError(f"{where}: turbulence_intensities is empty")
    else:
        missing = [str(f) for f in cfg.openfast_files if not Path(f).is_file()]
        if cfg.identification_file is None and cfg.model is None:
            raise ConfigurationError(f"{where}: openfast_files needs identification_file "
                                     "(a record to identify the tower on) or model")
        if missing:
            raise ConfigurationError(f"{where}: openfast_files not found: {missing}")
    from towerwind.turbine import load_turbine

    try:
        turbine = load_turbine(cfg.turbine)
    except ValueError as exc:
        raise ConfigurationError(f"{where}: turbine: {exc}") from None
    cfg = _with_grid_width(cfg, turbine, where)
    c = turbine.controller
    for u in cfg.wind_speeds:
        if not c.cut_in_wind_speed <= u <= c.cut_out_wind_speed:
            raise ConfigurationError(
                f"{where}: wind speed {u:g} m/s is outside the operating range of "
                f"{turbine.name} (cut-in {c.cut_in_wind_speed:g} .. cut-out "
                f"{c.cut_out_wind_speed:g} m/s)"
            )
    return cfg


def _with_grid_width(cfg: CampaignConfig, turbine: Any, where: str = "campaign"
                     ) -> CampaignConfig:
    """`cfg` with its turbulence grid sized to the rotor, or its given size checked.

    The wind field must cover the rotor disk (the simulator refuses it otherwise, after
    the identification has been simulated) and must not reach the ground.
    """
    radius, hub = float(turbine.rotor.tip_radius), float(turbine.rotor.hub_height)
    if cfg.grid_width is None:
        return cfg.model_copy(update={"grid_width": rotor_grid_width(radius)})
    if cfg.grid_width < 2 * radius:
        raise ConfigurationError(
            f"{where}: grid_width {cfg.grid_width:g} m does not cover the rotor of "
            f"{turbine.name} (diameter {2 * radius:g} m); use at least {2 * radius:g} m, "
            f"or leave grid_width out for {rotor_grid_width(radius):g} m")
    if cfg.grid_width >= 2 * hub:
        raise ConfigurationError(
            f"{where}: grid_width {cfg.grid_width:g} m around the hub at {hub:g} m reaches "
            f"below ground; use less than {2 * hub:g} m")
    return cfg


def resolve_grid_width(cfg: CampaignConfig) -> CampaignConfig:
    """`cfg` with ``grid_width`` set (for a config built without :func:`load_campaign`)."""
    if cfg.grid_width is not None:
        return cfg
    from towerwind.turbine import load_turbine

    return _with_grid_width(cfg, load_turbine(cfg.turbine))
