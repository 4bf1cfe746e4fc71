"""`hem fe stiffness|chamber|track|decoupler`: FE estimates from drawings (extra [fe]).

`fe track` and `fe decoupler` solve the oscillating duct flow on their cross-sections
(`hem_cli.fe.section`, scikit-fem) and fit the LP constants (`hem_cli.fe.track`, `.decoupler`).
The rest of this docstring is about `fe stiffness|chamber`: the rig tests of the rubber spring
done by FE (felupe).

Each command runs the FE load case of `hem_cli.fe` on the spring's geometry YAML with the set's
`rubber.ogden` constants, writes the curve a rig would record as CSV, and then evaluates it with
the same core code as `hem stiffness` / `hem chamber` (`static_stiffness`, `rubber_dynamics`,
`chamber_compliance`, `piston_area`, `lower_compliance`), so an FE value and a measured one mean
the same thing.

CSV files (columns as `hem stiffness` / `hem chamber` read them; a `# FE ...` comment line first):
- `--csv FILE` (stiffness: `displacement [mm],force [N]`), `--pv-csv FILE` (`pressure [kPa],volume
  [mm^3]`, volume increase of the upper chamber from the deformed cavity wall), `--piston-csv FILE`
  (`displacement [mm],volume [mm^3]`, volume displaced by the insert at zero pressure).
- Not asked for: written next to `-o FILE` as FILE-stem + `-fe-stiffness.csv` / `-fe-pv.csv` /
  `-fe-piston.csv`; with the result on stdout no CSV is written (the arrays are evaluated in memory).

felupe is imported only inside the commands: `hem --help` and every other command work without it.
"""

from __future__ import annotations

from typing import Optional

import typer

from hem_cli.cli.common import (FormatOption, HemGroup, OutOption, ParamsOption, PlotOption, check_outputs,
                                command_line, read_input_set, render, stderr_console)
from hem_cli.cli.stiffness import AT_FREQUENCY_HELP, DAMPING_HELP, LOSS_ANGLE_HELP, LOSS_FACTOR_HELP
from hem_cli.steps.fe import (MAX_CUTBACKS, MAX_ELEMENTS, MAX_POINTS, MAX_STEPS, check_meshes, check_steps,
                              check_stroke, curves_path, default_csv, fe_options, parse_mesh, positive_load, write_csv)

app = typer.Typer(cls=HemGroup, no_args_is_help=True,
                  help="Finite-element estimates from drawings: the rubber spring (felupe, axisymmetric): Ks, C1, Ap, also at a preload; "
                       "the inertia track and the decoupler (scikit-fem, on their sections): Ii, Ri1, Ri2, Id, Rd1, Rd2.\n\n"
                       "Needs the \\[fe] extra: pip install 'hem-cli\\[fe]'.")

def register(root: typer.Typer) -> None:
    root.add_typer(app, name="fe")


GeometryArgument = typer.Argument(..., metavar="GEOMETRY.yaml",
                                  help="Spring geometry (schema hem.spring/1), e.g. configs/example-spring.yaml.")
MeshOption = typer.Option("medium", "--mesh", help=f"coarse, medium (the geometry's size halved) or fine, or an element size, e.g. 2mm (a bare number is m); at most {MAX_ELEMENTS:,} elements.")
ConvergenceOption = typer.Option(False, "--convergence", help="Mesh study: run --levels nested meshes (the finest is --mesh) and record the Richardson-extrapolated values and estimated discretisation errors.")
LevelsOption = typer.Option(2, "--levels", help="Mesh levels of --convergence: 2 or 3 (element size halved each).")
BulkOption = typer.Option(None, "--bulk", help="Bulk modulus of the rubber, e.g. 2GPa (default: the FE core's 2 GPa, nu ~ 0.4999).")
OrderOption = typer.Option(2, "--order", help="Element order: 2 = nine-node quads Q2/P0, 1 = four-node Q1/P0.")
PreloadOption = typer.Option(None, "--preload", help="Static load the mount carries, e.g. 2000N (default: the set's mount.preload, if any): the results are the tangents at the static deflection under it (found on a stiffness run that passes it).")
CutbacksOption = typer.Option(6, "--max-cutbacks", help=f"Halvings of a failed load increment before giving up (exit 4); 0..{MAX_CUTBACKS}.")


# ------------------------------------------------------------- shared pieces


def _start(geometry: str, params: Optional[str], *, needs_cavity: bool):
    """(geometry, mu, alpha, pset) of `steps.fe.start`, the set read from --params."""
    from hem_cli.steps.fe import start

    return start(geometry, lambda: read_input_set(params), needs_cavity=needs_cavity)


def print_study(study: dict, units: dict) -> None:
    """The mesh study as a table on stderr."""
    from rich.table import Table

    table = Table(title="FE mesh study (Richardson extrapolation)", title_justify="left")
    for column in ("result", "element size [mm]", "elements", "value", "error", "unit"):
        table.add_column(column, justify="left" if column in ("result", "unit") else "right")
    for name, q in study.items():
        unit, scale = units[name]
        for h, n, v, e in zip(q["element_sizes"], q["elements"], q["values"], q["errors"]):
            table.add_row(name, f"{h * 1e3:.4g}", str(n), f"{v * scale:.6g}", f"{100 * e:.3g}%", unit)
        order = f"order {q['order']:.3g}" + (" (assumed)" if q["order_assumed"] else "")
        table.add_row(name, "-> 0", order, f"{q['richardson'] * scale:.6g}", "", unit)
    stderr_console().print(table)


def _check_outputs(geometry: str, params, out, plot, csvs: dict) -> None:
    """check_outputs for an fe command: -o, --plot and its -curves image, and the CSVs (csvs:
    option -> (given path, default suffix), see default_csv)."""
    outputs = {"-o/--out": out, "--plot": [plot, curves_path(plot) if plot else None]}
    for option, (given, suffix) in csvs.items():
        outputs[option if given else f"{option} (by default beside -o)"] = default_csv(out, given, suffix)
    check_outputs(outputs, {"GEOMETRY.yaml": geometry, "--params": params}, in_place="--params")


# ------------------------------------------------------------- hem fe stiffness


@app.command("stiffness")
def fe_stiffness_command(
    ctx: typer.Context,
    geometry: str = GeometryArgument,
    stroke: str = typer.Option("4mm", "--stroke", help="Insert displacement into the chamber (compression > 0), e.g. 5mm (a bare number is m)."),
    steps: int = typer.Option(8, "--steps", help=f"Load steps of the stroke (each one point of the curve; 1..{MAX_STEPS})."),
    mesh: str = MeshOption,
    convergence: bool = ConvergenceOption,
    levels: int = LevelsOption,
    bulk: Optional[str] = BulkOption,
    order: int = OrderOption,
    max_cutbacks: int = CutbacksOption,
    preload: Optional[str] = PreloadOption,
    csv: Optional[str] = typer.Option(None, "--csv", help="Write the force-displacement curve here (default: next to -o as STEM-fe-stiffness.csv; none with stdout)."),
    window: Optional[str] = typer.Option(None, "--range", help="Displacement window lo:hi of the least-squares line, e.g. 0:2mm (default: the whole stroke)."),
    at: Optional[str] = typer.Option(None, "--at", help="Ks = tangent at this displacement, e.g. 2mm."),
    at_force: Optional[str] = typer.Option(None, "--at-force", help="Ks = tangent where the curve reaches this force, e.g. 500N."),
    factor: float = typer.Option(1.4, "--factor", help="Dynamic factor, Kr = factor Ks (as hem stiffness)."),
    loss_angle: Optional[str] = typer.Option(None, "--loss-angle", help=LOSS_ANGLE_HELP),
    at_frequency: Optional[str] = typer.Option(None, "--at-frequency", help=AT_FREQUENCY_HELP),
    damping: Optional[str] = typer.Option(None, "--damping", help=DAMPING_HELP),
    loss_factor: Optional[float] = typer.Option(None, "--loss-factor", help=LOSS_FACTOR_HELP),
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Static stiffness by FE: insert moved axially, housing fixed, chamber at zero pressure;
    writes rubber.Ks, rubber.dynamic_factor, rubber.Kr (and the rubber's damping, as hem stiffness).

    Material: the set's rubber.ogden (mu, alpha; W = sum mu_n/alpha_n (l1^a_n + l2^a_n + l3^a_n - 3)),
    nearly incompressible with --bulk. The force-displacement curve (F along the stroke, x into
    the chamber) goes to --csv and is evaluated as `hem stiffness` does: the least-squares line
    over --range, or the tangent at --at / --at-force. The provenance record names the mesh
    (element size, nodes, elements), the Newton iterations, cut-backs and the bulk modulus; with
    --convergence also the Richardson-extrapolated Ks and the estimated discretisation error.
    --plot FILE.png: the deformed section over the undeformed mesh; FILE-curves.png: the curve.
    A Newton failure after --max-cutbacks halvings exits 4 naming the load step.
    With --preload (or the set's mount.preload) Ks is the tangent at the static deflection under
    that load, found on a stiffness run that passes it (--stroke, --range, --at, --at-force unused).

    Example:

      hem fe stiffness configs/example-spring.yaml --params mount.yaml --stroke 5mm -o mount.yaml
    """
    from hem_cli.steps.fe import fe_stiffness

    _check_outputs(geometry, params, out, plot, {"--csv": (csv, "fe-stiffness")})
    result = fe_stiffness(lambda: read_input_set(params), geometry=geometry, stroke=stroke, steps=steps, mesh=mesh,
                          convergence=convergence, levels=levels, bulk=bulk, order=order, max_cutbacks=max_cutbacks,
                          preload=preload, csv=default_csv(out, csv, "fe-stiffness"), window=window, at=at,
                          at_force=at_force, factor=factor, loss_angle=loss_angle, at_frequency=at_frequency,
                          damping=damping, loss_factor=loss_factor, command=command_line(ctx))
    study = result.detail[3]
    render(result, out=out, fmt=fmt, plot=plot,
           after_warnings=(lambda: print_study(study, {"Ks": ("N/mm", 1e-3)})) if study else None)


# ------------------------------------------------------------- hem fe chamber


@app.command("chamber")
def fe_chamber_command(
    ctx: typer.Context,
    geometry: str = GeometryArgument,
    pressure: str = typer.Option("50kPa", "--pressure", help="Final upper-chamber pressure of the P-V run (insert held), e.g. 0.1MPa (a bare number is Pa)."),
    stroke: str = typer.Option("4mm", "--stroke", help="Insert displacement of the piston run (zero pressure), e.g. 5mm."),
    pressure_steps: int = typer.Option(5, "--pressure-steps", help=f"Load steps of the P-V run (1..{MAX_STEPS})."),
    steps: int = typer.Option(8, "--steps", help=f"Load steps of the piston run (1..{MAX_STEPS})."),
    mesh: str = MeshOption,
    convergence: bool = ConvergenceOption,
    levels: int = LevelsOption,
    bulk: Optional[str] = BulkOption,
    order: int = OrderOption,
    max_cutbacks: int = CutbacksOption,
    preload: Optional[str] = PreloadOption,
    pv_csv: Optional[str] = typer.Option(None, "--pv-csv", help="Write the P-V curve here (default: next to -o as STEM-fe-pv.csv; none with stdout)."),
    piston_csv: Optional[str] = typer.Option(None, "--piston-csv", help="Write the piston curve here (default: next to -o as STEM-fe-piston.csv)."),
    window: Optional[str] = typer.Option(None, "--range", help="Pressure window lo:hi of the line for C1, e.g. 0:50kPa (default: all steps)."),
    at: Optional[str] = typer.Option(None, "--at", help="C1 = tangent dV/dP at this pressure, e.g. 20kPa."),
    min_displacement: str = typer.Option("0mm", "--min-displacement", help="Ap plateau: the steps with |x| >= this (default: every loaded step; FE data have no noise)."),
    c2_ratio: Optional[float] = typer.Option(None, "--c2-ratio", help="C2 = ratio x C1 (default 1000, as hem chamber)."),
    wall_chain: Optional[bool] = typer.Option(None, "--wall-chain/--static-wall", help="The wall's bulge damping: --wall-chain derives chamber.C1_chain from the set's rubber chain (the default where the set has one), --static-wall keeps the static C1 (and drops a C1_chain the set had)."),
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Chamber compliance and piston area by FE; writes chamber.C1, chamber.C2, chamber.Ap and the
    wall's chain chamber.C1_chain.

    P-V run: insert held, housing fixed, the cavity edges loaded by a follower pressure 0..--pressure;
    the volume increase comes from the deformed cavity wall. Piston run: zero pressure, insert moved
    0..--stroke; the displaced volume likewise. Both curves go to CSV and are evaluated as
    `hem chamber --pv PV.csv --piston AP.csv` does: C1 = dV/dP (line over --range or tangent at --at),
    Ap = plateau mean of V/x over |x| >= --min-displacement, C2 = --c2-ratio x C1. Material,
    --mesh, --convergence (Richardson values and errors of C1 and Ap in the provenance record's
    quality, a table on stderr) and exit 4 on a Newton failure as for `hem fe stiffness`.
    --plot FILE.png: the section deformed by the pressure; FILE-curves.png: the P-V and Ap curves.
    With --preload (or the set's mount.preload) both runs start from the insert held at the static
    deflection under that load, so C1 and Ap are those of the preloaded shape.
    The wall is the rubber, so its bulge stiffness 1/C1 relaxes as the rubber does: where the set's
    rubber is a Maxwell chain (rubber.chain, or a fractional rubber's fitted chain), chamber.C1_chain
    is that chain's relaxation spectrum scaled to 1/C1, k_wj = k_j / (K_inf C1) at the same tau_j
    (C1 of this static run being the wall's equilibrium compliance); --static-wall keeps the static C1.

    Example:

      hem fe chamber configs/example-spring.yaml --params mount.yaml --pressure 0.1MPa --stroke 5mm -o mount.yaml
    """
    from hem_cli.steps.fe_compliance import fe_chamber

    _check_outputs(geometry, params, out, plot, {"--pv-csv": (pv_csv, "fe-pv"), "--piston-csv": (piston_csv, "fe-piston")})
    result = fe_chamber(lambda: read_input_set(params), geometry=geometry, pressure=pressure, stroke=stroke,
                        pressure_steps=pressure_steps, steps=steps, mesh=mesh, convergence=convergence, levels=levels,
                        bulk=bulk, order=order, max_cutbacks=max_cutbacks, preload=preload,
                        pv_csv=default_csv(out, pv_csv, "fe-pv"), piston_csv=default_csv(out, piston_csv, "fe-piston"),
                        window=window, at=at, min_displacement=min_displacement, c2_ratio=c2_ratio,
                        wall_chain=wall_chain, command=command_line(ctx))
    study = result.detail[4]
    render(result, out=out, fmt=fmt, plot=plot,
           after_warnings=(lambda: print_study(study, {"C1": ("mm^5/N", 1e15), "Ap": ("mm^2", 1e6)})) if study else None)


# ------------------------------------------------------------- hem fe track / decoupler (scikit-fem)


SECTION_MESH_HELP = "Section mesh: coarse, medium or fine (each halves the element sizes; medium: 0.1 % against the closed forms)."


@app.command("track")
def fe_track_command(
    ctx: typer.Context,
    track: str = typer.Argument(..., metavar="TRACK.yaml", help="Inertia-track drawing (schema hem.track/1), e.g. configs/example-track.yaml."),
    band: Optional[str] = typer.Option(None, "--band", help="Fit Ii and Ri1 over this band lo:hi, e.g. 5:20Hz (default: [f_t/2, 2 f_t] around the track's resonance with the set's C1, C2)."),
    at: Optional[str] = typer.Option(None, "--at", help="Ii and Ri1 of Z(w) at this one frequency, e.g. 10Hz."),
    stroke: str = typer.Option("1mm", "--stroke", help="Displacement amplitude whose peak track velocity decides laminar or turbulent wall friction (needs chamber.C1, C2, Ap), e.g. 1mm."),
    velocity: Optional[str] = typer.Option(None, "--velocity", help="Peak mean track velocity for that check instead of --stroke, e.g. 2.5m/s."),
    impedance: Optional[str] = typer.Option(None, "--impedance", help="Write R(w), I(w) of the duct itself (no end corrections, no minor losses) to this CSV."),
    freq: str = typer.Option("1:200", "--freq", help="Frequency range lo:hi of --impedance and --plot (a bare number is Hz)."),
    points: int = typer.Option(50, "--points", help=f"Frequencies of --impedance and --plot, evenly spaced (2..{MAX_POINTS})."),
    mesh: str = typer.Option("medium", "--mesh", help=SECTION_MESH_HELP),
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Inertia track by FE on its cross-section; writes inertia_track.Ii, Ri1, Ri2.

    Oscillating laminar flow on the section (P2 triangles, scikit-fem, the mesh graded to the
    Stokes layer of the highest frequency): -mu lap(u) + i w rho u = G, u = 0 on the wall,
    Q = integral of u, Z'(w) = G/Q, so R(w) = Re Z' L and I(w) = Im Z' L / w, with the set's
    fluid.density and fluid.viscosity. Ri1 and the duct's inertance are fitted to Z(w) over
    --band (default: around the track's resonance with the set's C1 and C2) or taken at --at;
    Ii adds an end correction of 0.8216 equivalent radii per open end. Ri2 = rho sum(K) / (2 A^2)
    from the drawing's entry, exit and bend loss coefficients, plus turbulent wall friction
    where the peak velocity at --stroke (or --velocity) makes the flow turbulent. The provenance
    record states the band, the fit's misfit, the velocity and Reynolds numbers, and what the
    constant LP parameters miss of Z(w) over 1-50 Hz.

    Example:

      hem fe track configs/example-track.yaml --params mount.yaml --impedance Z.csv --plot Z.png -o mount.yaml
    """
    from hem_cli.steps.fe import fe_track

    check_outputs({"-o/--out": out, "--plot": plot, "--impedance": impedance}, {"TRACK.yaml": track, "--params": params},
                  in_place="--params")
    result = fe_track(lambda: read_input_set(params), track=track, band=band, at=at, stroke=stroke, velocity=velocity,
                      impedance=impedance, freq=freq, points=points, mesh=mesh, curves=bool(plot),
                      command=command_line(ctx))
    render(result, out=out, fmt=fmt, plot=plot)


@app.command("decoupler")
def fe_decoupler_command(
    ctx: typer.Context,
    decoupler: str = typer.Argument(..., metavar="DECOUPLER.yaml", help="Decoupler drawing (schema hem.decoupler/1), e.g. configs/example-decoupler.yaml."),
    band: Optional[str] = typer.Option(None, "--band", help="Fit Id and Rd1 over this band lo:hi (default 20:200Hz)."),
    at: Optional[str] = typer.Option(None, "--at", help="Id and Rd1 of Z_d(w) at this one frequency, e.g. 100Hz."),
    mesh: str = typer.Option("medium", "--mesh", help=SECTION_MESH_HELP),
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Decoupler by FE on its holes and rim leak; writes decoupler.Id, Rd1, Rd2, Ad and gap.

    The plate's impedance i w m / Ad^2 in parallel with the rim leak (the annular clearance, a duct
    of the plate's thickness), in series with each grid's holes (short circular ducts of the grid's
    thickness plus end corrections, in parallel): Z_d = Z_p + grids Z_h (1 + Z_p / Z_l), the ducts'
    Z from the same section solver as `hem fe track`, the set's fluid. Id and Rd1 are fitted to
    Z_d over --band (or taken at --at); Rd2 from the holes' entry and exit loss coefficients; Ad
    and gap from the drawing. The set's contact law, E and gamma are kept.

    Example:

      hem fe decoupler configs/example-decoupler.yaml --params mount.yaml --plot Zd.png -o mount.yaml
    """
    from hem_cli.steps.fe import fe_decoupler

    check_outputs({"-o/--out": out, "--plot": plot}, {"DECOUPLER.yaml": decoupler, "--params": params}, in_place="--params")
    result = fe_decoupler(lambda: read_input_set(params), decoupler=decoupler, band=band, at=at, mesh=mesh,
                          command=command_line(ctx))
    render(result, out=out, fmt=fmt, plot=plot)


# ------------------------------------------------------------- hem fe preload


MAX_PRELOADS = 20  # --points of hem fe preload: each is four FE runs


@app.command("preload")
def fe_preload_command(
    ctx: typer.Context,
    geometry: str = GeometryArgument,
    preload: str = typer.Option("0:2000N", "--preload", help="Preload range lo:hi, e.g. 0:2000N (compression > 0)."),
    points: int = typer.Option(3, "--points", help=f"Preloads, evenly spaced over the range (2..{MAX_PRELOADS})."),
    pressure: str = typer.Option("50kPa", "--pressure", help="Final pressure of each P-V run, e.g. 50kPa."),
    stroke: str = typer.Option("1mm", "--stroke", help="Insert displacement of each piston run from the static deflection (small: Ap about the preload), e.g. 1mm."),
    steps: int = typer.Option(8, "--steps", help=f"Load steps of the stiffness and piston runs (1..{MAX_STEPS})."),
    pressure_steps: int = typer.Option(5, "--pressure-steps", help=f"Load steps of the P-V runs (1..{MAX_STEPS})."),
    mesh: str = MeshOption,
    bulk: Optional[str] = BulkOption,
    order: int = OrderOption,
    max_cutbacks: int = CutbacksOption,
    csv: Optional[str] = typer.Option(None, "--csv", help="Write the table here (default: stdout)."),
    params: Optional[str] = ParamsOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Ks, C1 and Ap of the spring over its preload: a table (CSV) and a plot.

    For each preload the static deflection x0 where the FE stiffness curve (p = 0) carries it, Ks =
    the tangent dF/dx there, and C1 (line over the P-V run) and Ap (mean V/x over the piston run)
    from the insert held at x0: the values `hem fe stiffness --preload` and `hem fe chamber
    --preload` write into a set. Columns: preload [N], deflection [mm], Ks [N/mm], C1 [mm^5/N],
    Ap [mm^2], a `# FE ...` comment line first. The set (--params) gives rubber.ogden only.

    Example:

      hem fe preload configs/example-spring.yaml --params mount.yaml --preload 0:2000N --points 3 --plot preload.png
    """
    import numpy as np

    from hem_cli.units import check_count, parse_option_range

    check_outputs({"--csv": csv, "--plot": plot}, {"GEOMETRY.yaml": geometry, "--params": params})
    lo, hi = parse_option_range(preload, "N", where="--preload", example="0:2000N")
    check_count(points, where="--points", lo=2, hi=MAX_PRELOADS)
    p_max = positive_load(pressure, "Pa", "--pressure", "50kPa")
    x_max = positive_load(stroke, "m", "--stroke", "4mm")
    mesh_spec = parse_mesh(mesh)
    check_steps(steps, "--steps")
    check_steps(pressure_steps, "--pressure-steps")
    kwargs = fe_options(bulk, max_cutbacks, order, 2)
    geom, mu, alpha, pset = _start(geometry, params, needs_cavity=True)
    check_stroke(x_max, stroke, geom)
    check_meshes(geom, [mesh_spec])
    from hem_cli.fe.preload import preload_table

    table = preload_table(geom, mu, alpha, np.linspace(lo, hi, points), mesh=mesh_spec, steps=steps, pressure=p_max,
                          pressure_steps=pressure_steps, stroke=x_max, **kwargs)
    header = "preload [N],deflection [mm],Ks [N/mm],C1 [mm^5/N],Ap [mm^2]"
    columns = (table.preload, table.deflection * 1e3, table.Ks * 1e-3, table.C1 * 1e15, table.Ap * 1e6)
    comment = (f"FE (felupe) of {geom.name}: Ks, C1, Ap at the static deflection under each preload; P-V runs to "
               f"{p_max * 1e-3:.6g} kPa, piston runs of {x_max * 1e3:.6g} mm from it; computed, not measured")
    if csv:
        write_csv(csv, header, columns, comment)
    else:
        rows = "".join(",".join(format(float(v), ".10g") for v in row) + "\n" for row in zip(*columns))
        typer.echo(f"# {comment}\n{header}\n{rows}", nl=False)
    if plot:
        from hem_cli.plots.fe import plot_preload

        plot_preload(table, plot, title=f"{geom.name}: Ks, C1, Ap over preload")
