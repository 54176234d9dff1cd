"""Build a :class:`~towerwind.turbine.model.Turbine` from an OpenFAST input deck.

The deck is parsed with ``openfast-io`` (NREL's reader) — no parser of our own.
What is taken from where:

- ElastoDyn: rotor geometry (NumBl, TipRad, HubRad, PreCone, ShftTilt, OverHang),
  tower height, masses and inertias, gearbox, drivetrain spring/damper.
- ElastoDyn tower file: distributed mass/stiffness, damping, mode-shape polynomials.
- ElastoDyn blade file: distributed blade mass and stiffness (blade flap mode,
  rotor inertia).
- AeroDyn15 and its blade file: aerodynamic stations (BlSpn, BlChord, BlTwist,
  BlAFID), air density, BEM options; airfoil polars from the AeroDyn airfoil files.
- ServoDyn: generator efficiency and, for the simple variable-speed law
  (VSContrl=1), the torque law. Pitch gains come from ``pitch.ipt`` next to the
  deck (PitchCntrl_ACH, PCMode=3; also for a pitch DLL, PCMode=5, with a warning);
  otherwise the caller must supply a controller (``controller=`` argument, or from
  the CLI ``towerwind turbine export DECK.fst --controller nrel-5mw --out t.yaml``).
  ServoDyn's ``DLL_InFile`` is never needed: when openfast-io cannot parse it as a
  ROSCO ``DISCON.IN`` (e.g. a PRBS pitch table) the deck is read without it.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from towerwind._json import finite_float
from towerwind.exceptions import TowerwindError, TurbineError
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

__all__ = ["TurbineWarning", "read_openfast_deck", "read_pitch_ipt"]


class TurbineWarning(UserWarning):
    """A turbine description was built on an assumption (named in the message)."""


#: openfast-io readers of modules that nothing in towerwind reads (offshore, BeamDyn,
#: structural control, the VSContrl = 3 table, AeroDisk)
_UNUSED_READERS = ("read_HydroDyn", "read_SeaState", "read_SubDyn", "read_ExtPtfm", "read_MAP",
                   "read_MoorDyn", "read_BeamDyn", "read_StC", "read_spd_trq", "read_AeroDisk")

#: ElastoDyn's platform degrees of freedom
_PLATFORM_DOFS = ("PtfmSgDOF", "PtfmSwDOF", "PtfmHvDOF", "PtfmRDOF", "PtfmPDOF", "PtfmYDOF")


def _skip_module(*args: Any, **kwargs: Any) -> None:
    return None


#: openfast-io readers towerwind needs, and what each reads
_USED_READERS = {
    "read_MainInput": "the main input file (.fst)",
    "read_ElastoDyn": "the ElastoDyn file",
    "read_ElastoDynBlade": "the ElastoDyn blade file",
    "read_ElastoDynTower": "the ElastoDyn tower file",
    "read_InflowWind": "the InflowWind file",
    "read_AeroDyn": "the AeroDyn file or its blade or airfoil files",
    "read_ServoDyn": "the ServoDyn file",
}


def _tracked(fn: Any, name: str, log: list[str]) -> Any:
    def call(*args: Any, **kwargs: Any) -> Any:
        log.append(name)
        out = fn(*args, **kwargs)
        log.pop()  # read: a later failure is not this reader's
        return out
    return call


def _openfast_io_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("openfast_io")
    except PackageNotFoundError:  # pragma: no cover - dependency is declared
        return "(unknown version)"


def _read_fst(path: Path) -> dict[str, Any]:
    # the filters are restored after the read: openfast-io's first read imports ORBIT,
    # which calls warnings.filterwarnings("default") for the whole process (turning the
    # libraries' deprecation notices back on and overriding the callers' filters)
    with warnings.catch_warnings():
        return _read_fst_unfiltered(path)


def _read_fst_unfiltered(path: Path) -> dict[str, Any]:
    try:
        from openfast_io.FAST_reader import InputReader_OpenFAST
    except ImportError as exc:  # pragma: no cover - dependency is declared
        raise TurbineError("reading OpenFAST decks needs the 'openfast-io' package") from exc
    reader = InputReader_OpenFAST()
    reader.FAST_InputFile = path.name
    reader.FAST_directory = str(path.parent)
    discon_error: list[str] = []
    read_discon = reader.read_DISCON_in

    def _read_discon_tolerant() -> None:
        # openfast-io parses ServoDyn's DLL_InFile as a ROSCO DISCON.IN whenever ROSCO is
        # installed; a DLL's own input file (e.g. a PRBS pitch table) is not one. The
        # controller gains are never taken from it here, so read the deck without it.
        try:
            read_discon()
        except Exception as exc:  # openfast-io/ROSCO raise bare exceptions
            reader.fst_vt.pop("DISCON_in", None)
            discon_error.append(f"{type(exc).__name__}: {exc}")

    reader.read_DISCON_in = _read_discon_tolerant
    # Modules towerwind never uses are not parsed: openfast-io fails on some published
    # decks there (the rosco wheel's IEA-15 MW monopile HydroDyn, BAR_10's BeamDyn blade),
    # and such a failure must not stop reading the rotor, tower and controller.
    for method in _UNUSED_READERS:
        if hasattr(reader, method):
            setattr(reader, method, _skip_module)
    reading: list[str] = []  # the module being read when openfast-io fails, for the message
    for method in _USED_READERS:
        if hasattr(reader, method):
            setattr(reader, method, _tracked(getattr(reader, method), method, reading))
    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink):
            reader.execute()
    except FileNotFoundError as exc:
        raise TurbineError(f"{path}: a file referenced by the deck is missing ({exc})") from exc
    except Exception as exc:  # openfast-io raises bare exceptions on bad decks
        where = _USED_READERS.get(reading[-1], reading[-1]) if reading else "the deck"
        raise TurbineError(
            f"{path}: openfast-io {_openfast_io_version()} could not read {where} ({exc}); "
            "a file written for another OpenFAST version than openfast-io reads (lines "
            "added or removed) fails this way") from exc
    if discon_error:
        reader.fst_vt["_discon_error"] = discon_error[0]
    return reader.fst_vt


def read_pitch_ipt(path: str | Path) -> dict[str, Any]:
    """Read a ``pitch.ipt`` file of OpenFAST's PitchCntrl_ACH routine.

    Returns the controller gains converted to SI (rad pitch per rad/s rotor speed).

    Returns
    -------
    dict
        ``set_point_rpm``, ``min_pitch_deg``, ``max_pitch_deg``, ``dt``, ``kp`` (s),
        ``ki`` (-), ``kd`` (s^2), ``derivative_filter_s``, and the gain-schedule
        table ``schedule_pitch_deg``/``schedule_factor``.
    """
    p = Path(path)
    if not p.is_file():
        raise TurbineError(f"pitch controller file not found: {p}")
    nums: list[list[float]] = []
    for line in p.read_text().splitlines()[1:]:
        vals = []
        for tok in line.split():
            if re.fullmatch(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?", tok):
                vals.append(float(tok))
            else:
                break
        if vals:
            nums.append(vals)
    try:
        ncsnt = int(nums[1][0])
        cn = [row[0] for row in nums[2 : 2 + ncsnt]]
        tfs = nums[2 + ncsnt :]
        tf1_num, tf1_den = tfs[1], tfs[2]
        tf2_num, tf2_den = tfs[4], tfs[5]
    except (IndexError, ValueError) as exc:
        raise TurbineError(f"{p}: not a PitchCntrl_ACH pitch.ipt file") from exc
    if tf1_den[0] != 0.0:
        raise TurbineError(f"{p}: transfer function #1 must be a pure integrator (den 0 + s)")
    rpm_to_rad = np.pi / 30.0
    deg = np.pi / 180.0
    gain = -cn[0]  # CNST(1) is the sign of the speed error convention
    ki = gain * tf1_num[0] / tf1_den[1] * deg / rpm_to_rad
    # TF2 = (n0 + n1 s) / (d0 + d1 s): proportional n0/d0, derivative n1/d0 filtered by d1/d0
    kp = gain * tf2_num[0] / tf2_den[0] * deg / rpm_to_rad
    kd = gain * tf2_num[1] / tf2_den[0] * deg / rpm_to_rad
    tau = tf2_den[1] / tf2_den[0]
    gs1, gs2, coef, expo = cn[6], cn[7], cn[8], cn[9]
    th = np.linspace(gs1, gs2, 25)
    fac = coef * th**expo
    return {
        "set_point_rpm": cn[1],
        "min_pitch_deg": cn[3],
        "max_pitch_deg": cn[4],
        "dt": cn[5],
        "kp": kp,
        "ki": ki,
        "kd": kd,
        "derivative_filter_s": tau,
        "schedule_pitch_deg": np.degrees(th),
        "schedule_factor": fac,
    }


def _table_by_header(path: Path, first_column: str, n_rows: int) -> dict[str, list[float]] | None:
    """Columns of an ElastoDyn distributed-properties table, named by its header line.

    openfast-io reads these tables by position, in the current column order. Decks written
    for older ElastoDyn versions carry more columns (``PitchAxis`` in the blade file,
    FAST 7's ``TwGJStif`` … in the tower file), which it would then read shifted.
    """
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return None
    for i, line in enumerate(lines):
        names = line.split()
        if names and names[0] == first_column:
            rows = [r.split() for r in lines[i + 2:i + 2 + n_rows]]
            try:
                values = [[float(x) for x in r[:len(names)]] for r in rows]
            except ValueError:
                return None
            if len(values) != n_rows or any(len(r) != len(names) for r in values):
                return None
            return {name: [r[j] for r in values] for j, name in enumerate(names)}
    return None


def _fix_shifted_table(table: dict[str, Any], path: Path, first_column: str,
                       count_key: str) -> None:
    cols = _table_by_header(path, first_column, int(table.get(count_key, 0) or 0))
    if cols is None:
        return
    for name, values in cols.items():
        if name in table:
            table[name] = values


def _ua_constants(t: dict[str, Any]) -> dict[str, float] | None:
    """The table's Beddoes-Leishman constants, or None where AeroDyn runs no UA on it.

    AeroDyn leaves UA off on airfoils with C_nalpha = 0 (cylinders). Constants left at
    "default" (AeroDyn then derives them from the table) are not reproduced here: such
    an airfoil keeps its static polar.
    """
    if not t.get("InclUAdata", False):
        return None
    a0, cna, cd0 = (finite_float(t.get(k)) for k in ("alpha0", "C_nalpha", "Cd0"))
    if a0 is None or cna is None or cd0 is None or cna <= 0.0:
        return None
    eta = finite_float(t.get("eta_e"))
    cut = finite_float(t.get("UACutout"))
    return {"alpha0_deg": a0, "c_nalpha": cna, "cd0": cd0,
            "eta_e": 1.0 if eta is None else eta, "cutout_deg": 45.0 if cut is None else cut}


def _blend_tables(lo: dict[str, Any], hi: dict[str, Any], w: float) -> dict[str, Any]:
    """(1 - w) lo + w hi (0 < w < 1) on the union of both tables' angles of attack."""
    alpha = np.union1d(np.asarray(lo["Alpha"], float), np.asarray(hi["Alpha"], float))
    out = dict(lo if w < 0.5 else hi)
    out["Alpha"] = alpha
    for key in ("Cl", "Cd", "Cm"):
        if lo.get(key) is None or hi.get(key) is None:
            out[key] = None
            continue
        a = np.interp(alpha, np.asarray(lo["Alpha"], float), np.asarray(lo[key], float))
        b = np.interp(alpha, np.asarray(hi["Alpha"], float), np.asarray(hi[key], float))
        out[key] = (1.0 - w) * a + w * b
    for key in ("alpha0", "C_nalpha", "Cd0"):
        a, b = finite_float(lo.get(key)), finite_float(hi.get(key))
        if a is not None and b is not None:
            out[key] = (1.0 - w) * a + w * b
    return out


def _table_at(tabs: list[dict[str, Any]], key: str, value: float, log: bool = False
              ) -> tuple[dict[str, Any], str]:
    """The airfoil table at ``value`` of ``key``, linear between the bracketing tables."""
    x = np.array([float(finite_float(t.get(key)) or 0.0) for t in tabs])
    if log and not np.all(x > 0):
        return tabs[0], f"table 1 (not every table gives its {key})"
    if log:
        x = np.log(np.maximum(x, 1.0))
        value = math.log(max(value, 1.0))
    order = np.argsort(x)
    xs = x[order]
    if value <= xs[0] or value >= xs[-1]:
        j = int(order[0] if value <= xs[0] else order[-1])
        return tabs[j], f"table {j + 1} ({key} {tabs[j].get(key)})"
    k = int(np.searchsorted(xs, value))
    lo, hi = int(order[k - 1]), int(order[k])
    w = (value - x[lo]) / (x[hi] - x[lo])
    if w == 0.0 or w == 1.0:
        j = lo if w == 0.0 else hi
        return tabs[j], f"table {j + 1} ({key} {tabs[j].get(key)})"
    return (_blend_tables(tabs[lo], tabs[hi], w),
            f"tables {lo + 1}-{hi + 1} blended at {key} {math.exp(value) if log else value:.3g}")


#: tip speed (m/s) at which the Reynolds number picks the tables of AFTabMod = 2 decks
_RE_TIP_SPEED = 80.0


def _select_tables(ad: dict[str, Any], reynolds: list[float | None]
                   ) -> tuple[list[dict], list[str]]:
    """One table per airfoil file, as AeroDyn's AFTabMod chooses it.

    AFTabMod 1 takes the first table; 3 interpolates on UserProp, here at 0 (no flap
    or other control input); 2 interpolates on the Reynolds number, here at each
    airfoil's Re for a tip speed of ``_RE_TIP_SPEED`` (the steady surfaces have no Re
    axis, so the choice is frozen and reported).
    """
    mode = int(finite_float(ad.get("AFTabMod")) or 1)
    chosen, notes = [], []
    for i, tabs in enumerate(ad["af_data"]):
        if len(tabs) == 1 or mode not in (2, 3):
            chosen.append(tabs[0])
            if len(tabs) > 1:
                notes.append(f"airfoil {i + 1}: first of {len(tabs)} tables (AFTabMod 1)")
            continue
        if mode == 3:
            t, note = _table_at(tabs, "UserProp", 0.0)
        else:
            re = reynolds[i]
            if re is None:
                t, note = tabs[0], "table 1 (no element uses it)"
            else:
                t, note = _table_at(tabs, "Re", re, log=True)
        chosen.append(t)
        notes.append(f"airfoil {i + 1}: {note}")
    return chosen, notes


def _element_reynolds(ad: dict[str, Any], radius: np.ndarray, chord: np.ndarray,
                      afid: np.ndarray, tip: float, fst: dict[str, Any]) -> list[float | None]:
    given = [x for x in (finite_float(ad.get("KinVisc")), finite_float(fst.get("KinVisc")))
             if x is not None and x > 0]
    nu = given[0] if given else 1.46e-5  # air at 15 deg C
    re = _RE_TIP_SPEED * radius / tip * chord / nu
    out: list[float | None] = []
    for i in range(len(ad["af_data"])):
        k = afid == i
        out.append(float(np.median(re[k])) if np.any(k) else None)
    return out


def _polars(ad: dict[str, Any], names: list[str],
            tables: list[dict[str, Any]] | None = None) -> tuple[Airfoil, ...]:
    out = []
    for i, tabs in enumerate(ad["af_data"]):
        t = tabs[0] if tables is None else tables[i]
        nm = Path(str(names[i]).strip('"')).stem if i < len(names) else f"airfoil{i + 1}"
        cm = t.get("Cm")
        if cm is not None:
            cm = np.asarray([np.nan if c is None else c for c in cm], float)
            if not np.all(np.isfinite(cm)) or np.allclose(cm, 0.0):
                cm = None
        out.append(
            Airfoil(
                name=nm,
                alpha_deg=np.asarray(t["Alpha"], float),
                cl=np.asarray(t["Cl"], float),
                cd=np.asarray(t["Cd"], float),
                cm=None if cm is None else np.asarray(cm, float),
                # openfast_io already converts the deck's Re (millions) to a plain number
                reynolds=float(t.get("Re", 0.0)) or None,
                unsteady=_ua_constants(t),
                source=f"AeroDyn airfoil {nm}",
            )
        )
    return tuple(out)


def _ua_mode_has_steady_state(ad: dict[str, Any]) -> bool:
    """True for AeroDyn's Beddoes-Leishman UA with the f lookup (UA_Mod 1-3, FLookup),
    whose steady state :func:`towerwind.aero.polars.ua_steady_polar` reproduces. Other
    UA models (4-7) keep the static polar here."""
    if "UA_Mod" in ad or "UAMod" in ad:
        mode = finite_float(ad.get("UA_Mod", ad.get("UAMod")))
    else:  # pre-v4 decks: AFAeroMod 2 is Beddoes-Leishman (UAMod in the airfoil files)
        mode = 3.0 if finite_float(ad.get("AFAeroMod")) == 2 else 0.0
    return mode in (1.0, 2.0, 3.0) and bool(ad.get("FLookup", True))


def _ua_radial_range(ad: dict[str, Any], airfoils: tuple[Airfoil, ...], afid: np.ndarray,
                     r_over_R: np.ndarray) -> tuple[tuple[Airfoil, ...], np.ndarray]:
    """Stations outside [UAStartRad, UAEndRad] (fractions of the tip radius) run no UA
    in AeroDyn: point them to static copies of their airfoils."""
    lo = finite_float(ad.get("UAStartRad")) or 0.0
    hi = finite_float(ad.get("UAEndRad"))
    hi = 1.0 if hi is None else hi
    outside = (r_over_R < lo - 1e-9) | (r_over_R > hi + 1e-9)
    if not outside.any():
        return airfoils, afid
    afs, afid = list(airfoils), afid.copy()
    static: dict[int, int] = {}
    for j in np.flatnonzero(outside):
        k = int(afid[j])
        if afs[k].unsteady is None:
            continue
        if k not in static:
            static[k] = len(afs)
            afs.append(afs[k].replace(unsteady=None, name=f"{afs[k].name} (no UA)"))
        afid[j] = static[k]
    return tuple(afs), afid


def read_openfast_deck(path: str | Path, *, name: str | None = None,
                       controller: Controller | None = None) -> Turbine:
    """Read an OpenFAST ``.fst`` deck into a :class:`Turbine`.

    Parameters
    ----------
    path : path to the ``.fst`` file
    name : str, optional
        Turbine name (default: the file stem).
    controller : Controller, optional
        Controller settings to use; required when the deck's controller is a DLL
        whose gains cannot be read (e.g. the NREL 5MW baseline DISCON).

    Raises
    ------
    TurbineError
        Missing files, unsupported options or unreadable controller settings.
    """
    p = Path(path)
    if not p.is_file():
        raise TurbineError(f"OpenFAST deck not found: {p}")
    if p.suffix.lower() != ".fst":
        raise TurbineError(f"{p}: expected an OpenFAST .fst file")
    v = _read_fst(p)
    try:
        return _turbine_from_deck(v, p, name, controller)
    except TowerwindError:
        raise  # already says what is wrong
    except (ValueError, TypeError, KeyError, IndexError) as exc:
        # openfast-io keeps a value it cannot parse as text (or leaves an entry out):
        # name it rather than fail inside the conversion
        what = f"entry {exc} missing" if isinstance(exc, KeyError) else str(exc)
        raise TurbineError(f"{p}: a value of the deck is not what OpenFAST expects ({what}); "
                           "check the ElastoDyn, AeroDyn and ServoDyn files it names") from exc


def _turbine_from_deck(v: dict[str, Any], p: Path, name: str | None,
                       controller: Controller | None) -> Turbine:
    ed, edt, edb = v["ElastoDyn"], v["ElastoDynTower"], v["ElastoDynBlade"]
    ad, adb = v["AeroDyn"], v["AeroDynBlade"]
    srv = v["ServoDyn"]
    if isinstance(edb, list):
        edb = edb[0]
    if isinstance(adb, list):
        adb = adb[0]
    fst = v.get("Fst", {})
    if int(fst.get("MHK", 0) or 0) != 0:
        raise TurbineError(f"{p}: a marine hydrokinetic deck (MHK = {fst['MHK']}); towerwind "
                           "models wind turbines in air")
    if not ad or not adb or "af_data" not in ad:
        raise TurbineError(f"{p}: the deck has no AeroDyn15 module (CompAero must be 2)")
    if not ed or not edt:
        raise TurbineError(f"{p}: the deck has no full ElastoDyn module (CompElast = "
                           f"{fst.get('CompElast')}); towerwind needs ElastoDyn's tower and "
                           "drivetrain (CompElast 1 or 2)")
    if not edb or "BlFract" not in edb:
        raise TurbineError(
            f"{p}: ElastoDyn's blade file {ed.get('BldFile1', '')!s} is missing; towerwind "
            "takes the blade's mass and stiffness from it, also when the deck runs BeamDyn "
            "(CompElast = 2)")
    _warn_unmodelled(p, fst, ed, ad)
    ed_dir = (p.parent / str(fst.get("EDFile", "")).strip("\"'")).parent
    _fix_shifted_table(edb, ed_dir / str(ed.get("BldFile1", "")).strip("\"'"), "BlFract",
                       "NBlInpSt")
    _fix_shifted_table(edt, ed_dir / str(ed.get("TwrFile", "")).strip("\"'"), "HtFract",
                       "NTwInpSt")
    src = str(p)
    nb = int(ed["NumBl"])
    rh, rt = float(ed["HubRad"]), float(ed["TipRad"])
    span = np.asarray(adb["BlSpn"], float)
    radius = rh + span
    # AeroDyn nodes sit on root and tip; keep them as stations with half-cell lengths.
    afid = np.asarray(adb["BlAFID"], int) - 1
    tables, table_notes = _select_tables(
        ad, _element_reynolds(ad, radius, np.asarray(adb["BlChord"], float), afid, rt, fst))
    if table_notes:
        warnings.warn(f"{p}: airfoil files with several tables (AFTabMod = "
                      f"{ad.get('AFTabMod')}): " + "; ".join(table_notes[:6])
                      + ("; ..." if len(table_notes) > 6 else ""), TurbineWarning, stacklevel=2)
    airfoils = _polars(ad, list(ad.get("AFNames", [])), tables)
    ua_on = _ua_mode_has_steady_state(ad)
    if ua_on:
        airfoils, afid = _ua_radial_range(ad, airfoils, afid, radius / rt)
    tilt = -float(ed["ShftTilt"])  # ElastoDyn: negative ShftTilt tilts the rotor up
    twr_top = float(ed["TowerHt"])
    hub_height = twr_top + float(ed["Twr2Shft"]) + (-float(ed["OverHang"])) * np.sin(
        np.radians(tilt)
    )
    rotor = Rotor(
        n_blades=nb,
        hub_radius=rh,
        tip_radius=rt,
        radius=radius,
        chord=np.asarray(adb["BlChord"], float),
        twist_deg=np.asarray(adb["BlTwist"], float),
        airfoil_id=afid,
        airfoils=airfoils,
        precone_deg=float(ed.get("PreCone(1)", 0.0)),
        precurve=np.asarray(adb.get("BlCrvAC", np.zeros(span.size)), float),
        # AeroDyn orients its elements by BlCrvAng, not by the slope of BlCrvAC (which
        # on the NREL 5MW deck only places the aerodynamic centre)
        precurve_angle_deg=np.asarray(adb["BlCrvAng"], float) if "BlCrvAng" in adb else None,
        shaft_tilt_deg=tilt,
        overhang=-float(ed["OverHang"]),
        hub_height=hub_height,
        source=f"{src}: rotor",
    )
    # blade structure and rotor inertia (about the shaft, precone neglected)
    bfrac = np.asarray(edb["BlFract"], float)
    bmass = np.asarray(edb["BMassDen"], float) * float(edb.get("AdjBlMs", 1.0))
    blade = BladeStructure(
        span_fraction=bfrac,
        mass_density=bmass,
        flap_stiffness=np.asarray(edb["FlpStff"], float) * float(edb.get("AdjFlSt", 1.0)),
        edge_stiffness=np.asarray(edb["EdgStff"], float) * float(edb.get("AdjEdSt", 1.0)),
        flap_damping_ratio=float(edb["BldFlDmp1"]) / 100.0,
        edge_damping_ratio=float(edb["BldEdDmp1"]) / 100.0,
        integration_elements=int(ed["BldNodes"]),
        source=f"{src}: blade_structure",
    )
    rotor_inertia = nb * blade.inertia_about_axis(rt - rh, rh) + float(ed["HubIner"])
    tower = Tower(
        height=twr_top,
        base_height=float(ed.get("TowerBsHt", 0.0)),
        station_fraction=np.asarray(edt["HtFract"], float),
        mass_density=np.asarray(edt["TMassDen"], float) * float(edt.get("AdjTwMa", 1.0)),
        fa_stiffness=np.asarray(edt["TwFAStif"], float) * float(edt.get("AdjFASt", 1.0)),
        ss_stiffness=np.asarray(edt["TwSSStif"], float) * float(edt.get("AdjSSSt", 1.0)),
        fa_damping_ratio=(float(edt["TwrFADmp1"]) / 100, float(edt["TwrFADmp2"]) / 100),
        ss_damping_ratio=(float(edt["TwrSSDmp1"]) / 100, float(edt["TwrSSDmp2"]) / 100),
        fa_mode_shapes=np.array([edt["TwFAM1Sh"], edt["TwFAM2Sh"]], float),
        ss_mode_shapes=np.array([edt["TwSSM1Sh"], edt["TwSSM2Sh"]], float),
        source=f"{src}: tower",
    )
    nacelle = Nacelle(
        nacelle_mass=float(ed["NacMass"]),
        hub_mass=float(ed["HubMass"]),
        hub_inertia=float(ed["HubIner"]),
        nacelle_yaw_inertia=float(ed["NacYIner"]),
        nacelle_cm=(float(ed["NacCMxn"]), float(ed["NacCMzn"])),
        tower_to_shaft=float(ed["Twr2Shft"]),
        yaw_bearing_mass=float(ed.get("YawBrMass", 0.0)),
        source=f"{src}: nacelle",
    )
    gen_eff = float(srv.get("GenEff", 100.0)) / 100.0
    drivetrain = Drivetrain(
        gearbox_ratio=float(ed["GBRatio"]),
        rotor_inertia=rotor_inertia,
        generator_inertia=float(ed["GenIner"]),
        generator_efficiency=gen_eff,
        gearbox_efficiency=float(ed.get("GBoxEff", 100.0)) / 100.0,
        torsional_stiffness=float(ed["DTTorSpr"]) if ed.get("DrTrDOF", True) else 0.0,
        torsional_damping=float(ed["DTTorDmp"]) if ed.get("DrTrDOF", True) else 0.0,
        source=f"{src}: drivetrain",
    )
    if controller is None:
        try:
            controller = _controller_from_deck(v, p, drivetrain, rt)
        except TurbineError as err:
            controller = _builtin_controller_for(p, rotor, drivetrain, twr_top, str(err))
            if controller is None:
                raise
    aero_options = {
        "tip_loss": bool(ad.get("TipLoss", True)),
        "hub_loss": bool(ad.get("HubLoss", True)),
        "tangential_induction": bool(ad.get("TanInd", True)),
        "drag_in_axial_induction": bool(ad.get("AIDrag", True)),
        "drag_in_tangential_induction": bool(ad.get("TIDrag", True)),
        "unsteady_steady_state": ua_on,
    }
    return Turbine(
        name=name or p.stem,
        rotor=rotor,
        drivetrain=drivetrain,
        tower=tower,
        nacelle=nacelle,
        controller=controller,
        blade_structure=blade,
        air_density=_air_density(ad, v),
        description=f"read from OpenFAST deck {p.name}",
        aero_options=aero_options,
        source=src,
    )


def _warn_unmodelled(p: Path, fst: dict[str, Any], ed: dict[str, Any],
                     ad: dict[str, Any]) -> None:
    """Warn of what the deck runs that the turbine model leaves out or takes elsewhere."""
    notes = []
    parts = [name for key, name in (("CompSub", "SubDyn"), ("CompHydro", "HydroDyn"),
                                    ("CompMooring", "mooring"))
             if int(fst.get(key, 0) or 0) != 0]
    dofs = [d for d in _PLATFORM_DOFS if bool(ed.get(d, False))]
    if dofs:
        parts.append("platform DOFs " + ", ".join(dofs))
    if parts:
        notes.append(
            f"the deck has {' and '.join(parts)}; towerwind's tower is ElastoDyn's, clamped "
            f"at TowerBsHt = {float(ed.get('TowerBsHt', 0.0)):g} m, so its built frequencies "
            "leave the substructure out (identify the tower from the deck's records with "
            "'towerwind identify', which include it)")
    off = [d for d in ("TwFADOF1", "TwFADOF2") if d in ed and not bool(ed[d])]
    if off:
        notes.append(f"the deck's tower fore-aft DOFs are off ({', '.join(off)} = False): its "
                     "OpenFAST records carry no tower motion to identify or estimate from; "
                     "towerwind's turbine keeps the flexible tower")
    if finite_float(ad.get("Wake_Mod", ad.get("WakeMod"))) == 3:
        notes.append("the deck's AeroDyn runs OLAF (free vortex wake, Wake_Mod = 3); "
                     "towerwind's aerodynamics are the steady BEM of the same blade, so expect "
                     "them to differ from the deck's records: calibrate on those records")
    if int(fst.get("CompElast", 1) or 1) == 2:
        notes.append("the deck's blades are BeamDyn's (CompElast = 2); the blade mass and "
                     "stiffness here come from ElastoDyn's blade file "
                     f"{str(ed.get('BldFile1', '')).strip(chr(34))}, which OpenFAST then does "
                     "not use: check that it describes the same blade")
    for note in notes:
        warnings.warn(f"{p}: {note}", TurbineWarning, stacklevel=4)


#: structural quantities that must agree (relative) for a deck to be taken as a built-in
_SAME_STRUCTURE_RTOL = 0.01


def _builtin_controller_for(p: Path, rotor: Rotor, drivetrain: Drivetrain,
                            tower_height: float, reason: str) -> Controller | None:
    """The controller of the built-in turbine whose rotor, drivetrain and tower the deck has.

    A DLL controller's gains cannot be read from a deck; when the deck *is* a built-in
    turbine (the NREL 5MW deck with its baseline DISCON), that turbine's controller,
    which is the DLL's, is used, with a warning that says so. None when no built-in fits.
    """
    from towerwind.turbine import BUILTIN_TURBINES, load_turbine

    def close(a: float, b: float) -> bool:
        return abs(a - b) <= _SAME_STRUCTURE_RTOL * max(abs(a), abs(b), 1e-12)

    for name in sorted(BUILTIN_TURBINES):
        b = load_turbine(name)
        same = (rotor.n_blades == b.rotor.n_blades
                and all(close(x, y) for x, y in (
                    (rotor.tip_radius, b.rotor.tip_radius),
                    (rotor.hub_radius, b.rotor.hub_radius),
                    (rotor.hub_height, b.rotor.hub_height),
                    (tower_height, b.tower.height),
                    (drivetrain.gearbox_ratio, b.drivetrain.gearbox_ratio),
                    (drivetrain.rotor_inertia, b.drivetrain.rotor_inertia),
                    (drivetrain.generator_inertia, b.drivetrain.generator_inertia))))
        if same:
            why = reason.split(" Give the controller yourself")[0]
            warnings.warn(
                f"{why} The deck's rotor, drivetrain and tower are those of the built-in "
                f"turbine {name!r}, so that turbine's controller "
                f"({b.controller.rated_power / 1e6:g} MW, "
                f"{b.controller.rated_rotor_speed_rpm:g} rpm rated) is used. If the DLL is "
                f"another controller: {_controller_hint(p)}",
                TurbineWarning, stacklevel=4)
            return b.controller
    return None


def _controller_hint(p: Path) -> str:
    return (
        "Give the controller yourself: in Python read_openfast_deck(..., controller=...) "
        "(e.g. load_turbine('nrel-5mw').controller); from the command line export the deck "
        f"with another turbine's controller, `towerwind turbine export {p} --controller "
        "nrel-5mw --out turbine.yaml` (a built-in name or a turbine .yaml), check/edit the "
        "controller section of turbine.yaml, and pass --turbine turbine.yaml."
    )


def _dll_note(srv: dict[str, Any], v: dict[str, Any], p: Path) -> str:
    dll = srv.get("DLL_FileName")
    infile = srv.get("DLL_InFile")
    note = ""
    if dll:
        note += f" DLL_FileName={Path(str(dll)).name!r}"
    if infile and Path(str(infile)).name.lower() != "unused":
        note += f", DLL_InFile={Path(str(infile)).name!r}"
        if _rosco_file(v, p) is None:
            # openfast-io skips a missing DLL_InFile silently: say so, rather than let it
            # look like a file that is not ROSCO's
            servo = str(v.get("Fst", {}).get("ServoFile", "")).strip("\"'")
            where = p.parent / Path(servo).parent / str(infile).strip("\"'")
            note += f" (file not found: {where}; a ROSCO DISCON.IN there gives the controller)"
        elif v.get("_discon_error"):
            note += " (not a ROSCO DISCON.IN; not used)"
        elif v.get("DISCON_in"):
            note += " (a ROSCO DISCON.IN that towerwind could not use)"
    return note


def _air_density(ad: dict[str, Any], v: dict[str, Any]) -> float:
    """AeroDyn's ``AirDens``; ``"default"`` (newer AeroDyn) means the .fst's ``AirDens``."""
    for value in (ad.get("AirDens"), v.get("Fst", {}).get("AirDens"), 1.225):
        try:
            return float(str(value).strip("\"'"))
        except (TypeError, ValueError):
            continue
    return 1.225


def _rosco_file(v: dict[str, Any], p: Path) -> Path | None:
    """ServoDyn's ``DLL_InFile`` when it is a file (relative to ServoDyn's input file)."""
    infile = v["ServoDyn"].get("DLL_InFile")
    if not infile or Path(str(infile)).name.lower() == "unused":
        return None
    servo = str(v.get("Fst", {}).get("ServoFile", "")).strip("\"'")
    for base in (p.parent / Path(servo).parent, p.parent):
        cand = base / str(infile).strip("\"'")
        if cand.is_file():
            return cand
    return None


def _controller_from_rosco(v: dict[str, Any], p: Path, dt: Drivetrain,
                           tip_radius: float) -> Controller | None:
    """The controller of a ROSCO DLL from its DISCON.IN, with a warning of what is approximated."""
    from towerwind.turbine.rosco import controller_from_discon, is_rosco_discon, read_discon

    path = _rosco_file(v, p)
    if path is None:
        return None
    values = read_discon(path)
    if not is_rosco_discon(values):
        return None
    step = v["ServoDyn"].get("DLL_DT", "default")
    try:
        step = float(step)
    except (TypeError, ValueError):
        step = float(v.get("Fst", {}).get("DT", 0.01))
    try:
        ctrl, notes = controller_from_discon(values, gearbox_ratio=dt.gearbox_ratio,
                                             tip_radius=tip_radius, dt=step, source=str(path))
    except TurbineError as exc:
        raise TurbineError(f"{p}: its ROSCO controller cannot be used: {exc}. "
                           f"{_controller_hint(p)}") from None
    warnings.warn(
        f"{p}: controller read from the ROSCO DISCON.IN {path.name} (rated "
        f"{ctrl.rated_power / 1e6:g} MW at {ctrl.rated_rotor_speed_rpm:.4g} rpm, exact); "
        "towerwind's baseline-style controller approximates the rest"
        + (f": {'; '.join(notes)}. " if notes else ". ") +
        "Estimation uses only the rated values; a simulation's closed loop is near ROSCO's, "
        "not equal to it", TurbineWarning, stacklevel=4)
    return ctrl


def _controller_from_deck(v: dict[str, Any], p: Path, dt: Drivetrain,
                          tip_radius: float) -> Controller:
    srv = v["ServoDyn"]
    vs = int(srv.get("VSContrl", 0))
    pc = int(srv.get("PCMode", 0))
    gen_eff = dt.generator_efficiency
    if vs == 5 and pc == 5:
        ctrl = _controller_from_rosco(v, p, dt, tip_radius)
        if ctrl is not None:
            return ctrl
    if vs != 1:
        raise TurbineError(
            f"{p}: ServoDyn VSContrl={vs} (torque from a DLL:{_dll_note(srv, v, p)}); its gains "
            f"cannot be read from the deck. {_controller_hint(p)}"
        )
    rated_gen_rpm = float(srv["VS_RtGnSp"])
    rated_tq = float(srv["VS_RtTq"])
    k = float(srv["VS_Rgn2K"])
    slip = float(srv["VS_SlPc"])
    kw: dict[str, Any] = {}
    ipt = p.parent / "pitch.ipt"
    if pc == 5 and ipt.is_file():
        # pitch from a Bladed-style DLL, with OpenFAST's PitchCntrl_ACH input next to
        # the deck (e.g. a DLL wrapping PitchCntrl_ACH plus a perturbation): take the
        # gains from it, and say so
        warnings.warn(
            f"{p}: ServoDyn PCMode=5 (pitch from a DLL:{_dll_note(srv, v, p)}); pitch gains "
            f"taken from {ipt.name} next to the deck (the PitchCntrl_ACH input), assuming "
            "the DLL applies it", TurbineWarning, stacklevel=3)
    if pc in (3, 5) and ipt.is_file():
        g = read_pitch_ipt(ipt)
        kw = {
            "rated_rotor_speed_rpm": g["set_point_rpm"],
            "min_pitch_deg": g["min_pitch_deg"],
            "max_pitch_deg": g["max_pitch_deg"],
            "pitch_kp": g["kp"],
            "pitch_ki": g["ki"],
            "pitch_kd": g["kd"],
            "pitch_derivative_filter_s": g["derivative_filter_s"],
            "gain_schedule_pitch_deg": g["schedule_pitch_deg"],
            "gain_schedule_factor": g["schedule_factor"],
            "dt": g["dt"],
        }
    else:
        dll = _dll_note(srv, v, p) if pc == 5 else ""
        raise TurbineError(
            f"{p}: pitch control PCMode={pc}{' (DLL:' + dll + ')' if dll else ''} without a "
            f"readable pitch.ipt next to the deck. {_controller_hint(p)}"
        )
    mech = rated_tq * rated_gen_rpm * np.pi / 30.0
    return Controller(
        rated_power=mech * gen_eff,
        rated_generator_torque=rated_tq,
        region2_gain=k,
        rated_slip_percent=slip,
        torque_mode="constant_torque",
        # PitchCntrl_ACH has no rate limit, actuator or speed filter of its own.
        max_pitch_rate_deg_s=30.0,
        pitch_actuator_time_constant=0.0,
        speed_filter_corner_hz=10.0,
        source=f"{p}: controller",
        **kw,
    )
