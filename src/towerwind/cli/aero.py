"""``towerwind aero``: steady BEM operating points and C_P/C_T/C_Q surfaces."""

from __future__ import annotations

from pathlib import Path

import typer


def _with_polars(turbine, static: bool):
    if not static:
        return turbine
    return turbine.replace(aero_options={**turbine.aero_options, "unsteady_steady_state": False})


def _surface_grids(tsr: str, pitch: str, con):
    """Parse and check the --tsr/--pitch grids before any work: ascending, no repeats,
    pitch within the BEM's range. Returns (tsr, pitch) sorted; says so if it sorted."""
    import numpy as np

    from towerwind.aero._validation import as_grid, check_pitch_range
    from towerwind.cli._common import parse_range

    grids = []
    for spec, name, kw in ((tsr, "tsr", {"minimum": 0.0}), (pitch, "pitch", {"unit": "deg"})):
        raw = parse_range(spec, name)
        grid = as_grid(raw, f"--{name}", **kw)
        if name == "pitch":
            check_pitch_range(grid, "--pitch")
        if not np.array_equal(raw, grid):
            con.print(f"note: --{name} values sorted ascending (tables need increasing axes)")
        grids.append(grid)
    return grids[0], grids[1]


def _write_surface_files(s, out: Path, con) -> list[Path]:
    """NetCDF always; ROSCO table and contours for a 2-D grid; slices for several TSRs."""
    from towerwind.aero import plot_coefficient_contours, plot_tsr_slices, write_rosco_cp_ct_cq

    files = [out / "cp_ct_cq.nc"]
    s.to_netcdf(files[0])
    two_d = s.tsr.size > 1 and s.pitch.size > 1
    if two_d:
        files.append(write_rosco_cp_ct_cq(s, out / "Cp_Ct_Cq.txt", allow_unconverged=True))
        plot_coefficient_contours(s, path=out / "cp_ct_contours.png")
        files.append(out / "cp_ct_contours.png")
    else:
        con.print("note: a single TSR or pitch value: no Cp_Ct_Cq.txt or contour plot "
                  "(they need at least 2 values of each)")
    if s.tsr.size > 1:
        plot_tsr_slices(s, path=out / "cp_ct_tsr_slices.png")
        files.append(out / "cp_ct_tsr_slices.png")
    return files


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
        """Compute C_P, C_T, C_Q over (TSR, pitch); write NetCDF, ROSCO Cp_Ct_Cq.txt and PNGs.

        Grid values are sorted ascending (and must not repeat). With a single TSR or
        pitch value only the NetCDF (and, for several TSRs, the TSR-slice plot) are
        written: the ROSCO table and the contour plot need a 2-D grid.
        """
        import numpy as np
        from rich.console import Console

        from towerwind.aero import coefficient_surface
        from towerwind.cli._common import prepare_output
        from towerwind.turbine import load_turbine

        con = Console(stderr=True)
        lam, beta = _surface_grids(tsr, pitch, con)
        prepare_output(out, directory=True)
        t = _with_polars(load_turbine(turbine), static_polars)
        with con.status(f"BEM surface {lam.size} x {beta.size} on {t.name} ..."):
            s = coefficient_surface(t, lam, beta, wind_speed=wind_speed, quadrature=quadrature)
        files = _write_surface_files(s, out, con)
        n_bad = int(s.attrs["n_not_converged"])
        cp = np.asarray(s.CP.values)
        i, j = np.unravel_index(int(np.argmax(cp)), cp.shape)
        state = "[green]all converged[/]" if n_bad == 0 else f"[red]{n_bad} NOT converged[/]"
        con.print(f"{t.name}: {lam.size}x{beta.size} points in {s.attrs['elapsed_s']:.3f} s, "
                  f"{state}; max C_P {cp[i, j]:.4f} at TSR {lam[i]:.3g}, pitch {beta[j]:.3g} deg")
        from towerwind.aero._plausibility import surface_plausibility

        # still written (a table's grid is the user's choice), but never silently
        for msg in surface_plausibility(s)[1]:
            con.print(f"[yellow]warning: {msg}[/] (variable 'plausible' in cp_ct_cq.nc)")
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
        """Steady BEM thrust, torque, power and coefficients at one operating point.

        Exits with status 1 when the BEM did not converge or the point is not physical
        (tip-speed ratio far beyond normal operation, tip Mach > 0.5, C_T > 2: see
        docs/aero.md); the reasons are printed as warnings and listed in the JSON.
        """
        from towerwind.aero import operating_point_warnings, rotor_loads
        from towerwind.aero._validation import check_pitch_range
        from towerwind.cli._common import dumps
        from towerwind.turbine import load_turbine

        check_pitch_range(pitch, "--pitch")
        t = _with_polars(load_turbine(turbine), static_polars)
        ds = rotor_loads(t, wind_speed, rotor_speed, pitch, include_shaft_tilt=include_shaft_tilt)
        implausible = operating_point_warnings(t, ds)
        res = {
            "thrust_N": float(ds.thrust), "torque_Nm": float(ds.torque),
            "power_W": float(ds.power), "CT": float(ds.CT), "CP": float(ds.CP),
            "CQ": float(ds.CQ), "tsr": float(ds.tsr), "converged": bool(ds.converged),
            "plausible": not implausible, "warnings": implausible,
            "polars": ds.attrs["polars"],
        }
        for msg in implausible:
            typer.secho(f"warning: {msg}; the result is not physical", fg=typer.colors.YELLOW,
                        err=True)
        if as_json:
            typer.echo(dumps(res))
        else:
            typer.echo(f"{ds.attrs['turbine']}: U={wind_speed:g} m/s, {rotor_speed:g} rpm, "
                       f"pitch {pitch:g} deg (TSR {res['tsr']:.3f})")
            typer.echo(f"  thrust {res['thrust_N']:.6g} N   torque {res['torque_Nm']:.6g} N m   "
                       f"power {res['power_W']:.6g} W")
            typer.echo(f"  CT {res['CT']:.4f}   CP {res['CP']:.4f}   CQ {res['CQ']:.4f}   "
                       f"converged {res['converged']}"
                       + ("" if res["plausible"] else "   NOT PLAUSIBLE (see warnings)"))
        if not res["converged"] or implausible:
            raise typer.Exit(1)

    app.add_typer(sub, name="aero")
