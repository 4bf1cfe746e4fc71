"""`hem fe stiffness|chamber`: the rig tests of the rubber spring done by FE (extra [fe], felupe).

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

from pathlib import Path
from typing import Optional

import typer

from hem_cli.cli.common import (FormatOption, HemGroup, OutOption, ParamsOption, PlotOption, check_outputs,
                                command_line, emit_set, inputs_of, read_input_set, stderr_console, warn)
from hem_cli.cli.stiffness_result import AT_FREQUENCY_HELP, DAMPING_HELP, LOSS_ANGLE_HELP, LOSS_FACTOR_HELP
from hem_cli.errors import InputError

app = typer.Typer(cls=HemGroup, no_args_is_help=True,
                  help="Finite-element estimates of the rubber spring (felupe, axisymmetric): Ks, C1, Ap.\n\n"
                       "Needs felupe, the \\[fe] extra: pip install 'hem-cli\\[fe]'.")

MAX_ELEMENTS = 20_000  # elements of one FE mesh: about 1.5 GB of RSS (Q2), 2 minutes a load step
MAX_STEPS = 1000  # --steps, --pressure-steps: each is a Newton solve on the whole mesh
MAX_CUTBACKS = 30  # --max-cutbacks: 2^-30 of a load step is far below any meaningful increment


def register(root: typer.Typer) -> None:
    root.add_typer(app, name="fe")


GeometryArgument = typer.Argument(..., metavar="GEOMETRY.yaml",
                                  help="Spring geometry (schema hem.spring/1), e.g. configs/example-spring.yaml.")
MeshOption = typer.Option("medium", "--mesh", help=f"coarse, medium (the geometry's size halved) or fine, or an element size, e.g. 2mm (a bare number is m); at most {MAX_ELEMENTS:,} elements.")
ConvergenceOption = typer.Option(False, "--convergence", help="Mesh study: run --levels nested meshes (the finest is --mesh) and record the Richardson-extrapolated values and estimated discretisation errors.")
LevelsOption = typer.Option(2, "--levels", help="Mesh levels of --convergence: 2 or 3 (element size halved each).")
BulkOption = typer.Option(None, "--bulk", help="Bulk modulus of the rubber, e.g. 2GPa (default: the FE core's 2 GPa, nu ~ 0.4999).")
OrderOption = typer.Option(2, "--order", help="Element order: 2 = nine-node quads Q2/P0, 1 = four-node Q1/P0.")
CutbacksOption = typer.Option(6, "--max-cutbacks", help=f"Halvings of a failed load increment before giving up (exit 4); 0..{MAX_CUTBACKS}.")


# ------------------------------------------------------------- shared pieces


def _start(geometry: str, params: Optional[str], *, needs_cavity: bool):
    """(geometry, mu, alpha, pset): felupe present, the geometry read, the set's Ogden constants."""
    from hem_cli.fe import require_felupe
    from hem_cli.fe.geometry import load_geometry
    from hem_cli.params import PRODUCERS

    require_felupe()
    geom = load_geometry(geometry, require_cavity=needs_cavity)
    pset = read_input_set(params)
    if not pset.has("rubber.ogden.mu") and not pset.has("rubber.ogden.alpha"):
        raise InputError("missing", where="rubber.ogden", hint=PRODUCERS["rubber.ogden"])
    return geom, pset.require("rubber.ogden.mu"), pset.require("rubber.ogden.alpha"), pset


def parse_mesh(text: str):
    """--mesh: "coarse" | "medium" | "fine", or a positive element size [m] (a bare number is m)."""
    from hem_cli.fe.mesh import LEVELS
    from hem_cli.units import parse_option

    if text in LEVELS:
        return text
    return parse_option(text, "m", where="--mesh", bare="m", sign="positive", example="2mm, or coarse, medium, fine")


def check_meshes(geom, meshes: list) -> None:
    """Each mesh the run will solve has at most MAX_ELEMENTS elements (built here, before any FE:
    meshing is cheap, the FE's memory grows with the elements)."""
    from hem_cli.fe.mesh import build_mesh

    for m in meshes:
        mesh = build_mesh(geom, m)
        if len(mesh.cells) > MAX_ELEMENTS:
            raise InputError(f"the mesh of element size {mesh.size * 1e3:.4g} mm has {len(mesh.cells):,} elements; "
                             f"hem fe solves at most {MAX_ELEMENTS:,}", where="--mesh",
                             hint="a larger element size (memory and time grow with the elements)")


def check_stroke(x_max: float, text: str, geom) -> None:
    """--stroke smaller than the spring's outline (a bare number is m: '5' is 5 m)."""
    import numpy as np

    from hem_cli.units import quoted

    extent = float(np.ptp(geom.array, axis=0).max())
    if abs(x_max) >= extent:
        raise InputError(f"{quoted(text)} ({x_max * 1e3:.6g} mm) is not smaller than the spring's {extent * 1e3:.4g} mm "
                         "outline", where="--stroke", hint="write the unit, e.g. --stroke 5mm")


def fe_quality(result) -> dict:
    """Mesh and solver data of one FE run, for the provenance record (SI)."""
    m, c = result.mesh, result.convergence
    return {"kind": result.kind, "element": m.element, "element_size": m.element_size, "base_size": m.base_size,
            "level": m.level, "nodes": m.nodes, "elements": m.elements, "bulk_modulus": result.bulk_modulus,
            "load_steps": c.steps, "newton_iterations": list(c.iterations), "cutbacks": c.cutbacks,
            "final_displacement": float(result.displacement[-1]), "final_pressure": float(result.pressure[-1])}


def convergence_quality(values, runs) -> dict:
    """Richardson extrapolation of one result over the study's runs (coarse first)."""
    from hem_cli.fe.convergence import richardson

    ex = richardson(values)
    return {"element_sizes": [r.mesh.element_size for r in runs], "elements": [r.mesh.elements for r in runs],
            "values": list(ex.values), "richardson": ex.value, "order": ex.order, "order_assumed": ex.assumed,
            "errors": list(ex.errors), "error": ex.errors[-1]}


def convergence_warnings(study: dict) -> list[str]:
    from hem_cli.fe.convergence import extrapolation_warnings, richardson

    return [w for name, q in study.items()
            for w in extrapolation_warnings(name, richardson(q["values"]), advice="; use a finer --mesh")]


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


def default_csv(out: Optional[str], given: Optional[str], suffix: str) -> Optional[str]:
    """--csv if given; else next to -o FILE as STEM-SUFFIX.csv; else None (result on stdout)."""
    if given:
        return given
    if out and out != "-":
        p = Path(out)
        return str(p.with_name(f"{p.stem}-{suffix}.csv"))
    return None


def write_csv(path: str, header: str, columns, comment: str) -> None:
    from hem_cli.params import write_atomic

    rows = "".join(",".join(format(float(v), ".17g") for v in row) + "\n" for row in zip(*columns))
    write_atomic(path, f"# {comment}\n{header}\n{rows}")


def _describe(result, geom) -> str:
    m = result.mesh
    return (f"FE (felupe) of {geom.name}: {m.element}, element size {m.element_size * 1e3:.4g} mm, "
            f"{m.nodes} nodes, {m.elements} elements, bulk modulus {result.bulk_modulus / 1e9:.4g} GPa")


def _plot_scale(result, geom) -> float:
    """Displacement magnification that makes the deformation visible (>= 1, a round number)."""
    import numpy as np

    u = float(np.abs(result.final_displacement).max())
    extent = float(np.ptp(geom.array, axis=0).max())
    if u == 0:
        return 1.0
    want = 0.05 * extent / u
    return 1.0 if want <= 1 else float(10 ** np.floor(np.log10(want)))


def _check_outputs(geometry: str, params, out, plot, csvs: dict) -> None:
    """check_outputs for an fe command: -o, --plot and its -curves image, and the CSVs (csvs:
    option -> (given path, default suffix), see default_csv)."""
    outputs = {"-o/--out": out, "--plot": [plot, _curves_path(plot) if plot else None]}
    for option, (given, suffix) in csvs.items():
        outputs[option if given else f"{option} (by default beside -o)"] = default_csv(out, given, suffix)
    check_outputs(outputs, {"GEOMETRY.yaml": geometry, "--params": params}, in_place="--params")


def _curves_path(plot: str) -> str:
    p = Path(plot)
    return str(p.with_name(f"{p.stem}-curves{p.suffix or '.png'}"))


def _fe_kwargs(bulk: Optional[str], max_cutbacks: int, order: int, levels: int) -> dict:
    """--bulk, --max-cutbacks, --order checked (and --levels, though only --convergence uses it)."""
    from hem_cli.units import check_count, parse_option

    check_count(order, where="--order", hi=2)
    check_count(levels, where="--levels", lo=2, hi=3)
    kwargs = {"max_cutbacks": check_count(max_cutbacks, where="--max-cutbacks", lo=0, hi=MAX_CUTBACKS), "order": order}
    if bulk is not None:
        kwargs["bulk"] = parse_option(bulk, "Pa", where="--bulk", bare="Pa", sign="positive", example="2GPa")
    return kwargs


def _positive_load(text: str, unit: str, where: str, example: str) -> float:
    """A non-zero load (--stroke, --pressure); a bare number is in `unit`."""
    from hem_cli.units import parse_option

    return parse_option(text, unit, where=where, bare=unit, sign="non-zero", example=example)


def _steps(value: int, where: str) -> int:
    from hem_cli.units import check_count

    return check_count(value, where=where, hi=MAX_STEPS)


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

    Example:

      hem fe stiffness configs/example-spring.yaml --params mount.yaml --stroke 5mm -o mount.yaml
    """
    from hem_cli.cli.stiffness_result import (STIFFNESS_OPTIONS, check_dynamics_options, damping_text, dropped_damping, dynamics,
                                              method_of, parse_options, quality_of, stale_damping, summary_table,
                                              updates_of)
    from hem_cli.core.stiffness import static_stiffness
    from hem_cli.params import merge, provenance_record

    _check_outputs(geometry, params, out, plot, {"--csv": (csv, "fe-stiffness")})
    x_max = _positive_load(stroke, "m", "--stroke", "4mm")
    mesh_spec = parse_mesh(mesh)
    _steps(steps, "--steps")
    kwargs = _fe_kwargs(bulk, max_cutbacks, order, levels)
    opts = parse_options(window, at, at_force, loss_angle, at_frequency, damping)
    check_dynamics_options(factor, loss_factor, opts)
    geom, mu, alpha, pset = _start(geometry, params, needs_cavity=False)
    check_stroke(x_max, stroke, geom)
    from hem_cli.fe.convergence import study_meshes
    from hem_cli.fe.model import fe_stiffness

    meshes = study_meshes(geom, mesh_spec, levels) if convergence else [mesh_spec]
    check_meshes(geom, meshes)
    csv_path = default_csv(out, csv, "fe-stiffness")
    source = csv_path or f"{geometry} (FE)"
    runs, fits = [], []
    for m in meshes:
        run = fe_stiffness(geom, mu, alpha, x_max, mesh=m, steps=steps, **kwargs)
        runs.append(run)
        try:
            fits.append(static_stiffness(run.displacement, run.force, window=opts["window"], at=opts["at"],
                                         at_force=opts["at_force"], source=source))
        except InputError as exc:
            raise exc.renamed(STIFFNESS_OPTIONS) from None
    run, ks = runs[-1], fits[-1]
    dyn = dynamics(ks, opts, factor, loss_factor, "fe stiffness")

    study = {"Ks": convergence_quality([k.Ks for k in fits], runs)} if convergence else None
    dropped, dropped_warnings = dropped_damping(pset, dyn)
    warnings = list(run.warnings) + list(ks.warnings) + list(dyn.warnings) + stale_damping(pset, dyn) + dropped_warnings
    warnings += convergence_warnings(study) if study else []
    updates, uncertainty = updates_of(ks, dyn, opts)
    uncertainty["rubber.Ks"] = ("the stderr is the least-squares slope's over the FE curve (its nonlinearity), not the "
                                "discretisation error" + ("; see quality.convergence" if study else "; run with --convergence"))
    quality = {**quality_of(ks, dyn), "fe": fe_quality(run)}
    if study:
        quality["convergence"] = study
    extra = {}
    if csv_path:
        write_csv(csv_path, "displacement [mm],force [N]", (run.displacement * 1e3, run.force),
                  f"{_describe(run, geom)}; hem fe stiffness, computed, not measured")
        extra["data"] = inputs_of(csv_path)
    record = provenance_record(
        command_line(ctx),
        inputs=inputs_of(geometry),
        method=f"{_describe(run, geom)}; stroke {x_max * 1e3:.6g} mm in {steps} steps; Ks: " + method_of(ks, dyn),
        quality=quality,
        warnings=tuple(warnings),
        uncertainty=uncertainty,
        **extra,
    )
    result = merge(pset, updates, record=record, record_prefix="fe-stiffness", remove=dropped,
                   text=damping_text(dyn))
    for w in warnings:
        warn(w)
    if study:
        print_study(study, {"Ks": ("N/mm", 1e-3)})
    if plot:
        from hem_cli.plots.fe import plot_deformed
        from hem_cli.plots.stiffness import plot_stiffness

        plot_deformed(run, plot, scale=_plot_scale(run, geom))
        plot_stiffness(ks, run.displacement, run.force, _curves_path(plot))
    emit_set(result, out=out, fmt=fmt, summary=lambda console: console.print(summary_table(ks, dyn)))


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
    pv_csv: Optional[str] = typer.Option(None, "--pv-csv", help="Write the P-V curve here (default: next to -o as STEM-fe-pv.csv; none with stdout)."),
    piston_csv: Optional[str] = typer.Option(None, "--piston-csv", help="Write the piston curve here (default: next to -o as STEM-fe-piston.csv)."),
    window: Optional[str] = typer.Option(None, "--range", help="Pressure window lo:hi of the line for C1, e.g. 0:50kPa (default: all steps)."),
    at: Optional[str] = typer.Option(None, "--at", help="C1 = tangent dV/dP at this pressure, e.g. 20kPa."),
    min_displacement: str = typer.Option("0mm", "--min-displacement", help="Ap plateau: the steps with |x| >= this (default: every loaded step; FE data have no noise)."),
    c2_ratio: Optional[float] = typer.Option(None, "--c2-ratio", help="C2 = ratio x C1 (default 1000, as hem chamber)."),
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Chamber compliance and piston area by FE; writes chamber.C1, chamber.C2, chamber.Ap.

    P-V run: insert held, housing fixed, the cavity edges loaded by a follower pressure 0..--pressure;
    the volume increase comes from the deformed cavity wall. Piston run: zero pressure, insert moved
    0..--stroke; the displaced volume likewise. Both curves go to CSV and are evaluated as
    `hem chamber --pv PV.csv --piston AP.csv` does: C1 = dV/dP (line over --range or tangent at --at),
    Ap = plateau mean of V/x over |x| >= --min-displacement, C2 = --c2-ratio x C1. Material,
    --mesh, --convergence (Richardson values and errors of C1 and Ap in the provenance record's
    quality, a table on stderr) and exit 4 on a Newton failure as for `hem fe stiffness`.
    --plot FILE.png: the section deformed by the pressure; FILE-curves.png: the P-V and Ap curves.

    Example:

      hem fe chamber configs/example-spring.yaml --params mount.yaml --pressure 0.1MPa --stroke 5mm -o mount.yaml
    """
    from hem_cli.cli.chamber_result import (DEFAULT_C2_RATIO, PISTON_OPTIONS, c2_notes, compliance_method,
                                            compliance_quality, keeps_c2, piston_quality, pressure_window,
                                            summary_table)
    from hem_cli.core.chamber import chamber_compliance, lower_compliance, piston_area
    from hem_cli.params import entry, merge, provenance_record
    from hem_cli.units import check_number

    _check_outputs(geometry, params, out, plot, {"--pv-csv": (pv_csv, "fe-pv"), "--piston-csv": (piston_csv, "fe-piston")})
    p_max = _positive_load(pressure, "Pa", "--pressure", "50kPa")
    x_max = _positive_load(stroke, "m", "--stroke", "4mm")
    mesh_spec = parse_mesh(mesh)
    _steps(pressure_steps, "--pressure-steps")
    _steps(steps, "--steps")
    kwargs = _fe_kwargs(bulk, max_cutbacks, order, levels)
    if c2_ratio is not None:
        check_number(c2_ratio, where="--c2-ratio", lo=0.0, lo_open=True)
    ratio = DEFAULT_C2_RATIO if c2_ratio is None else c2_ratio
    win, at_pa, md = pressure_window(window, at, min_displacement)
    geom, mu, alpha, pset = _start(geometry, params, needs_cavity=True)
    check_stroke(x_max, stroke, geom)
    from hem_cli.fe.convergence import study_meshes
    from hem_cli.fe.model import fe_chamber

    meshes = study_meshes(geom, mesh_spec, levels) if convergence else [mesh_spec]
    check_meshes(geom, meshes)
    pv_path = default_csv(out, pv_csv, "fe-pv")
    ap_path = default_csv(out, piston_csv, "fe-piston")
    pv_source, ap_source = pv_path or f"{geometry} (FE P-V)", ap_path or f"{geometry} (FE piston)"
    pvs, pistons, c1s, aps = [], [], [], []
    for m in meshes:
        pv, piston = fe_chamber(geom, mu, alpha, pressure=p_max, stroke=x_max, mesh=m, steps=pressure_steps,
                                piston_steps=steps, **kwargs)
        pvs.append(pv)
        pistons.append(piston)
        c1s.append(chamber_compliance(pv.pressure, pv.volume, window=win, at=at_pa, source=pv_source))
        try:
            aps.append(piston_area(piston.displacement, piston.displaced_volume, min_displacement=md, source=ap_source))
        except InputError as exc:
            raise exc.renamed(PISTON_OPTIONS) from None
    pv, piston, c1, ap = pvs[-1], pistons[-1], c1s[-1], aps[-1]
    c2 = lower_compliance(c1.C, ratio)

    study = None
    if convergence:
        study = {"C1": convergence_quality([c.C for c in c1s], pvs),
                 "Ap": convergence_quality([a.Ap for a in aps], pistons)}
    updates = {
        "chamber.C1": entry(c1.C, "chamber.C1", stderr=c1.stderr),
        "chamber.C2": entry(c2, "chamber.C2"),
        "chamber.Ap": entry(ap.Ap, "chamber.Ap", stderr=ap.stderr),
    }
    kept = keeps_c2(pset, c2_ratio)
    if kept:  # a C2 this run did not measure stays (--c2-ratio replaces it)
        del updates["chamber.C2"]
    disc = "; see quality.convergence" if study else "; run with --convergence"
    uncertainty = {
        "chamber.C1": "the stderr is the least-squares slope's over the FE P-V curve, not the discretisation error" + disc,
        "chamber.C2": f"C2 = {ratio:g} x C1 of this run (--c2-ratio), no uncertainty",
        "chamber.Ap": "the stderr is the spread of V/x over the FE piston steps, not the discretisation error" + disc,
    }
    if kept:
        del uncertainty["chamber.C2"]
    quality = {
        "r2": c1.r2, "nonlinearity": c1.nonlinearity,
        "C1": compliance_quality(c1, pv_source),
        "C2": {"kept": "from the input set"} if kept else {"ratio": ratio, "C1": c1.C},
        "Ap": {**piston_quality(ap, ap_source), "force_route": _force_route(pv)},
        "fe": {"pv": fe_quality(pv), "piston": fe_quality(piston)},
    }
    if study:
        quality["convergence"] = study
    warnings = list(pv.warnings) + list(piston.warnings) + list(c1.warnings) + list(ap.warnings)
    warnings += c2_notes(pset, c2_ratio, not kept)
    warnings += convergence_warnings(study) if study else []
    extra = {}
    if pv_path:
        write_csv(pv_path, "pressure [kPa],volume [mm^3]", (pv.pressure * 1e-3, pv.volume * 1e9),
                  f"{_describe(pv, geom)}; hem fe chamber, insert held, cavity pressurised; computed, not measured")
    if ap_path:
        write_csv(ap_path, "displacement [mm],volume [mm^3]", (piston.displacement * 1e3, piston.displaced_volume * 1e9),
                  f"{_describe(piston, geom)}; hem fe chamber, insert moved at zero pressure, volume displaced; "
                  "computed, not measured")
    if pv_path or ap_path:
        extra["data"] = inputs_of(pv_path, ap_path)
    methods = [f"{_describe(pv, geom)}",
               f"P-V run 0..{p_max * 1e-3:.6g} kPa in {pressure_steps} steps, insert held; C1 " + compliance_method(c1, None),
               f"piston run 0..{x_max * 1e3:.6g} mm in {steps} steps at zero pressure; Ap = mean of V_r/x_r over "
               f"|x_r| >= {ap.min_displacement * 1e3:.6g} mm",
               "C2 of the input set kept" if kept else f"C2 = {ratio:g} x C1 of this run"]
    record = provenance_record(
        command_line(ctx),
        inputs=inputs_of(geometry),
        method="; ".join(methods),
        quality=quality,
        warnings=tuple(warnings),
        uncertainty=uncertainty,
        **extra,
    )
    result = merge(pset, updates, record=record, record_prefix="fe-chamber")
    for w in warnings:
        warn(w)
    if study:
        print_study(study, {"C1": ("mm^5/N", 1e15), "Ap": ("mm^2", 1e6)})
    if plot:
        from hem_cli.plots.chamber import plot_chamber
        from hem_cli.plots.fe import plot_deformed

        plot_deformed(pv, plot, scale=_plot_scale(pv, geom))
        plot_chamber(c1, pv.pressure, pv.volume, ap, piston.displacement, piston.displaced_volume, _curves_path(plot))
    emit_set(result, out=out, fmt=fmt, summary=lambda console: console.print(summary_table(c1, None, ap, updates)))


def _force_route(pv) -> float:
    """Ap [m^2] by reciprocity: force on the held insert per chamber pressure (final step)."""
    return float(pv.force[-1] / pv.pressure[-1])
