"""Known OpenFAST output channels: units as OpenFAST writes them and their meaning.

The table covers the channels of the shared OpenFAST v5 references
(``shared/data/openfast/README.md`` §3.1). Records may carry other channels; the
table is a reference for humans and a unit fallback, not a whitelist.
"""

from __future__ import annotations

from dataclasses import dataclass

from towerwind.exceptions import InputDataError

__all__ = [
    "CHANNELS",
    "SI_CONVERSIONS",
    "ChannelInfo",
    "channel_info",
    "si_conversion",
]


@dataclass(frozen=True)
class ChannelInfo:
    """One OpenFAST output channel.

    Attributes
    ----------
    name : str
        OpenFAST channel name (e.g. ``"RtAeroFxh"``).
    units : str
        Units exactly as OpenFAST writes them (``"kN"``, ``"kN-m"``, ``"m/s^2"``...).
    module : str
        OpenFAST module that writes it (ElastoDyn, AeroDyn, ServoDyn, InflowWind).
    meaning : str
        What the channel is, including the caveats that matter for towerwind.
    """

    name: str
    units: str
    module: str
    meaning: str


_TABLE: tuple[ChannelInfo, ...] = (
    ChannelInfo("Time", "s", "OpenFAST", "simulation time"),
    ChannelInfo("ConvIter", "-", "OpenFAST", "solver diagnostic: convergence iterations"),
    ChannelInfo("ConvError", "-", "OpenFAST", "solver diagnostic: convergence error"),
    ChannelInfo("NumUJac", "-", "OpenFAST", "solver diagnostic: Jacobian updates"),
    ChannelInfo("Wind1VelX", "m/s", "InflowWind",
                "undisturbed wind along x (downwind) at (0, 0, hub height), on the tower axis"),
    ChannelInfo("Wind1VelY", "m/s", "InflowWind", "undisturbed wind along y at the hub point"),
    ChannelInfo("Wind1VelZ", "m/s", "InflowWind", "undisturbed wind along z at the hub point"),
    ChannelInfo("BldPitch1", "deg", "ElastoDyn", "blade 1 pitch angle (actual)"),
    ChannelInfo("BlPitchC1", "deg", "ServoDyn", "blade 1 pitch angle command"),
    ChannelInfo("Azimuth", "deg", "ElastoDyn", "blade 1 azimuth (0 = up)"),
    ChannelInfo("RotSpeed", "rpm", "ElastoDyn", "rotor speed (low-speed shaft)"),
    ChannelInfo("GenSpeed", "rpm", "ElastoDyn", "generator speed (high-speed shaft)"),
    ChannelInfo("NacYaw", "deg", "ElastoDyn", "nacelle yaw angle"),
    ChannelInfo("TTDspFA", "m", "ElastoDyn",
                "tower-top fore-aft displacement relative to the undeflected tower, downwind +"),
    ChannelInfo("TTDspSS", "m", "ElastoDyn", "tower-top side-side displacement"),
    ChannelInfo("YawBrTAxp", "m/s^2", "ElastoDyn",
                "tower-top (yaw bearing) fore-aft translational acceleration"),
    ChannelInfo("YawBrTAyp", "m/s^2", "ElastoDyn",
                "tower-top (yaw bearing) side-side translational acceleration"),
    ChannelInfo("NcIMUTAxs", "m/s^2", "ElastoDyn", "nacelle IMU acceleration along the shaft"),
    ChannelInfo("TwrBsMyt", "kN-m", "ElastoDyn", "tower-base fore-aft bending moment"),
    ChannelInfo("TwrBsMxt", "kN-m", "ElastoDyn", "tower-base side-side bending moment"),
    ChannelInfo("RotThrust", "kN", "ElastoDyn",
                "shaft thrust at the rotor apex (LSShftFxa): includes rotor weight along the "
                "tilted shaft and inertial loads, NOT the aerodynamic thrust (use RtAeroFxh)"),
    ChannelInfo("RotTorq", "kN-m", "ElastoDyn", "shaft torque at the rotor apex (LSShftMxa)"),
    ChannelInfo("RotPwr", "kW", "ElastoDyn", "mechanical rotor power"),
    ChannelInfo("OoPDefl1", "m", "ElastoDyn", "blade 1 out-of-plane tip deflection"),
    ChannelInfo("IPDefl1", "m", "ElastoDyn", "blade 1 in-plane tip deflection"),
    ChannelInfo("RootMyc1", "kN-m", "ElastoDyn", "blade 1 root out-of-plane moment"),
    ChannelInfo("RootMyc2", "kN-m", "ElastoDyn", "blade 2 root out-of-plane moment"),
    ChannelInfo("RootMyc3", "kN-m", "ElastoDyn", "blade 3 root out-of-plane moment"),
    ChannelInfo("RtVAvgxh", "m/s", "AeroDyn",
                "node-averaged RELATIVE inflow along the shaft (disturbed wind minus structural "
                "velocity, equal weight per node), not an undisturbed rotor-effective wind speed"),
    ChannelInfo("RtVAvgyh", "m/s", "AeroDyn", "node-averaged relative inflow, hub y"),
    ChannelInfo("RtVAvgzh", "m/s", "AeroDyn", "node-averaged relative inflow, hub z"),
    ChannelInfo("RtTSR", "-", "AeroDyn", "tip-speed ratio based on RtVAvgxh"),
    ChannelInfo("RtAeroCt", "-", "AeroDyn", "thrust coefficient based on RtVAvgxh and rotor area"),
    ChannelInfo("RtAeroCp", "-", "AeroDyn", "power coefficient based on RtVAvgxh and rotor area"),
    ChannelInfo("RtAeroCq", "-", "AeroDyn", "torque coefficient based on RtVAvgxh and rotor area"),
    ChannelInfo("RtAeroFxh", "N", "AeroDyn",
                "total aerodynamic rotor thrust along the hub x axis (the tower's thrust input)"),
    ChannelInfo("RtAeroMxh", "N-m", "AeroDyn", "total aerodynamic rotor torque about hub x"),
    ChannelInfo("RtSkew", "deg", "AeroDyn", "rotor inflow skew angle"),
    ChannelInfo("GenPwr", "kW", "ServoDyn", "electrical generator power"),
    ChannelInfo("GenTq", "kN-m", "ServoDyn", "generator torque (high-speed shaft)"),
)

CHANNELS: dict[str, ChannelInfo] = {c.name: c for c in _TABLE}
"""Known OpenFAST channels by name."""

# No affine units (degC...) occur in OpenFAST outputs, so a factor is enough.
SI_CONVERSIONS: dict[str, tuple[str, float]] = {
    "-": ("-", 1.0),
    "s": ("s", 1.0),
    "sec": ("s", 1.0),
    "m": ("m", 1.0),
    "m/s": ("m/s", 1.0),
    "m/s^2": ("m/s^2", 1.0),
    "N": ("N", 1.0),
    "kN": ("N", 1.0e3),
    "MN": ("N", 1.0e6),
    "N-m": ("N m", 1.0),
    "Nm": ("N m", 1.0),
    "N m": ("N m", 1.0),
    "kN-m": ("N m", 1.0e3),
    "kNm": ("N m", 1.0e3),
    "kN m": ("N m", 1.0e3),
    "MN-m": ("N m", 1.0e6),
    "W": ("W", 1.0),
    "kW": ("W", 1.0e3),
    "MW": ("W", 1.0e6),
    "rad": ("rad", 1.0),
    "deg": ("rad", 0.017453292519943295),
    "rad/s": ("rad/s", 1.0),
    "deg/s": ("rad/s", 0.017453292519943295),
    "deg/s^2": ("rad/s^2", 0.017453292519943295),
    "rad/s^2": ("rad/s^2", 1.0),
    "rpm": ("rad/s", 0.10471975511965977),
    "kg": ("kg", 1.0),
    "kg/m^3": ("kg/m^3", 1.0),
    "Pa": ("Pa", 1.0),
    "kPa": ("Pa", 1.0e3),
    # spellings of field data (SCADA, lidar, strain-gauge exports)
    "mm": ("m", 1.0e-3),
    "cm": ("m", 1.0e-2),
    "km/h": ("m/s", 1.0 / 3.6),
    "m/s2": ("m/s^2", 1.0),
    "m/s²": ("m/s^2", 1.0),
    "mm/s^2": ("m/s^2", 1.0e-3),
    "MNm": ("N m", 1.0e6),
    "MN m": ("N m", 1.0e6),
    "RPM": ("rad/s", 0.10471975511965977),
    "°": ("rad", 0.017453292519943295),
    "degrees": ("rad", 0.017453292519943295),
}
"""OpenFAST unit string -> (SI unit, factor) with ``value_SI = factor * value``."""


def channel_info(name: str) -> ChannelInfo:
    """Return the table entry of an OpenFAST channel.

    Parameters
    ----------
    name : str
        OpenFAST channel name.

    Returns
    -------
    ChannelInfo

    Raises
    ------
    InputDataError
        If the channel is not in the table.

    Examples
    --------
    >>> channel_info("TwrBsMyt").units
    'kN-m'
    """
    try:
        return CHANNELS[name]
    except KeyError:
        raise InputDataError(
            f"channel {name!r} is not in towerwind's OpenFAST channel table "
            f"(known: {', '.join(sorted(CHANNELS))})"
        ) from None


def si_conversion(units: str, *, channel: str = "?") -> tuple[str, float]:
    """SI unit and factor for an OpenFAST unit string.

    Parameters
    ----------
    units : str
        Unit as OpenFAST writes it, e.g. ``"kN-m"``; surrounding brackets are ignored.
    channel : str, optional
        Channel name, used in the error message only.

    Returns
    -------
    si_units : str
    factor : float
        ``value_SI = factor * value``.

    Raises
    ------
    InputDataError
        For a unit towerwind does not know how to convert.

    Examples
    --------
    >>> si_conversion("rpm")
    ('rad/s', 0.10471975511965977)
    """
    u = units.strip().strip("()[]").strip()
    try:
        return SI_CONVERSIONS[u]
    except KeyError:
        raise InputDataError(
            f"channel {channel!r}: unknown unit {units!r}; known units: "
            f"{', '.join(sorted(SI_CONVERSIONS))}"
        ) from None
