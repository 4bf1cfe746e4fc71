"""The FE steps (extra [fe]): the rubber spring's stiffness by FE on its geometry (felupe), and the
inertia track and the decoupler by FE on their sections (scikit-fem), each evaluated as the
measured steps evaluate their data (`steps.rubber`), with the mesh and solver in the provenance;
and the pieces `hem fe chamber` and `hem fe preload` share (options, meshes, studies, CSVs)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from hem_cli.errors import InputError
from hem_cli.steps.result import StepResult, command_text, defaults_of, finish, input_set

MAX_ELEMENTS = 20_000  # elements of one FE mesh: about 1.5 GB of RSS (Q2), 2 minutes a load step
MAX_STEPS = 1000  # steps, pressure_steps: each is a Newton solve on the whole mesh
MAX_CUTBACKS = 30  # max_cutbacks: 2^-30 of a load step is far below any meaningful increment
MAX_POINTS = 2000  # points of a track's impedance curve: each is one sparse solve
STIFFNESS_FLAGS = {"geometry": None, "stroke": "--stroke", "steps": "--steps", "mesh": "--mesh",
                   "convergence": "--convergence", "levels": "--levels", "bulk": "--bulk", "order": "--order",
                   "max_cutbacks": "--max-cutbacks", "preload": "--preload", "csv": "--csv", "window": "--range",
                   "at": "--at", "at_force": "--at-force", "factor": "--factor", "loss_angle": "--loss-angle",
                   "at_frequency": "--at-frequency", "damping": "--damping", "loss_factor": "--loss-factor"}
TRACK_FLAGS = {"track": None, "band": "--band", "at": "--at", "stroke": "--stroke", "velocity": "--velocity",
               "impedance": "--impedance", "freq": "--freq", "points": "--points", "mesh": "--mesh"}
DECOUPLER_FLAGS = {"decoupler": None, "band": "--band", "at": "--at", "mesh": "--mesh"}


def start(geometry: str, pset, *, needs_cavity: bool):
    """(geometry, mu, alpha, pset): felupe present, the geometry read, the set's Ogden constants."""
    from hem_cli.fe import require_felupe
    from hem_cli.fe.geometry import load_geometry
    from hem_cli.params import PRODUCERS

    require_felupe()
    geom = load_geometry(geometry, require_cavity=needs_cavity)
    pset = input_set(pset)
    if not pset.has("rubber.ogden.mu") and not pset.has("rubber.ogden.alpha"):
        raise InputError("missing", where="rubber.ogden", hint=PRODUCERS["rubber.ogden"])
    return geom, pset.require("rubber.ogden.mu"), pset.require("rubber.ogden.alpha"), pset


def fe_stiffness(pset=None, *, geometry: str, stroke: str = "4mm", steps: int = 8, mesh: str = "medium",
                 convergence: bool = False, levels: int = 2, bulk: Optional[str] = None, order: int = 2,
                 max_cutbacks: int = 6, preload: Optional[str] = None, csv: Optional[str] = None,
                 window: Optional[str] = None, at: Optional[str] = None, at_force: Optional[str] = None,
                 factor: float = 1.4, loss_angle: Optional[str] = None, at_frequency: Optional[str] = None,
                 damping: Optional[str] = None, loss_factor: Optional[float] = None,
                 command: Optional[str] = None) -> StepResult:
    """`hem fe stiffness`: Ks of the spring `geometry` (YAML, hem.spring/1) by FE with the set's
    rubber.ogden, the insert moved `stroke` in `steps` steps (or, with `preload` or the set's
    mount.preload, the tangent at its static deflection), evaluated as `stiffness` evaluates a
    force-displacement test (window, at, at_force; Kr and the damping from factor, loss_angle,
    ...). mesh: coarse, medium, fine or an element size; convergence: a mesh study of `levels`
    meshes (Richardson). csv: write the FE curve there (recorded in the provenance's data).
    detail: (run, ks, dyn, study)."""
    from hem_cli.core.stiffness import static_stiffness
    from hem_cli.params import file_record
    from hem_cli.steps.rubber import (STIFFNESS_OPTIONS, check_dynamics_options, damping_text, dropped_damping,
                                      dynamics, method_of, parse_options, quality_of, stale_damping, summary_table,
                                      updates_of)

    values = {k: v for k, v in locals().items() if k in STIFFNESS_FLAGS}
    command = command or command_text("fe stiffness", STIFFNESS_FLAGS, values, defaults_of(fe_stiffness))
    x_max = positive_load(stroke, "m", "--stroke", "4mm")
    mesh_spec = parse_mesh(mesh)
    check_steps(steps, "--steps")
    kwargs = fe_options(bulk, max_cutbacks, order, levels)
    opts = parse_options(window, at, at_force, loss_angle, at_frequency, damping)
    check_dynamics_options(factor, loss_factor, opts)
    geom, mu, alpha, pset = start(geometry, pset, needs_cavity=False)
    load, load_from = preload_of(preload, pset)
    if load is not None:
        if window or at or at_force:
            raise InputError("a preload is the operating point: give --preload or --range/--at/--at-force, not both",
                             where=load_from, hint="Ks at the preload is the tangent at its static deflection")
        opts["at_force"] = load
    else:
        check_stroke(x_max, stroke, geom)
    from hem_cli.fe.convergence import study_meshes
    from hem_cli.fe.model import fe_stiffness, static_deflection

    meshes = study_meshes(geom, mesh_spec, levels) if convergence else [mesh_spec]
    check_meshes(geom, meshes)
    csv_path = csv
    source = csv_path or f"{geometry} (FE)"
    runs, fits, x0 = [], [], None
    for m in meshes:
        if load is not None:
            x0, run = static_deflection(geom, mu, alpha, load, mesh=m, steps=steps, **kwargs)
            x_max = float(run.displacement[-1])
        else:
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
    if load is not None:
        quality["preload"] = preload_quality(load, load_from, x0)
    if study:
        quality["convergence"] = study
    extra = {}
    if csv_path:
        write_csv(csv_path, "displacement [mm],force [N]", (run.displacement * 1e3, run.force),
                  f"{describe(run, geom)}; hem fe stiffness, computed, not measured")
        extra["data"] = [file_record(csv_path)]

    def draw(path):
        from hem_cli.plots.fe import plot_deformed
        from hem_cli.plots.stiffness import plot_stiffness

        plot_deformed(run, path, scale=plot_scale(run, geom))
        plot_stiffness(ks, run.displacement, run.force, curves_path(path))

    method = (f"{describe(run, geom)}; stroke {x_max * 1e3:.6g} mm in {steps} steps; "
              + (f"preload {load:.6g} N ({load_from}) at the static deflection {x0 * 1e3:.6g} mm; " if load is not None else "")
              + "Ks: " + method_of(ks, dyn))
    return finish("fe stiffness", pset, updates, command=command, inputs=[geometry], method=method, quality=quality,
                  warnings=warnings, table=summary_table(ks, dyn), detail=(run, ks, dyn, study), draw=draw,
                  remove=dropped, text=damping_text(dyn), uncertainty=uncertainty, **extra)


def fe_track(pset=None, *, track: str, band: Optional[str] = None, at: Optional[str] = None, stroke: str = "1mm",
             velocity: Optional[str] = None, impedance: Optional[str] = None, freq: str = "1:200", points: int = 50,
             mesh: str = "medium", curves: bool = False, command: Optional[str] = None) -> StepResult:
    """`hem fe track`: Ii, Ri1, Ri2 of the track drawing `track` (hem.track/1) by FE on its section
    with the set's fluid, fitted over `band` (default around the track's resonance with the set's
    C1, C2) or at `at`; the peak velocity at `stroke` (or `velocity`) decides laminar or turbulent
    friction. impedance: write R(w), I(w) over `freq`, `points` to this CSV; curves: compute that
    curve for a plot. detail: (fit, curve)."""
    from hem_cli.params import entry, file_record
    from hem_cli.units import parse_option

    values = {k: v for k, v in locals().items() if k in TRACK_FLAGS}
    command = command or command_text("fe track", TRACK_FLAGS, values, defaults_of(fe_track))
    level = section_level(mesh)
    fit_band, at_f = band_options(band, at)
    grid = impedance_grid(freq, points)
    x = parse_option(stroke, "m", where="--stroke", sign="positive", example="1mm")
    v = parse_option(velocity, "m/s", where="--velocity", sign="positive", example="2.5m/s") if velocity else None
    scikit_fem()
    from hem_cli.fe.drawings import load_track
    from hem_cli.fe.track import Drive, fit_track, lp_form_error, track_impedance

    drawing = load_track(track)
    pset = input_set(pset)
    rho, mu = fluid(pset)
    chambers = {k: pset.value(f"chamber.{k}") for k in ("C1", "C2", "Ap")}
    if fit_band is None and at_f is None and (chambers["C1"] is None or chambers["C2"] is None):
        raise InputError("no fit band: the set has no chamber.C1 and C2 for the track's resonance", where="--band",
                         hint="give --band 5:20Hz or --at 10Hz, or a set with the chambers (hem chamber writes them)")
    drive = None
    warnings = []
    if v is None:
        if None in chambers.values():
            missing = [k for k, val in chambers.items() if val is None]
            warnings.append(f"no chamber.{missing[0]} in the set: the peak track velocity is unknown, the flow is "
                            "taken as laminar (give --velocity, or a set with C1, C2 and Ap)")
        else:
            drive = Drive(chambers["C1"], chambers["C2"], chambers["Ap"], x)
    fit = fit_track(drawing, rho, mu, band=fit_band, at=at_f, C1=chambers["C1"], C2=chambers["C2"],
                    velocity=v, drive=drive, level=level)
    lp_loss = lp_form_error(drawing, fit, rho, mu, level=level)
    if fit.misfit > 0.1:
        warnings.append(f"constant Ii, Ri1 miss Z(w) by up to {100 * fit.misfit:.3g} % over the band "
                        f"{fit.band[0]:.4g}-{fit.band[1]:.4g} Hz: the LP model holds the track only roughly there")
    if fit.turbulent:
        warnings.append(f"the flow is turbulent at its peak velocity {fit.velocity:.3g} m/s (Re {fit.reynolds:.4g}, "
                        f"Stokes-layer Re {fit.reynolds_stokes:.4g}): Ri2 holds the turbulent wall friction "
                        "quasi-steadily (Blasius)")
    sec = drawing.section
    if fit.velocity is None:
        velocity_from = "none given: laminar assumed"
    elif drive is not None:
        velocity_from = (f"the LP model's peak track velocity at a {x * 1e3:.4g} mm stroke over the band (harmonic balance, "
                         "decoupler blocked)")
    else:
        velocity_from = "--velocity"
    updates = {"inertia_track.Ii": entry(fit.Ii, "inertia_track.Ii", stderr=fit.se_Ii),
               "inertia_track.Ri1": entry(fit.Ri1, "inertia_track.Ri1", stderr=fit.se_Ri1),
               "inertia_track.Ri2": entry(fit.Ri2, "inertia_track.Ri2")}
    form = "the spread of the constant-parameter form over the band (least squares), not a discretisation error"
    uncertainty = {"inertia_track.Ii": form if fit.band[1] > fit.band[0] else "one frequency: no fit, no stderr",
                   "inertia_track.Ri1": form if fit.band[1] > fit.band[0] else "one frequency: no fit, no stderr",
                   "inertia_track.Ri2": "loss coefficients from handbook tables (about 20 %), no stderr"}
    quality = {
        **fit_quality(fit, kind="inertia track"), "band_from": fit.band_from, "f_t": fit.f_t,
        "section": sec.describe(), "area": sec.area, "hydraulic_diameter": sec.hydraulic_diameter,
        "length": drawing.length, "length_from": drawing.length_from,
        "I_duct": fit.I_duct, "I_rho_L_over_A": rho * drawing.length / sec.area,
        "end_correction": {"per_end": fit.end_length, "ends": 2, "Ii_added": fit.I_ends,
                           "rule": "0.8216 sqrt(A/pi) per flanged open end (Norris & Sheng 1989)"},
        "Ri2": {"minor": fit.Ri2_minor, "friction": fit.Ri2_friction, "K_entry": drawing.K_entry,
                "K_exit": drawing.K_exit, "K_bends": [b.K for b in drawing.bends], "K_total": fit.K_total},
        "flow": {"velocity": fit.velocity, "velocity_from": velocity_from, "reynolds": fit.reynolds,
                 "reynolds_stokes": fit.reynolds_stokes, "turbulent": fit.turbulent},
        "lp_form_error": lp_loss,
        "mesh": {"level": level, "elements": fit.impedance.elements, "dofs": fit.impedance.dofs,
                 "wall_size": fit.impedance.wall_size, "element": "P2 triangles (scikit-fem)"},
    }
    extra = {}
    curve = track_impedance(drawing, grid, rho, mu, level=level) if impedance or curves else None
    if impedance:
        write_csv(impedance, "frequency [Hz],R [N*s/m^5],I [kg/m^4]", (curve.frequency, curve.R, curve.I),
                  f"FE (scikit-fem, P2, {level} mesh, {curve.elements} elements) of {drawing.name}: {sec.describe()}, "
                  f"length {drawing.length * 1e3:.6g} mm; the duct itself, no end corrections or minor losses; computed, "
                  "not measured")
        extra["data"] = [file_record(impedance)]

    def draw(path):
        from hem_cli.plots.fe import plot_impedance

        plot_impedance(curve.frequency, curve.R, curve.I, path, R_fit=fit.Ri1, I_fit=fit.I_duct, band=fit.band,
                       title=f"{drawing.name}: {sec.describe()}, L = {drawing.length * 1e3:.4g} mm",
                       names=("Ri1", "I_duct (Ii without end corrections)"))


    def summary():
        from rich.table import Table

        table = Table(title=f"hem fe track {drawing.name}", title_justify="left")
        for c in ("parameter", "value", "unit", "note"):
            table.add_column(c)
        table.add_row("Ii", f"{fit.Ii:.5g}", "kg/m^4", f"duct {fit.I_duct:.4g} + ends {fit.I_ends:.4g}")
        table.add_row("Ri1", f"{fit.Ri1:.5g}", "N*s/m^5", f"fit over {fit.band[0]:.4g}-{fit.band[1]:.4g} Hz")
        table.add_row("Ri2", f"{fit.Ri2:.5g}", "N*s^2/m^8", f"minor losses K = {fit.K_total:.3g}"
                      + (f", turbulent friction {fit.Ri2_friction:.3g}" if fit.turbulent else ""))
        return table

    return finish("fe track", pset, updates, command=command, inputs=[track],
                  method=(f"oscillating laminar flow on the section ({sec.describe()}) by FE, P2 triangles, {level} mesh; "
                          f"Z = Z' L, L = {drawing.length * 1e3:.6g} mm ({drawing.length_from}); fluid {rho:.6g} kg/m^3, "
                          f"{mu * 1e3:.6g} mPa*s; Ri1, I_duct fitted over {fit.band_from}; Ii = I_duct + 2 end corrections; "
                          f"Ri2 = rho sum(K)/(2 A^2) (K = {fit.K_total:.4g}) + turbulent wall friction where turbulent"),
                  quality=quality, warnings=warnings, table=summary(), detail=(fit, curve), draw=draw,
                  uncertainty=uncertainty, **extra)



def fe_decoupler(pset=None, *, decoupler: str, band: Optional[str] = None, at: Optional[str] = None,
                 mesh: str = "medium", command: Optional[str] = None) -> StepResult:
    """`hem fe decoupler`: Id, Rd1, Rd2, Ad and gap of the decoupler drawing `decoupler`
    (hem.decoupler/1) by FE on its holes and rim leak with the set's fluid, Id and Rd1 fitted over
    `band` (default 20:200Hz) or at `at`. detail: the DecouplerFit."""
    import numpy as np

    from hem_cli.params import entry

    values = {k: v for k, v in locals().items() if k in DECOUPLER_FLAGS}
    command = command or command_text("fe decoupler", DECOUPLER_FLAGS, values, defaults_of(fe_decoupler))
    level = section_level(mesh)
    fit_band, at_f = band_options(band, at)
    scikit_fem()
    from hem_cli.fe.decoupler import DEFAULT_BAND, fit_decoupler
    from hem_cli.fe.drawings import load_decoupler

    drawing = load_decoupler(decoupler)
    pset = input_set(pset)
    rho, mu = fluid(pset)
    fit = fit_decoupler(drawing, rho, mu, band=fit_band or DEFAULT_BAND, at=at_f, level=level)
    warnings = []
    if fit.misfit > 0.1:
        warnings.append(f"constant Id, Rd1 miss Z_d(w) by up to {100 * fit.misfit:.3g} % over the band")
    updates = {"decoupler.Id": entry(fit.Id, "decoupler.Id", stderr=fit.se_Id),
               "decoupler.Rd1": entry(fit.Rd1, "decoupler.Rd1", stderr=fit.se_Rd1),
               "decoupler.Rd2": entry(fit.Rd2, "decoupler.Rd2"),
               "decoupler.Ad": entry(fit.Ad, "decoupler.Ad"),
               "decoupler.gap": entry(fit.gap, "decoupler.gap")}
    one = fit.band[1] == fit.band[0]
    form = "one frequency: no fit, no stderr" if one else "the spread of the constant-parameter form over the band"
    uncertainty = {"decoupler.Id": form, "decoupler.Rd1": form,
                   "decoupler.Rd2": "loss coefficients from handbook tables (about 20 %), no stderr",
                   "decoupler.Ad": "from the drawing", "decoupler.gap": "from the drawing"}
    quality = {
        **fit_quality(fit, kind="decoupler"),
        "plate": {"mass": drawing.plate_mass, "mass_from": drawing.mass_from, "area": drawing.plate_area,
                  "Id_plate": fit.Id_plate},
        "holes": {"count": drawing.holes, "diameter": drawing.hole_diameter, "grid_thickness": drawing.grid_thickness,
                  "grids": drawing.grids, "open_area": drawing.hole_area, "K_entry": drawing.K_entry,
                  "K_exit": drawing.K_exit, "end_correction_per_face": 0.8216 * drawing.hole_diameter / 2},
        "leak": {"rim_clearance": drawing.rim_clearance, "R_leak_steady": fit.R_leak,
                 "largest_flow_fraction": fit.leak_fraction,
                 "note": "the leak while the plate rests on a grid is not in the LP model (its contact law blocks the branch)"},
        "mesh": {"level": level, "elements": fit.parts.elements, "element": "P2 triangles (scikit-fem)"},
    }
    def draw(path):
        from hem_cli.fe.decoupler import decoupler_parts
        from hem_cli.plots.fe import plot_impedance

        lo, hi = (fit.band[0] / 4, fit.band[1] * 2) if not one else (fit.band[0] / 4, fit.band[0] * 4)
        parts = decoupler_parts(drawing, np.linspace(lo, hi, 60), rho, mu, level=level)
        w = 2 * np.pi * parts.frequency
        plot_impedance(parts.frequency, parts.total.real, parts.total.imag / w, path, R_fit=fit.Rd1, I_fit=fit.Id,
                       band=fit.band, title=f"{drawing.name}: Z_d(w) of plate, holes and rim leak", I_label="I_d(w)",
                       names=("Rd1", "Id"))


    def summary():
        from rich.table import Table

        table = Table(title=f"hem fe decoupler {drawing.name}", title_justify="left")
        for c in ("parameter", "value", "unit"):
            table.add_column(c)
        for key, unit in (("Id", "kg/m^4"), ("Rd1", "N*s/m^5"), ("Rd2", "N*s^2/m^8"), ("Ad", "m^2"), ("gap", "m")):
            table.add_row(key, f"{getattr(fit, key):.5g}", unit)
        return table

    return finish("fe decoupler", pset, updates, command=command, inputs=[decoupler],
                  method=(f"Z_d = Z_p + {drawing.grids} Z_h (1 + Z_p/Z_l): plate i w m/Ad^2, holes and rim leak by FE on their "
                f"sections (P2, {level} mesh); fluid {rho:.6g} kg/m^3, {mu * 1e3:.6g} mPa*s; Id, Rd1 "
                + (f"at {fit.band[0]:.6g} Hz" if one else f"fitted over {fit.band[0]:.6g}-{fit.band[1]:.6g} Hz")
                + f"; Rd2 = grids (K_entry + K_exit) rho / (2 (n A_hole)^2); Ad, gap from the drawing"),
                  quality=quality, warnings=warnings, table=summary(), detail=fit, draw=draw, uncertainty=uncertainty)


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


def describe(result, geom) -> str:
    m = result.mesh
    text = (f"FE (felupe) of {geom.name}: {m.element}, element size {m.element_size * 1e3:.4g} mm, "
            f"{m.nodes} nodes, {m.elements} elements, bulk modulus {result.bulk_modulus / 1e9:.4g} GPa")
    if result.preload_displacement:
        text += (f", from the insert held at its static deflection {result.preload_displacement * 1e3:.6g} mm "
                 f"carrying {result.preload_force:.6g} N (the preload); values are changes from that state")
    return text


def plot_scale(result, geom) -> float:
    """Displacement magnification that makes the deformation visible (>= 1, a round number)."""
    import numpy as np

    u = float(np.abs(result.final_displacement).max())
    extent = float(np.ptp(geom.array, axis=0).max())
    if u == 0:
        return 1.0
    want = 0.05 * extent / u
    return 1.0 if want <= 1 else float(10 ** np.floor(np.log10(want)))


def curves_path(plot: str) -> str:
    p = Path(plot)
    return str(p.with_name(f"{p.stem}-curves{p.suffix or '.png'}"))


def fe_options(bulk: Optional[str], max_cutbacks: int, order: int, levels: int) -> dict:
    """--bulk, --max-cutbacks, --order checked (and --levels, though only --convergence uses it)."""
    from hem_cli.units import check_count, parse_option

    check_count(order, where="--order", hi=2)
    check_count(levels, where="--levels", lo=2, hi=3)
    kwargs = {"max_cutbacks": check_count(max_cutbacks, where="--max-cutbacks", lo=0, hi=MAX_CUTBACKS), "order": order}
    if bulk is not None:
        try:  # a bare number is refused: units are never guessed
            kwargs["bulk"] = parse_option(bulk, "Pa", where="--bulk", sign="positive", example="--bulk 2GPa")
        except InputError as exc:
            if not exc.what.endswith("has no unit"):
                raise
            raise InputError(exc.what, where="--bulk", hint=f"write it with its unit, e.g. --bulk {bulk} Pa or "
                             "--bulk 2GPa") from None
    return kwargs


def positive_load(text: str, unit: str, where: str, example: str) -> float:
    """A non-zero load (--stroke, --pressure); a bare number is in `unit`."""
    from hem_cli.units import parse_option

    return parse_option(text, unit, where=where, bare=unit, sign="non-zero", example=example)


def preload_of(text: Optional[str], pset) -> tuple[Optional[float], Optional[str]]:
    """(preload [N], where it came from): --preload, else the set's mount.preload, else None."""
    from hem_cli.units import parse_option

    if text is not None:
        return parse_option(text, "N", where="--preload", sign="non-zero", example="2000N"), "--preload"
    value = pset.value("mount.preload")
    return (float(value), "mount.preload") if value else (None, None)


def preload_quality(preload: float, source: str, x0: float) -> dict:
    return {"force": preload, "from": source, "static_deflection": x0,
            "method": "static deflection x0 where the FE stiffness curve (p = 0) carries the preload (PCHIP), "
                      "then the load case from the insert held at x0; results are tangents there"}


def check_steps(value: int, where: str) -> int:
    from hem_cli.units import check_count

    return check_count(value, where=where, hi=MAX_STEPS)


def fluid(pset) -> tuple[float, float]:
    """fluid.density [kg/m^3] and fluid.viscosity [Pa*s] of the set."""
    for key in ("fluid.density", "fluid.viscosity"):
        if not pset.has(key):
            raise InputError("missing", where=key, hint="set the fluid in the parameter set, e.g. fluid: {density: "
                             "1070 kg/m^3, viscosity: 5 mPa*s}")
    rho, mu = pset.require("fluid.density"), pset.require("fluid.viscosity")
    if not (rho > 0 and mu > 0):
        raise InputError("must be positive", where="fluid.density" if not rho > 0 else "fluid.viscosity")
    return rho, mu


def section_level(mesh: str) -> str:
    from hem_cli.fe.section_mesh import LEVELS

    if mesh not in LEVELS:
        raise InputError(f"unknown mesh '{mesh}'", where="--mesh", hint=f"use {', '.join(LEVELS)}")
    return mesh


def band_options(band: Optional[str], at: Optional[str]):
    from hem_cli.units import parse_frequency, parse_frequency_range

    if band is not None and at is not None:
        raise InputError("give --band or --at, not both", where="--at")
    return (parse_frequency_range(band, where="--band") if band else None,
            parse_frequency(at, where="--at") if at else None)


def impedance_grid(freq: str, points: int):
    import numpy as np

    from hem_cli.units import check_count, parse_frequency_range

    lo, hi = parse_frequency_range(freq, where="--freq")
    check_count(points, where="--points", lo=2, hi=MAX_POINTS)
    return np.linspace(lo, hi, points)


def scikit_fem() -> None:
    try:
        import skfem  # noqa: F401
    except ImportError:
        raise InputError("scikit-fem is not installed", hint="pip install 'hem-cli[fe]'") from None


def fit_quality(fit, *, kind: str) -> dict:
    return {"band": list(fit.band), "fit": "relative least squares of R + i w I to Z(w), equal weight per frequency"
            if fit.band[1] > fit.band[0] else "at one frequency", "misfit": fit.misfit, "kind": kind}


