"""Orchestration of ``towerwind demo``: settings, stages with cache and progress, the report.

Two sources of records:

* **simulated** (default): the built-in reduced-order simulator runs an identification
  record (closed loop, pitch perturbed by a +-0.5 deg random binary signal, thesis
  §3.5.2) and the thesis's two turbulent tests (Table 5.1);
* **OpenFAST** (``openfast=DIR``): ``.outb``/``.out``/``.nc``/``.csv`` records in DIR
  (and its sub-folders) with their TurbSim ``.bts`` or ``*_wind_u.npz`` fields;
  identification on a record whose name contains ``PRBS`` (else the first), estimation
  on the others.

Output directory::

    DIR/status.json      {"complete": false, ...} while running, true at the end
    DIR/summary.json     every number (written before report.html)
    DIR/report.html      self-contained report, written last and atomically
    DIR/<stage>/...      the files of each stage (figures, NetCDF, model JSON)
    DIR/.cache/...       finished stages keyed on their inputs (re-runs reuse them)
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from towerwind._cache import atomic_write_text, file_digest
from towerwind.demo import stages as st
from towerwind.demo.cache import StageCache
from towerwind.exceptions import InputDataError
from towerwind.wind.fields import rotor_grid_width

__all__ = ["DemoResult", "DemoSettings", "discover_openfast", "run_demo"]

_RECORD_SUFFIXES = (".outb", ".out", ".nc", ".csv", ".parquet")


@dataclass(frozen=True)
class TestCase:
    """One turbulent estimation test (thesis Table 5.1)."""

    name: str
    wind_speed: float
    turbulence_intensity: float
    seed: int


@dataclass(frozen=True)
class DemoSettings:
    """Every setting of a demo run (its hash keys the stage cache).

    Use :meth:`default` or :meth:`quick`; all durations in s, angles in deg.
    """

    turbine: str = "windpact-1.5mw"
    quick: bool = False
    duration: float = 1000.0
    id_duration: float = 1000.0
    spinup: float = 30.0
    warmup: float = 30.0
    dt: float = 0.01
    id_wind_speed: float = 18.0
    id_turbulence_intensity: float = 0.15
    id_seed: int = 2803
    prbs_amplitude_deg: float = 0.5
    prbs_clock_s: float = 0.2
    tests: tuple[TestCase, ...] = (TestCase("test1", 18.0, 0.16, 5101),
                                   TestCase("test2", 25.0, 0.12, 5102))
    grid_width: float = 120.0
    grid_points: int = 15
    field_dt: float = 0.05
    shear_exponent: float = 0.2
    decimate: int = 2
    order: str = "auto"
    sysid_method: str = "n4sid"
    methods: tuple[str, ...] = ("rls", "augmented", "rotor-ekf", "fused-ekf", "fused-dyn")
    nn_hidden_layer_sizes: tuple[int, ...] = (24, 24, 24, 24, 24)
    nn_max_iter: int = 400
    nn_samples: int = 40000
    tsr: tuple[float, ...] = tuple(np.linspace(2.0, 14.0, 40).round(6).tolist())
    pitch: tuple[float, ...] = tuple(np.linspace(-2.0, 30.0, 40).round(6).tolist())
    openfast_t_min: float = 60.0
    openfast_t_max: float | None = None
    estimation_seed: int = 0
    figure_estimates: tuple[str, ...] | None = None

    @classmethod
    def default(cls, turbine: str = "windpact-1.5mw") -> DemoSettings:
        """The thesis-sized run: 1000-s records (≈ 5-8 min on 2 cores)."""
        return cls(turbine=turbine)

    @classmethod
    def quick_settings(cls, turbine: str = "windpact-1.5mw") -> DemoSettings:
        """Short tests (200 s), a smaller network and surface (≈ 1 min).

        The identification record is 300 s: with 200 s (170 s after spin-up) the
        automatic order choice of the NREL 5 MW, whose tower mode is slow (0.32 Hz),
        ended unstable on some turbulence seeds (the held-out last quarter is then
        only ≈ 13 tower periods).
        """
        return cls(turbine=turbine, quick=True, duration=200.0, id_duration=300.0,
                   figure_estimates=("RtAeroFxh_rls_est", "RtVAvgxh_rls-nn_est",
                                     "RtVAvgxh_fused-dyn_est"),
                   nn_max_iter=120, nn_samples=6000,
                   tsr=tuple(np.linspace(2.0, 14.0, 25).round(6).tolist()),
                   pitch=tuple(np.linspace(-2.0, 30.0, 25).round(6).tolist()),
                   openfast_t_max=260.0)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able settings."""
        return dataclasses.asdict(self)


@dataclass
class DemoResult:
    """What :func:`run_demo` produced."""

    out_dir: Path
    summary: dict[str, Any]
    complete: bool
    seconds: float
    stages: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def report_path(self) -> Path:
        """The report (exists only when complete)."""
        return self.out_dir / "report.html"


# --------------------------------------------------------------------------- progress
class _Progress:
    """Per-stage progress lines with elapsed times (rich), plus a live status line."""

    def __init__(self, enabled: bool, n_stages: int) -> None:
        from rich.console import Console

        self.enabled = enabled
        self.console = Console(stderr=True, highlight=False)
        self.n = n_stages
        self.i = 0
        self.t0 = time.perf_counter()
        self._status = None
        self._text = ""

    def start(self, label: str):
        self.i += 1
        if not self.enabled:
            return None
        self._text = label
        self._status = self.console.status(self._label + " ...")
        self._status.__enter__()
        return self

    @property
    def _label(self) -> str:
        # built when shown: the OpenFAST chain learns its stage count in its first stage
        return f"[{self.i}/{self.n}] {self._text}"

    def update(self, text: str) -> None:
        if self._status is not None:
            self._status.update(f"{self._label}: {text}")

    def done(self, seconds: float, cached: bool) -> None:
        if self._status is not None:
            self._status.__exit__(None, None, None)
            self._status = None
        if self.enabled:
            how = "[dim](cached)[/]" if cached else ""
            self.console.print(f"[green]✓[/] {self._label} {seconds:6.1f} s {how}  "
                               f"[dim]elapsed {time.perf_counter() - self.t0:6.1f} s[/]")

    def fail(self, exc: BaseException) -> None:
        if self._status is not None:
            self._status.__exit__(None, None, None)
            self._status = None
        if self.enabled:
            self.console.print(f"[red]✗[/] {self._label}: {exc}")

    def note(self, text: str) -> None:
        if self.enabled:
            self.console.print(text)


class _Stages:
    """Run stages through the cache, timing each."""

    def __init__(self, out: Path, progress: _Progress, status: Callable[[], None]) -> None:
        self.cache = StageCache(out / ".cache")
        self.progress = progress
        self.timings: dict[str, dict[str, Any]] = {}
        self.dirs: dict[str, Path] = {}
        self.keys: dict[str, str] = {}
        self._status = status

    def run(self, name: str, title: str, key_inputs: dict[str, Any],
            fn: Callable[..., dict[str, Any]], /, **kwargs: Any) -> dict[str, Any]:
        key = self.cache.key(name, key_inputs)
        self.keys[name] = key
        self.dirs[name] = self.cache.directory(name, key)
        self.progress.start(title)
        t0 = time.perf_counter()
        res = self.cache.load(name, key)
        cached = res is not None
        if res is None:
            work = self.cache.prepare(name, key)
            if "progress" in kwargs and kwargs["progress"] is None:
                kwargs["progress"] = (lambda done, total:
                                      self.progress.update(f"{done:.0f}/{total:.0f} s simulated"))
            try:
                res = fn(work, **kwargs)
            except BaseException as exc:
                self.progress.fail(exc)
                raise
            self.cache.store(name, key, res)
            res = self.cache.load(name, key)
        seconds = time.perf_counter() - t0
        self.progress.done(seconds, cached)
        self.timings[name] = {"label": title, "seconds": seconds, "cached": cached, "key": key}
        self._status()
        return res

    def path(self, name: str, file: str) -> str:
        return str(self.dirs[name] / file)


def _turbine_token(turbine: str) -> str:
    p = Path(turbine)
    return f"{p.name}:{file_digest(p)}" if p.is_file() else turbine.lower()


def _reference_name(turbine_obj) -> str | None:
    """Which built-in (and so which OpenFAST reference table) a turbine is, physically.

    By fingerprint (blades, tip radius, hub height, rated power and speed within 2 %), not
    by name or radius alone: the NREL 2.8-127 has the 5 MW's 63-m rotor and got the 5 MW's
    OpenFAST modes in its report.
    """
    from towerwind.turbine import BUILTIN_TURBINES
    from towerwind.turbine.identity import same_turbine

    return next((name for name in sorted(BUILTIN_TURBINES)
                 if same_turbine(name, turbine_obj)[0]), None)


# --------------------------------------------------------------------------- OpenFAST input
@dataclass
class OpenFastCase:
    """One OpenFAST record found in the input folder."""

    name: str
    record: Path
    field: Path | None
    deck: Path | None
    prbs: bool
    mean_wind: float | None = None


def _find_field(rec: Path) -> Path | None:
    stem = rec.stem
    for cand in (rec.with_suffix(".bts"), rec.parent / f"{stem}_wind_u.npz"):
        if cand.is_file():
            return cand
    return None


def discover_openfast(folder: str | Path) -> list[OpenFastCase]:
    """Records in ``folder`` and its direct sub-folders, with their fields and decks.

    Raises
    ------
    InputDataError
        The folder does not exist or holds no record.
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputDataError(f"--openfast {root}: not a directory")
    files: list[Path] = []
    for d in [root, *sorted(p for p in root.iterdir() if p.is_dir())]:
        for p in sorted(d.iterdir()):
            if p.is_file() and p.suffix.lower() in _RECORD_SUFFIXES and not p.name.startswith("."):
                if p.suffix.lower() == ".nc" and p.name.endswith("_field.nc"):
                    continue
                files.append(p)
    # one record per case: prefer the OpenFAST binary over text exports of the same run
    by_stem: dict[tuple[Path, str], Path] = {}
    for p in files:
        k = (p.parent, p.stem)
        if k not in by_stem or _RECORD_SUFFIXES.index(p.suffix.lower()) < \
                _RECORD_SUFFIXES.index(by_stem[k].suffix.lower()):
            by_stem[k] = p
    cases = []
    for (parent, stem), p in sorted(by_stem.items(), key=lambda kv: str(kv[1])):
        decks = sorted((parent / "input_deck").glob("*.fst")) if (parent / "input_deck").is_dir() \
            else []
        cases.append(OpenFastCase(stem, p, _find_field(p), decks[0] if decks else None,
                                  "prbs" in stem.lower()))
    if not cases:
        raise InputDataError(f"--openfast {root}: no record ({', '.join(_RECORD_SUFFIXES)}) "
                             "in the folder or its sub-folders")
    return cases


def _case_family(name: str) -> str | None:
    """Built-in turbine a record's name points to (the shared reference runs' naming)."""
    n = name.lower()
    if "wp1.5" in n or "windpact" in n or n.startswith("wp_"):
        return "windpact-1.5mw"
    if "nrel5mw" in n or "5mw" in n:
        return "nrel-5mw"
    return None


def _select_turbine_cases(cases: list[OpenFastCase], turbine: str | None
                          ) -> tuple[list[OpenFastCase], str | None]:
    """Keep the records of one turbine: that of --turbine, the only one, or the thesis's."""
    families = {_case_family(c.name) for c in cases} - {None}
    if turbine:
        from towerwind.turbine import load_turbine

        family = _reference_name(load_turbine(turbine))
    elif len(families) == 1:
        family = families.pop()
    elif "windpact-1.5mw" in families:
        family = "windpact-1.5mw"  # the thesis's turbine when the folder mixes turbines
    else:
        family = None
    if family is None:
        return cases, None
    kept = [c for c in cases if _case_family(c.name) in (family, None)]
    return kept or cases, family


def _record_use(found: list[OpenFastCase], cases: list[OpenFastCase],
                id_case: OpenFastCase, est_cases: list[OpenFastCase], family: str | None,
                turbine: str | None) -> dict[str, list[dict[str, str]]]:
    """Which records the run uses (and for what) and which it skips, with the reason.

    A folder mixing turbines keeps one turbine's records (one tower model serves one
    turbine); dropping the others without a word would look like a complete run.
    """
    why_family = ("--turbine" if turbine else
                  "the thesis's turbine, the folder mixes turbines" if len(
                      {_case_family(c.name) for c in found} - {None}) > 1 else
                  "the records' names")
    used = []
    for c in cases:
        roles = (["identification"] if c is id_case else []) + (
            ["estimation"] if c in est_cases else [])
        used.append({"record": str(c.record), "use": " + ".join(roles)})
    skipped = [{"record": str(c.record),
                "reason": f"a {_case_family(c.name)} record (by its name), the run is on "
                          f"the {family} ({why_family}); one tower model serves one turbine"}
               for c in found if c not in cases]
    return {"used": used, "skipped": skipped}


def _record_use_lines(records: dict[str, list[dict[str, str]]]) -> list[str]:
    n_used, n_skip = len(records["used"]), len(records["skipped"])
    lines = [f"records: {n_used} used, {n_skip} skipped"]
    lines += [f"  used    {r['record']} ({r['use']})" for r in records["used"]]
    lines += [f"  skipped {r['record']}: {r['reason']}" for r in records["skipped"]]
    return lines


def _openfast_turbine(cases: list[OpenFastCase], turbine: str | None, family: str | None):
    """Turbine of the records: --turbine, else a deck (built-in controller), else by name."""
    from towerwind.exceptions import TurbineError
    from towerwind.turbine import list_builtin_turbines, load_turbine

    if turbine:
        return load_turbine(turbine), turbine
    decks = [c.deck for c in sorted(cases, key=lambda c: not c.prbs) if c.deck is not None]
    options = [{}] + ([{"controller": load_turbine(family).controller}] if family else [])
    for deck in decks:
        for kw in options:
            try:
                return load_turbine(deck, **kw), str(deck)
            except (TurbineError, OSError, ValueError):
                continue
    if family and family in list_builtin_turbines():
        return load_turbine(family), family
    raise InputDataError("cannot tell the turbine of the OpenFAST records (no readable "
                         "input_deck/*.fst, name not recognised): pass --turbine NAME|.yaml|.fst")


def _check_openfast_records(cases: list[OpenFastCase], id_case: OpenFastCase,
                            t_max: float | None, turbine: Any = None) -> None:
    """Read every record once: missing channels name the channel and the file, and a
    record that cannot be the turbine's is refused now, not after the identification."""
    from towerwind.estimate.pipeline import check_record_plausibility
    from towerwind.io import require_channels

    for c in cases:
        ds = st.open_record(c.record, t_max=t_max)
        need = set(st.pl.ESTIMATION_CHANNELS)
        if c is id_case:
            need |= set(st.pl.IDENTIFICATION_CHANNELS) | {"RtAeroMxh"}
        require_channels(ds, sorted(need), source=str(c.record))
        if turbine is not None:
            check_record_plausibility(ds, turbine)
        if "Wind1VelX" in ds:
            c.mean_wind = float(np.mean(ds["Wind1VelX"].values[ds["time"].values >= 60.0]))
        elif "RtVAvgxh" in ds:
            c.mean_wind = float(np.mean(ds["RtVAvgxh"].values))


# --------------------------------------------------------------------------- main entry
def run_demo(out_dir: str | Path, *, quick: bool = False, openfast: str | Path | None = None,
             turbine: str | None = None, progress: bool = True,
             settings: DemoSettings | None = None) -> DemoResult:
    """Run the whole chain and write the report directory.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Report directory (created); finished stages in ``out_dir/.cache`` are reused.
    quick : bool
        Short records (200-s tests, a 300-s identification record) and a smaller
        network: about a minute.
    openfast : str or pathlib.Path, optional
        Folder of OpenFAST records (see module docstring) instead of the simulator.
    turbine : str, optional
        Built-in name, ``.yaml`` or ``.fst``; default ``windpact-1.5mw`` when
        simulating, inferred from the records with ``openfast``.
    progress : bool
        Print one line per stage with its elapsed time (rich, to stderr).
    settings : DemoSettings, optional
        Full settings (overrides `quick` and `turbine`).

    Returns
    -------
    DemoResult

    Raises
    ------
    InputDataError
        Unusable OpenFAST folder (no record, a channel missing: named with the file).
    """
    from towerwind.demo.report import build_report
    from towerwind.turbine import load_turbine

    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if settings is None:
        base = turbine or "windpact-1.5mw"
        settings = DemoSettings.quick_settings(base) if quick else DemoSettings.default(base)
    state: dict[str, Any] = {"complete": False, "started_utc": _utc(), "stages": {}}

    def write_status() -> None:
        state["stages"] = {k: {kk: vv for kk, vv in v.items() if kk != "label"}
                           for k, v in runner.timings.items()}
        state["elapsed_s"] = time.perf_counter() - t_start
        atomic_write_text(out / "status.json", json.dumps(state, indent=1))

    # A report or summary left by an earlier run would look finished while this one is
    # not (its summary.json says "complete": true); both are written again at the end
    (out / "report.html").unlink(missing_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    n_stages = 9 + 2 * len(settings.tests) if openfast is None else 8
    prog = _Progress(progress, n_stages)
    runner = _Stages(out, prog, write_status)
    write_status()
    try:
        if openfast is None:
            t = load_turbine(settings.turbine)
            results = _simulated_chain(runner, settings, t)
        else:
            results = _openfast_chain(runner, settings, Path(openfast), turbine, prog)
    except BaseException as exc:
        state["error"] = f"{type(exc).__name__}: {exc}"
        write_status()
        raise
    prog.start("report")
    t0 = time.perf_counter()
    summary = build_report(out, results, settings, runner, started=t_start)
    prog.done(time.perf_counter() - t0, False)
    state["complete"] = True
    state["finished_utc"] = _utc()
    write_status()
    prog.note(f"report: {out / 'report.html'}  ({time.perf_counter() - t_start:.1f} s)")
    return DemoResult(out, summary, True, time.perf_counter() - t_start, dict(runner.timings))


def _utc() -> str:
    import datetime as dt

    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def _common_stages(runner: _Stages, settings: DemoSettings, t, token: str,
                   ref_name: str | None) -> dict[str, Any]:
    res: dict[str, Any] = {}
    res["aero"] = runner.run("aero", "aerodynamic surfaces C_P, C_T",
                             {"turbine": token, "tsr": settings.tsr, "pitch": settings.pitch},
                             st.aero_stage, turbine=t, tsr=settings.tsr, pitch=settings.pitch)
    res["modal"] = runner.run("modal", "simulator modal analysis", {"turbine": token},
                              st.modal_stage, turbine=t, reference_turbine=ref_name)
    nn = dict(hidden_layer_sizes=list(settings.nn_hidden_layer_sizes),
              max_iter=settings.nn_max_iter, n_samples=settings.nn_samples, seed=0)
    res["inverse"] = runner.run("inverse", "inverse aerodynamics (neural network)",
                                {"turbine": token, **nn}, st.inverse_stage, turbine=t, **nn)
    return res


def _simulated_chain(runner: _Stages, s: DemoSettings, t) -> dict[str, Any]:
    token = _turbine_token(s.turbine)
    ref_name = _reference_name(t)
    res = _common_stages(runner, s, t, token, ref_name)
    # the thesis's 120-m field covers a 70-m rotor; a larger rotor gets a field that covers it
    grid_width = rotor_grid_width(t.rotor.tip_radius, minimum=s.grid_width)
    common = dict(spinup=s.spinup, dt=s.dt, grid_width=grid_width, grid_points=s.grid_points,
                  field_dt=s.field_dt, shear_exponent=s.shear_exponent,
                  prbs_clock_s=s.prbs_clock_s)
    sim_cases = [("identification", s.id_wind_speed, s.id_turbulence_intensity, s.id_duration,
                  s.id_seed, s.prbs_amplitude_deg)]
    sim_cases += [(c.name, c.wind_speed, c.turbulence_intensity, s.duration, c.seed, 0.0)
                  for c in s.tests]
    res["records"] = {}
    for name, u, ti, dur, seed, amp in sim_cases:
        kw = dict(wind_speed=u, ti=ti, duration=dur, seed=seed, prbs_amplitude_deg=amp, **common)
        label = (f"simulate {name}: {u:g} m/s, TI {100 * ti:g} %, {dur:g} s"
                 + (f", PRBS ±{amp:g}°" if amp else ""))
        res["records"][name] = runner.run(f"sim_{name}", label, {"turbine": token, **kw},
                                          st.simulate_stage, turbine=t, progress=None, **kw)
    rec = {name: runner.path(f"sim_{name}", "record.nc") for name, *_ in sim_cases}
    tmin = s.spinup
    fa_hz = (res["modal"]["tower_fa"] or {}).get("frequency_hz")
    fa2_hz = (res["modal"]["tower_fa2"] or {}).get("frequency_hz")
    res["bem"] = runner.run("bem", "BEM thrust against the simulator",
                            {"turbine": token, "record": runner.keys["sim_identification"],
                             "t_min": tmin},
                            st.bem_stage, turbine=t, record=rec["identification"], t_min=tmin,
                            t_max=None, label="simulator")
    val = [c.name for c in s.tests]
    id_kw = dict(t_min=tmin, t_max=None, decimate=s.decimate, order=s.order,
                 method=s.sysid_method, near_hz=fa_hz, second_near_hz=fa2_hz)
    res["identify"] = runner.run(
        "identify", "identify the tower model (N4SID)",
        {"turbine": token, "record": runner.keys["sim_identification"],
         "validation": [runner.keys[f"sim_{v}"] for v in val], **id_kw},
        st.identify_stage, turbine=t, record=rec["identification"],
        validation=[rec[v] for v in val], **id_kw)
    model = runner.path("identify", "model.json")
    inverse = runner.path("inverse", "inverse.npz")
    res["tests"] = {}
    for c in s.tests:
        res["tests"][c.name] = _estimate_and_evaluate(
            runner, s, t, token, c.name, rec[c.name], runner.keys[f"sim_{c.name}"],
            runner.path(f"sim_{c.name}", "field_u.nc"), model, inverse, res,
            t_min=s.spinup + s.warmup, t_max=None,
            label=f"{c.name} ({c.wind_speed:g} m/s, TI {100 * c.turbulence_intensity:g} %)",
            blade_hz=(res["modal"]["blade_flap"] or {}).get("frequency_hz"))
        res["tests"][c.name]["case"] = {**res["records"][c.name]["case"],
                                        "stats": res["records"][c.name]["stats"]}
    res["mode"] = "simulated"
    res["turbine"] = {"name": t.name, "source": s.turbine, "reference": ref_name}
    return res


def _estimate_and_evaluate(runner: _Stages, s: DemoSettings, t, token: str, name: str,
                           record: str, record_key: str, field_path: str | None, model: str,
                           inverse: str, res: dict[str, Any], *, t_min: float,
                           t_max: float | None, label: str, blade_hz: float | None
                           ) -> dict[str, Any]:
    ekw = dict(methods=list(s.methods), t_max=t_max, seed=s.estimation_seed,
               calibration=res["identify"]["calibration"])
    est = runner.run(f"estimate_{name}", f"estimate {label}: {', '.join(s.methods)}",
                     {"turbine": token, "record": record_key, "model": runner.keys["identify"],
                      "inverse": runner.keys["inverse"], **ekw},
                     st.estimate_stage, turbine=t, record=record, model=model, inverse=inverse,
                     **ekw)
    fa = res["identify"].get("tower_fa") or {}
    vkw = dict(t_min=t_min, tower_fa_hz=fa.get("frequency_hz"), blade_hz=blade_hz,
               title=f"towerwind demo: {label}",
               figure_estimates=list(s.figure_estimates) if s.figure_estimates else None)
    ev = runner.run(f"evaluate_{name}", f"evaluate {label}",
                    {"turbine": token, "estimates": runner.keys[f"estimate_{name}"],
                     "field": field_path is not None and Path(field_path).name, **vkw},
                    st.evaluate_stage, turbine=t,
                    estimates=runner.path(f"estimate_{name}", "estimates.nc"),
                    field=field_path, **vkw)
    return {"estimate": est, "evaluation": ev, "label": label}


def _openfast_chain(runner: _Stages, s: DemoSettings, folder: Path, turbine: str | None,
                    prog: _Progress) -> dict[str, Any]:
    prog.start("read the OpenFAST records")
    t0 = time.perf_counter()
    found = discover_openfast(folder)
    # records of different turbines cannot share one tower model
    cases, family = _select_turbine_cases(found, turbine)
    t, tsource = _openfast_turbine(cases, turbine, family)
    ref_name = _reference_name(t)
    id_case = next((c for c in cases if c.prbs), cases[0])
    est_cases = [c for c in cases if c is not id_case] or [id_case]
    records = _record_use(found, cases, id_case, est_cases, family, turbine)
    # read, aero, modal, inverse, BEM, identify, then estimate + evaluate per record, report
    prog.n = 6 + 2 * len(est_cases) + 1
    for line in _record_use_lines(records):
        prog.note(line)
    if records["skipped"] and not prog.enabled:  # the progress lines list them otherwise
        import warnings

        warnings.warn(f"--openfast {folder}: skipped " + "; ".join(
            f"{Path(r['record']).name} ({r['reason']})" for r in records["skipped"]),
            stacklevel=2)
    t_max = s.openfast_t_max
    try:
        _check_openfast_records(cases, id_case, t_max, t)
    except BaseException as exc:
        prog.fail(exc)
        raise
    prog.done(time.perf_counter() - t0, False)
    token = (_turbine_token(tsource) if Path(tsource).is_file() or tsource.lower() in
             ("windpact-1.5mw", "nrel-5mw") else tsource)
    digests = {c.name: file_digest(c.record) for c in cases}
    res = _common_stages(runner, s, t, token, ref_name)
    tmin = s.openfast_t_min
    fa_hz = (res["modal"]["tower_fa"] or {}).get("frequency_hz")
    fa2_hz = (res["modal"]["tower_fa2"] or {}).get("frequency_hz")
    res["bem"] = runner.run("bem", "BEM thrust against OpenFAST RtAeroFxh",
                            {"turbine": token, "record": digests[id_case.name], "t_min": tmin,
                             "t_max": t_max},
                            st.bem_stage, turbine=t, record=str(id_case.record), t_min=tmin,
                            t_max=t_max, label="OpenFAST")
    val = [c for c in est_cases if c is not id_case]
    id_kw = dict(t_min=tmin, t_max=t_max, decimate=s.decimate, order=s.order,
                 method=s.sysid_method, near_hz=fa_hz, second_near_hz=fa2_hz)
    res["identify"] = runner.run(
        "identify", f"identify the tower model on {id_case.name}",
        {"turbine": token, "record": digests[id_case.name],
         "validation": [digests[c.name] for c in val], **id_kw},
        st.identify_stage, turbine=t, record=str(id_case.record),
        validation=[str(c.record) for c in val], **id_kw)
    model = runner.path("identify", "model.json")
    inverse = runner.path("inverse", "inverse.npz")
    res["tests"] = {}
    for c in est_cases:
        key = f"{digests[c.name]}:{file_digest(c.field) if c.field else ''}"
        res["tests"][c.name] = _estimate_and_evaluate(
            runner, s, t, token, c.name, str(c.record), key,
            str(c.field) if c.field else None, model, inverse, res, t_min=tmin + s.warmup,
            t_max=t_max, label=c.name, blade_hz=(res["modal"]["blade_flap"] or {}).get(
                "frequency_hz"))
        res["tests"][c.name]["case"] = {"record": str(c.record),
                                        "field": str(c.field) if c.field else None,
                                        "wind_speed": c.mean_wind, "prbs": c.prbs}
    res["records"] = {"identification": {"record": str(id_case.record),
                                         "field": str(id_case.field) if id_case.field else None,
                                         "wind_speed": id_case.mean_wind}}
    res["mode"] = "openfast"
    res["openfast_records"] = records
    res["openfast_dir"] = str(folder)
    res["turbine"] = {"name": t.name, "source": tsource, "reference": ref_name}
    return res
