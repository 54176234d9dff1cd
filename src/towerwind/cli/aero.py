"""``towerwind aero``: steady BEM operating points and C_P/C_T/C_Q surfaces."""

from __future__ import annotations

from pathlib import Path

import typer


def _with_polars(turbine, static: bool):
    if not static:
        return turbine
    return turbine.replace(aero_options={**turbine.aero_options, "unsteady_steady_state": False})


def register(app: typer.Typer) -> None:
    sub = typer.Typer(help="Steady BEM aerodynamics: operating points and coefficient surfaces.",
                      no_args_is_help=True)

    @sub.command("surface")
    def surface(
        turbine: str = typer.Option("windpact-1.5mw", "--turbine",
                                    help="built-in name, .yaml or .fst"),
        tsr: str = typer.Option("2:14:40", "--tsr",
                                help="tip-speed ratios START:STOP:COUNT or a,b,c"),
        pitch: str = typer.Option("-2:30:40", "--pitch", help="pitch angles (deg), same syntax"),
        out: Path = typer.Option(Path("results/aero"), "--out", help="output directory"),
        wind_speed: float = typer.Option(None, "--wind-speed",
                                         help="evaluation wind speed (m/s); default rated"),
        quadrature: str = typer.Option("elements", "--quadrature",
                                       help="radial integration: elements | trapezoid"),
        static_polars: bool = typer.Option(
            False, "--static-polars",
            help="use the airfoil tables as they are (as CCBlade and ROSCO's tables do), not the "
                 "steady state of AeroDyn's unsteady airfoil model (docs/aero.md)"),
    ) -> None:
        """Compute C_P, C_T, C_Q over (TSR, pitch); write NetCDF, ROSCO Cp_Ct_Cq.txt and PNGs."""
        import numpy as np
        from rich.console import Console

        from towerwind.aero import (
            coefficient_surface,
            plot_coefficient_contours,
            plot_tsr_slices,
            write_rosco_cp_ct_cq,
        )
        from towerwind.cli._common import parse_range
        from towerwind.turbine import load_turbine

        con = Console(stderr=True)
        t = _with_polars(load_turbine(turbine), static_polars)
        lam = parse_range(tsr, "tsr")
        beta = parse_range(pitch, "pitch")
        with con.status(f"BEM surface {lam.size} x {beta.size} on {t.name} ..."):
            s = coefficient_surface(t, lam, beta, wind_speed=wind_speed, quadrature=quadrature)
        out.mkdir(parents=True, exist_ok=True)
        s.to_netcdf(out / "cp_ct_cq.nc")
        files = [out / "cp_ct_cq.nc"]
        n_bad = int(s.attrs["n_not_converged"])
        files.append(write_rosco_cp_ct_cq(s, out / "Cp_Ct_Cq.txt", allow_unconverged=True))
        plot_coefficient_contours(s, path=out / "cp_ct_contours.png")
        plot_tsr_slices(s, path=out / "cp_ct_tsr_slices.png")
        files += [out / "cp_ct_contours.png", out / "cp_ct_tsr_slices.png"]
        cp = np.asarray(s.CP.values)
        i, j = np.unravel_index(int(np.argmax(cp)), cp.shape)
        state = "[green]all converged[/]" if n_bad == 0 else f"[red]{n_bad} NOT converged[/]"
        con.print(f"{t.name}: {lam.size}x{beta.size} points in {s.attrs['elapsed_s']:.3f} s, "
                  f"{state}; max C_P {cp[i, j]:.4f} at TSR {lam[i]:.3g}, pitch {beta[j]:.3g} deg")
        for f in files:
            typer.echo(f"wrote {f}")
        if n_bad:
            raise typer.Exit(1)

    @sub.command("point")
    def point(
        turbine: str = typer.Option("windpact-1.5mw", "--turbine",
                                    help="built-in name, .yaml or .fst"),
        wind_speed: float = typer.Option(..., "--wind-speed", help="wind speed (m/s)"),
        rotor_speed: float = typer.Option(..., "--rotor-speed", help="rotor speed (rpm)"),
        pitch: float = typer.Option(..., "--pitch", help="collective pitch (deg)"),
        as_json: bool = typer.Option(False, "--json", help="print JSON"),
        include_shaft_tilt: bool = typer.Option(False, "--shaft-tilt",
                                                help="use the wind component normal to the "
                                                     "tilted rotor"),
        static_polars: bool = typer.Option(
            False, "--static-polars",
            help="use the airfoil tables as they are, not the steady state of AeroDyn's "
                 "unsteady airfoil model"),
    ) -> None:
        """Steady BEM thrust, torque, power and coefficients at one operating point."""
        from towerwind.aero import rotor_loads
        from towerwind.cli._common import dumps
        from towerwind.turbine import load_turbine

        ds = rotor_loads(_with_polars(load_turbine(turbine), static_polars), wind_speed,
                         rotor_speed, pitch, include_shaft_tilt=include_shaft_tilt)
        res = {
            "thrust_N": float(ds.thrust), "torque_Nm": float(ds.torque),
            "power_W": float(ds.power), "CT": float(ds.CT), "CP": float(ds.CP),
            "CQ": float(ds.CQ), "tsr": float(ds.tsr), "converged": bool(ds.converged),
            "polars": ds.attrs["polars"],
        }
        if as_json:
            typer.echo(dumps(res))
        else:
            typer.echo(f"{ds.attrs['turbine']}: U={wind_speed:g} m/s, {rotor_speed:g} rpm, "
                       f"pitch {pitch:g} deg (TSR {res['tsr']:.3f})")
            typer.echo(f"  thrust {res['thrust_N']:.6g} N   torque {res['torque_Nm']:.6g} N m   "
                       f"power {res['power_W']:.6g} W")
            typer.echo(f"  CT {res['CT']:.4f}   CP {res['CP']:.4f}   CQ {res['CQ']:.4f}   "
                       f"converged {res['converged']}")
        if not res["converged"]:
            raise typer.Exit(1)

    app.add_typer(sub, name="aero")
