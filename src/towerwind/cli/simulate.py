"""``towerwind simulate``: run the time-domain simulator and write a record (.nc / .parquet)."""

from __future__ import annotations

import math
from pathlib import Path

import typer


def _load_field(path: Path):
    from towerwind.exceptions import InputDataError

    suffix = path.suffix.lower()
    if suffix == ".bts":
        from towerwind.wind import read_bts

        return read_bts(path)
    if suffix == ".npz":
        from towerwind.wind import read_wind_npz

        return read_wind_npz(path)
    if suffix == ".nc":
        import xarray as xr

        if not path.is_file():
            raise InputDataError(f"wind file {path} does not exist")
        return xr.load_dataset(path)
    raise InputDataError(f"--wind-file {path}: unsupported type {suffix!r} (.bts, .npz, .nc)")


def check_field_hub(field, path: Path, turbine) -> None:
    """Refuse a wind file generated for another hub height (the rule of ``evaluate``).

    The simulator checks that the grid covers the rotor disc, but a field of another
    turbine often does (a 5 MW TurbSim box around 90 m covers the WindPACT's rotor at
    84.29 m): the hub-height wind, the shear seen by the blades and the turbulence
    intensity would then silently be those of the other turbine's hub.
    """
    from towerwind.cli.evaluate import _HUB_RTOL
    from towerwind.exceptions import InputDataError

    try:
        fh = float(field.attrs.get("hub_height"))
    except (TypeError, ValueError):
        return  # no hub height recorded: nothing to compare
    zh = float(turbine.rotor.hub_height)
    if fh == fh and abs(fh - zh) > _HUB_RTOL * max(fh, zh):
        raise InputDataError(
            f"--wind-file {path} was generated for hub height {fh:.4g} m, but "
            f"{turbine.name!r} has its hub at {zh:.4g} m (more than "
            f"{100 * _HUB_RTOL:g} % apart): is it the field of this turbine? Generate one "
            "for this hub height (or drop --wind-file and give --wind-speed)")


def simulated_end_note(ds, duration: float, dt: float) -> str:
    """How the simulated span differs from ``--duration`` ('' when it does not).

    The simulator runs a whole number of steps, round(duration / dt): a duration
    that is not a multiple of dt ends at the nearest step, which the summary says.
    """
    t = ds["time"].values
    end = float(t[-1] - t[0])
    if abs(end - duration) <= 1e-9 * max(1.0, duration):
        return ""
    return (f" (--duration {duration:g} s is not a whole number of {dt:g}-s steps: "
            f"simulated to t = {end:.6g} s, {t.size - 1} steps)")


def register(app: typer.Typer) -> None:
    @app.command("simulate")
    def simulate_cmd(
        turbine: str = typer.Option("windpact-1.5mw", "--turbine",
                                    help="Built-in name, .yaml or .fst"),
        wind_speed: float = typer.Option(None, "--wind-speed",
                                         help="Mean hub-height wind speed (m/s) of a generated "
                                              "field (not with --wind-file)"),
        ti: float = typer.Option(0.16, "--ti", help="Turbulence intensity (-); 0 = steady wind"),
        duration: float = typer.Option(600.0, "--duration",
                                       help="Simulated time (s); not a whole number of --dt "
                                            "steps: the nearest step (the summary says)"),
        seed: int = typer.Option(1, "--seed", help="Seed of the wind field (and sensor noise)"),
        prbs_pitch: float = typer.Option(0.0, "--prbs-pitch",
                                         help="Random binary pitch perturbation amplitude (deg)"),
        prbs_clock: float = typer.Option(0.2, "--prbs-clock",
                                         help="Clock interval of the perturbation (s)"),
        wind_file: Path = typer.Option(None, "--wind-file",
                                       help="TurbSim .bts, project .npz or field .nc"),
        dt: float = typer.Option(0.01, "--dt", help="Time step (s)"),
        shear: float = typer.Option(0.2, "--shear", help="Power-law shear exponent (-)"),
        flap: bool = typer.Option(True, "--flap/--no-flap", help="Blade flap DOFs"),
        drivetrain: str = typer.Option("flexible", "--drivetrain",
                                       help="'flexible' or 'rigid'"),
        sensor_noise: bool = typer.Option(False, "--sensor-noise/--no-sensor-noise",
                                          help="Add *_meas channels with default sensor noise"),
        out: Path = typer.Option(..., "--out", help="Record to write (.nc or .parquet)"),
    ) -> None:
        """Simulate a turbine in turbulent (or steady) wind; print a one-line summary."""
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        from towerwind.cli._common import prepare_output
        from towerwind.exceptions import ConfigurationError
        from towerwind.io import write_record
        from towerwind.sim import PitchPerturbation, SensorConfig, simulate, steady_wind_field
        from towerwind.turbine import load_turbine

        if out.suffix.lower() not in (".nc", ".parquet"):
            raise ConfigurationError(f"--out {out}: use a .nc or .parquet file name")
        prepare_output(out)  # a bad --out must fail now, not after the simulation
        t = load_turbine(turbine)
        # a YAML exported with a borrowed controller (turbine export --controller) would
        # otherwise run e.g. the 5 MW rotor at the WindPACT's rated speed without a word
        import warnings

        from towerwind.exceptions import PlausibilityWarning
        from towerwind.turbine.checks import controller_mismatch

        for msg in controller_mismatch(t):
            warnings.warn(f"{turbine}: the controller may not fit this rotor: {msg}",
                          PlausibilityWarning, stacklevel=2)
        if wind_file is not None:
            if wind_speed is not None:
                raise ConfigurationError("give either --wind-speed or --wind-file, not both")
            field = _load_field(wind_file)
            check_field_hub(field, wind_file, t)
        else:
            if wind_speed is None:
                raise ConfigurationError("give --wind-speed (m/s) or --wind-file")
            if not ti >= 0:
                raise ConfigurationError(f"--ti must be >= 0 (0 = steady wind), got {ti!r}")
            c = t.controller
            if not (c.cut_in_wind_speed <= wind_speed <= c.cut_out_wind_speed):
                raise ConfigurationError(
                    f"--wind-speed {wind_speed:g} m/s is outside the operating range "
                    f"{c.cut_in_wind_speed:g}..{c.cut_out_wind_speed:g} m/s of {t.name!r}")
            if ti == 0:
                field = steady_wind_field(t, wind_speed, shear_exponent=shear)
            else:
                from towerwind.wind import generate_field

                width = 10.0 * round(0.125 * t.rotor.diameter + 0.5)  # ~1.25 D, 10 m steps
                # a grid that reaches below ground is refused: a rotor whose hub sits low
                # for its size (the IEA-15: 1.25 D = 310 m around a 150-m hub) gets the
                # widest that fits, still covering the rotor
                width = min(width, 10.0 * math.floor((2.0 * t.rotor.hub_height - 1.0) / 10.0))
                width = max(width, 2.05 * t.rotor.tip_radius)
                field = generate_field(
                    mean_wind_speed=wind_speed, hub_height=t.rotor.hub_height,
                    grid_width=width, duration=duration + width / wind_speed + 5.0, dt=0.05,
                    ny=15, turbulence_intensity=ti, shear_exponent=shear, seed=seed)
        pert = (PitchPerturbation(prbs_pitch, prbs_clock, seed=seed + 1) if prbs_pitch > 0
                else None)
        if prbs_pitch < 0:
            raise ConfigurationError(f"--prbs-pitch must be >= 0 deg, got {prbs_pitch!r}")
        sensors = SensorConfig.default(seed=seed + 2) if sensor_noise else None
        with Progress(TextColumn("simulating"), BarColumn(),
                      TextColumn("{task.completed:.0f}/{task.total:.0f} s"),
                      TimeRemainingColumn(), transient=True) as bar:
            task = bar.add_task("sim", total=duration)

            def progress(done: float, total: float) -> None:
                bar.update(task, completed=min(done, total))

            ds = simulate(t, field, duration=duration, dt=dt, pitch_perturbation=pert,
                          sensors=sensors, progress=progress, blade_flap=flap,
                          drivetrain=drivetrain)
        write_record(ds, out)
        s = ds.sel(time=slice(min(60.0, 0.5 * duration), None))
        span = float(ds["time"].values[-1] - ds["time"].values[0])
        typer.echo(
            f"{t.name}: {span:.6g} s in {ds.attrs['wall_s']:.1f} s wall"
            f"{simulated_end_note(ds, duration, dt)}; means: GenPwr "
            f"{float(s.GenPwr.mean()):.0f} kW, BldPitch1 {float(s.BldPitch1.mean()):.2f} deg, "
            f"RotSpeed {float(s.RotSpeed.mean()):.3f} rpm, RtAeroFxh "
            f"{float(s.RtAeroFxh.mean()) / 1e3:.1f} kN, TTDspFA {float(s.TTDspFA.mean()):.4f} m "
            f"-> {out}")
